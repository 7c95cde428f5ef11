"""The report's robustness section, from a sweep's :class:`~fsnn_toolbox.sweep.RobustnessSummary`.

Figures (matplotlib, no pyplot, SVG by :mod:`.base`): heat maps over the two
chosen parameters (fraction of runs inside the computed bound, fraction meeting the spec,
median tracking error) and histograms (the tracking error against the spec and the computed
bound; ``sup |r|`` over the computed ``r_bound``).  :func:`robustness_section` returns the
section's content for the report template.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import Figure, plain, rc, svg_from_figure

__all__ = ["robustness_figures", "robustness_section", "robustness_section_from_folder", "robustness_html"]

_UNITS = {"max_e_last": "rad", "rms_e_last": "rad", "rms_e": "rad", "max_abs_e": "rad",
          "rms_tau": "N m", "max_tau": "N m", "fsnn_friction_rmse_last": "N m",
          "w_norm_final": "N m", "stick_fraction": "1", "sup_r_last": "rad/s",
          "eps_realised": "N m", "r_bound": "rad/s", "e_bound": "rad"}


def _new(w: float, h: float, ncols: int = 1) -> tuple[Any, Any]:
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(w, h))
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    fig.subplots_adjust(left=0.75 / w, right=1 - 0.35 / w, bottom=0.5 / h, top=1 - 0.4 / h,
                        wspace=0.6)
    return fig, axes


def _heatmaps(summary: Any, prefix: str) -> Figure | None:
    hm = summary.heatmap
    if not hm:
        return None
    import matplotlib

    xe, ye = np.asarray(hm["x_edges"]), np.asarray(hm["y_edges"])
    panels = [("fraction_bound_held", "fraction inside the |r| bound", "", (0.0, 1.0), "RdYlGn"),
              ("fraction_meets_spec", "fraction meeting the spec", "", (0.0, 1.0), "RdYlGn"),
              ("median_target", f"median {summary.target} [{_UNITS.get(summary.target, '')}]", "", None,
               "viridis")]
    with matplotlib.rc_context(rc()):  # type: ignore[arg-type]
        fig, axes = _new(7.6, 2.6, ncols=3)
        for ax, (key, title, _unit, lim, cmap) in zip(axes, panels):
            z = np.ma.masked_invalid(np.asarray(hm[key], dtype=float))
            vmin, vmax = lim if lim else (float(z.min()) if z.count() else 0.0,
                                          float(z.max()) if z.count() else 1.0)
            m = ax.pcolormesh(xe, ye, z, cmap=cmap, vmin=vmin, vmax=vmax if vmax > vmin else vmin + 1e-12,
                              shading="flat")
            ax.set_title(plain(title))
            ax.set_xlabel(plain(hm["x"]))
            ax.set_ylabel(plain(hm["y"]))
            ax.grid(False)
            fig.colorbar(m, ax=ax, fraction=0.08, pad=0.03)
        cap = (f"Sweep {summary.name}: over {hm['x']} and {hm['y']} ({summary.n_runs} runs), the "
               "fraction of runs whose simulated sup |r| after learning stayed inside the computed "
               "Lyapunov bound, the fraction meeting the tracking spec, and the median "
               f"{summary.target} per cell (blank: no run).")
        fid = f"{prefix}-heatmap"
        return Figure(fid, "robustness", cap, svg_from_figure(fig, fid, cap))


def _histograms(summary: Any, runs: Any, prefix: str) -> Figure | None:
    if runs is None or len(runs) == 0:
        return None
    import matplotlib

    ok = ~runs["diverged"].to_numpy(dtype=bool)
    tgt = runs[summary.target].to_numpy(dtype=float)[ok]
    tgt = tgt[np.isfinite(tgt)]
    rb = runs["r_bound"].to_numpy(dtype=float)[ok]
    sr = runs["sup_r_last"].to_numpy(dtype=float)[ok]
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = sr / rb
    ratio = ratio[np.isfinite(ratio)]
    if tgt.size == 0:
        return None
    with matplotlib.rc_context(rc()):  # type: ignore[arg-type]
        fig, axes = _new(7.2, 2.4, ncols=2)
        ax = axes[0]
        ax.hist(tgt, bins=min(50, max(5, int(math.sqrt(tgt.size)))), color="#1f5fa8", alpha=0.85)
        if math.isfinite(summary.e_max) and summary.target.endswith("e_last"):
            ax.axvline(summary.e_max, color="#d1495b", lw=1.2, label=f"spec e_max = {summary.e_max:g}")
        eb = runs["e_bound"].to_numpy(dtype=float)[ok]
        eb = eb[np.isfinite(eb)]
        if eb.size and summary.target in ("max_e_last", "max_abs_e"):
            ax.axvline(float(np.median(eb)), color="#2a9d8f", lw=1.2, ls="--",
                       label=f"computed e_bound (median) = {float(np.median(eb)):.3g}")
        ax.set_xlabel(plain(f"{summary.target} [{_UNITS.get(summary.target, '')}]"))
        ax.set_ylabel("runs")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right")
        ax = axes[1]
        if ratio.size:
            ax.hist(ratio, bins=min(50, max(5, int(math.sqrt(ratio.size)))), color="#6a4c93", alpha=0.85)
            ax.axvline(1.0, color="#d1495b", lw=1.2, label="computed bound")
            ax.legend(loc="upper right")
        ax.set_xlabel("sup |r| after learning / computed r_bound")
        ax.set_ylabel("runs")
        n_div = int((~ok).sum())
        cap = (f"Sweep {summary.name}: distribution of {summary.target} over the {int(ok.sum())} runs "
               f"that did not diverge ({n_div} diverged), with the spec and the computed bound; and "
               "the simulated sup |r| after learning over the computed bound (left of 1: inside).")
        fid = f"{prefix}-hist"
        return Figure(fid, "robustness", cap, svg_from_figure(fig, fid, cap))


def robustness_figures(summary: Any, runs: Any = None, *, prefix: str = "fig-robustness") -> list[Figure]:
    """The robustness figures of a sweep.

    Parameters
    ----------
    summary : RobustnessSummary
        From :func:`fsnn_toolbox.sweep.summarize` (or ``SweepResult.summary``).
    runs : pandas.DataFrame, optional
        The sweep's runs table (``SweepResult.runs`` or :func:`fsnn_toolbox.sweep.read_runs`);
        needed for the histograms.
    prefix : str
        HTML id prefix of the figures (unique in the report).

    Returns
    -------
    list of Figure
        The heat maps (when the summary has one) and the histograms (when ``runs`` is given).
    """
    out = [f for f in (_heatmaps(summary, prefix), _histograms(summary, runs, prefix)) if f is not None]
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return "n/a" if not math.isfinite(f) else f"{f:.4g}"
    return str(v)


def _pct(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{100 * v:.1f} %"


def _rows(s: Any) -> list[dict[str, Any]]:
    """The headline figures as rows ``{"quantity", "value", "unit"}``."""
    return [
        {"quantity": "runs", "value": s.n_runs, "unit": ""},
        {"quantity": "diverged", "value": s.n_diverged, "unit": "runs"},
        {"quantity": "meeting the spec", "value": s.fraction_meeting_spec, "unit": "fraction"},
        {"quantity": "inside the computed bound on |r|", "value": s.fraction_bound_held, "unit": "fraction"},
        {"quantity": "inside the realised bound on |r|", "value": s.fraction_realised_bound_held,
         "unit": "fraction"},
        {"quantity": "computed e_bound meets e_max", "value": s.fraction_design_meets_spec,
         "unit": "fraction"},
        {"quantity": f"median {s.target}", "value": s.target_quantiles["median"],
         "unit": _UNITS.get(s.target, "")},
        {"quantity": f"95th percentile {s.target}", "value": s.target_quantiles["p95"],
         "unit": _UNITS.get(s.target, "")},
        {"quantity": f"worst {s.target}", "value": s.target_quantiles["max"], "unit": _UNITS.get(s.target, "")},
    ]


def robustness_html(summary: Any, figures: list[dict[str, Any]]) -> str:
    """The section's HTML: escaped text, the tables and the given figures.

    Parameters
    ----------
    summary : RobustnessSummary
    figures : list of dict
        ``{"id", "svg" (Markup), "caption"}`` of the rendered :func:`robustness_figures`.

    Returns
    -------
    str
    """
    from .base import render_fragment

    s = summary
    rows = _rows(s)
    spec = []
    if math.isfinite(s.e_max):
        spec.append(f"max |e| after learning <= {s.e_max:g} rad")
    if math.isfinite(s.rms_e_max):
        spec.append(f"RMS e after learning <= {s.rms_e_max:g} rad")
    intro = (f"Sweep {s.name}: {s.n_runs} closed loops over " + ", ".join(s.parameters) + ". "
             + "Spec: " + (" and ".join(spec) or "no divergence") + ". "
             + f"{_pct(s.fraction_meeting_spec)} of the runs meet it; {s.n_diverged} diverged; "
             + "the simulated sup |r| after learning stayed inside the computed Lyapunov bound in "
             + f"{_pct(s.fraction_bound_held)} of the runs.")
    reg = s.region
    return render_fragment(
        "robustness.html.j2", intro=intro, target=s.target, parameters=list(s.parameters),
        summary_rows=[(r["quantity"], _pct(r["value"]) if r["unit"] == "fraction" else _fmt(r["value"]),
                       "" if r["unit"] == "fraction" else r["unit"]) for r in rows],
        region_rows=[(label, reg[key]["inside_bound"], reg[key]["outside_bound"], reg[key]["meets_spec"],
                      reg[key]["misses_spec"])
                     for key, label in (("design_ok", "computed e_bound meets e_max"),
                                        ("design_not_ok", "computed e_bound misses e_max"))],
        sensitivity_rows=[(r["parameter"], _fmt(r["spearman"])) for r in s.sensitivity],
        worst_rows=[(str(w["run"]), *(_fmt(w[k]) for k in s.parameters), _fmt(w["target"]),
                     _fmt(w["sup_r_last"]), _fmt(w["r_bound"]), w["status"]) for w in s.worst],
        figures=figures,
    )


def robustness_section(summary: Any, runs: Any = None, *, prefix: str = "fig-robustness") -> dict[str, Any]:
    """The report's robustness section (:func:`robustness_figures` and :func:`robustness_html`).

    Parameters
    ----------
    summary : RobustnessSummary
    runs : pandas.DataFrame, optional
        The runs table (for the histograms).
    prefix : str
        HTML id prefix of the figures.

    Returns
    -------
    dict
        ``{"title": str, "html": str, "table": list of dict}``: ``html`` is escaped text,
        tables and inline SVG figures, ready to insert; ``table`` is the headline figures as
        rows ``{"quantity", "value", "unit"}``.
    """
    from .base import figure_cells

    figs = list(figure_cells(robustness_figures(summary, runs, prefix=prefix)).values())
    return {"title": f"Robustness: sweep {summary.name}", "html": robustness_html(summary, figs),
            "table": _rows(summary)}


def robustness_section_from_folder(folder: Any, *, prefix: str = "fig-robustness") -> dict[str, Any]:
    """:func:`robustness_section` of a finished sweep folder (``OUT/<name>/``, as written by
    ``fsnn sweep``), without rerunning it.

    Parameters
    ----------
    folder : path-like
        The sweep's folder (holding ``summary.json`` and ``runs.parquet`` or ``runs.csv``).
    prefix : str
        HTML id prefix of the figures.

    Returns
    -------
    dict
        As :func:`robustness_section`.

    Raises
    ------
    ConfigError
        When the folder holds no finished sweep.
    """
    from ..sweep import read_runs, read_summary

    return robustness_section(read_summary(folder), read_runs(folder), prefix=prefix)
