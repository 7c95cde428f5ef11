"""The report's figures of the study (data, fit, gains, closed loop): matplotlib (no
pyplot) rendered to SVG strings by :mod:`.base` (its style, decimation and SVG rules).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .base import COLORS, MAX_POINTS, Figure, decimate, plain, rc, svg_from_figure, thin

if TYPE_CHECKING:
    from .study import RunPart, Study

__all__ = ["Figure", "make_figures", "svg_from_figure", "MAX_POINTS"]


def _unit(name: str, unit: str | None) -> str:
    """``name [unit]``; ``''`` (not known) -> ``"unknown unit"``, None -> no unit (row index)."""
    from ..data.units import show_unit

    return plain(name if unit is None else f"{name} [{show_unit(unit)}]")


def normal_probability(x: np.ndarray, n_points: int = 600) -> tuple[np.ndarray, np.ndarray,
                                                                     tuple[np.ndarray, np.ndarray]]:
    """Points of a normal probability (Q-Q) plot of ``x`` and the line through its quartiles.

    Parameters
    ----------
    x : ndarray
        Samples (e.g. residuals).
    n_points : int
        Points drawn (evenly spaced in probability, the extremes kept).

    Returns
    -------
    quantiles, values : ndarray
        Standard normal quantiles and the sorted samples at them.
    line : (ndarray, ndarray)
        Two points of the reference line ``q25 + (z - z25) (q75 - q25) / (z75 - z25)``.
    """
    from scipy.stats import norm

    xs = np.sort(np.asarray(x, dtype=float)[np.isfinite(x)])
    m = xs.size
    if m == 0:
        return np.zeros(0), np.zeros(0), (np.zeros(2), np.zeros(2))
    idx = np.unique(np.linspace(0, m - 1, min(m, n_points)).round().astype(int))
    z = norm.ppf((idx + 0.5) / m)  # Hazen plotting positions
    q25, q75 = np.quantile(xs, [0.25, 0.75])
    z25, z75 = norm.ppf([0.25, 0.75])
    slope = (q75 - q25) / (z75 - z25)
    zl = np.array([z[0], z[-1]])
    return z, xs[idx], (zl, q25 + (zl - z25) * slope)


def _legend(a: Any, fontsize: float = 7.0, ncol: int | None = None, **kw: Any) -> None:
    """Ask for a legend above the axes, under the title (placed by :func:`_place_legends` when
    the figure is finished, so a title set afterwards keeps its room): never on the data."""
    pending = a.figure.__dict__.setdefault("_fsnn_legends", [])
    pending.append((a, fontsize, ncol, kw))


def _place_legends(fig: Any) -> None:
    """Put the requested legends above their axes, in as few rows as fit the axes' width,
    lift the titles over them and make room at the top of the figure."""
    top = fig.subplotpars.top
    for a, fontsize, ncol, kw in fig.__dict__.pop("_fsnn_legends", []):
        handles, labels = a.get_legend_handles_labels()
        if not handles:
            continue
        n = len(labels)
        width_in = a.get_position().width * fig.get_figwidth()
        # a label's width at this size is about 0.55 em per character, plus the handle
        per = max(len(str(lab)) for lab in labels) * 0.55 * fontsize / 72 + 0.45
        cols = ncol or max(1, min(n, int(width_in // per)))
        rows = math.ceil(n / cols)
        a.legend(handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=cols, frameon=False,
                 fontsize=fontsize, borderaxespad=0.15, handlelength=1.6, columnspacing=1.0,
                 handletextpad=0.5, **kw)
        pad = rows * fontsize * 1.45 + fontsize * 1.3 + 4  # rows of labels, the frame's padding, a gap
        a.set_title(a.get_title(), pad=pad)
        need = (pad + 13) / 72 + 0.06
        top = min(top, 1 - need / fig.get_figheight())
    if top < fig.subplotpars.top:
        fig.subplots_adjust(top=top)


class _Builder:
    def __init__(self) -> None:
        from matplotlib.figure import Figure as MplFigure

        self._cls = MplFigure
        self.figures: list[Figure] = []

    def new(self, w: float = 7.2, h: float = 2.6, nrows: int = 1, ncols: int = 1,
            **kw: Any) -> tuple[Any, Any]:
        # fixed margins in inches (constrained layout and tight bounding boxes cost a
        # full text layout per draw: most of the build time)
        fig = self._cls(figsize=(w, h))
        axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
        fig.subplots_adjust(left=0.72 / w, right=1 - 0.12 / w, bottom=0.45 / h, top=1 - 0.28 / h,
                            wspace=0.28 if ncols > 1 else 0.2,
                            hspace=min(0.5, 0.3 * nrows / max(h - 0.7, 0.5)))
        return fig, axes

    def add(self, fig: Any, fig_id: str, section: str, caption: str) -> None:
        _place_legends(fig)
        self.figures.append(Figure(fig_id, section, caption, svg_from_figure(fig, fig_id, caption)))


# ------------------------------------------------------------------------------- data
def _data(b: _Builder, s: Study) -> None:
    fp, f = s.fit, s.recipe.fit
    ds = fp.result.dataset
    names = [f.target, *f.inputs, *f.linear]
    tname = s.recipe.data.time or "row"
    fig, ax = b.new(7.2, 1.35 * len(names) + 0.5, len(names), 1, sharex=True)
    n = fp.n_estimation
    for i, nm in enumerate(names):
        a = ax[i, 0]
        y = fp.y if nm == f.target else ds.column(nm)
        a.plot(*decimate(fp.t, y), color=COLORS[i % len(COLORS)], lw=0.7)
        a.set_ylabel(_unit(nm, ds.units.get(nm, "")))
        if n < fp.t.size:
            a.axvline(fp.t[n], color="k", lw=0.8, ls="--")
    ax[0, 0].set_title("Logged signals (dashed line: start of the validation part)")
    ax[-1, 0].set_xlabel(_unit(tname, ds.units.get(tname, "s") if s.recipe.data.time else None))
    b.add(fig, "fig-data-signals", "data", "The signals used by the fit, over time; the "
          "validation part (right of the dashed line) is never used for fitting.")

    fig, ax = b.new(7.2, 3.0)
    a = ax[0, 0]
    idx = thin(fp.y.size)
    est = idx[idx < n]
    val = idx[idx >= n]
    a.scatter(fp.velocity[est], fp.friction[est], s=2, alpha=0.35, lw=0, label="estimation",
              rasterized=True, color=COLORS[0])
    a.scatter(fp.velocity[val], fp.friction[val], s=2, alpha=0.35, lw=0, label="validation",
              rasterized=True, color=COLORS[1])
    if fp.truth is not None:
        a.scatter(fp.velocity[idx], fp.truth[idx], s=1.5, lw=0, color="k", alpha=0.5,
                  label=plain(f"{s.recipe.data.truth} (true)"), rasterized=True)
    ylab = f.target if not f.linear else f"{f.target} - linear terms"
    a.set_xlabel(_unit(fp.velocity_name, fp.velocity_unit))
    a.set_ylabel(_unit(ylab, fp.target_unit))
    a.set_title("Friction against velocity")
    _legend(a, markerscale=4)
    b.add(fig, "fig-data-friction", "data", "Friction (the target minus the fitted linear "
          "terms) against velocity, each sample a dot.")


# -------------------------------------------------------------------------------- fit
def _fit(b: _Builder, s: Study) -> None:
    fp, f = s.fit, s.recipe.fit
    n = fp.n_estimation
    tname = s.recipe.data.time or "row"
    tlabel = _unit(tname, fp.result.dataset.units.get(tname, "s") if s.recipe.data.time else None)
    parts = [("estimation", slice(0, n))]
    if n < fp.y.size:
        parts.append(("validation", slice(n, fp.y.size)))
    fig, ax = b.new(7.2, 2.6, 1, len(parts))
    for j, (lab, sl) in enumerate(parts):
        a = ax[0, j]
        t = fp.t[sl]
        a.plot(*decimate(t, fp.y[sl]), color="#888888", lw=0.8, label="data")
        a.plot(*decimate(t, fp.y_hat[sl]), color=COLORS[0], lw=0.9, label="FSNN fit")
        a.set_title(f"{lab} part")
        a.set_xlabel(tlabel)
        if j == 0:
            a.set_ylabel(_unit(f.target, fp.target_unit))
            _legend(a)
    b.add(fig, "fig-fit-time", "fit", "The FSNN (with its linear terms) against the data, on "
          "the estimation part and on the held-back validation part.")

    res = fp.y - fp.y_hat
    fig, ax = b.new(7.2, 2.6, 1, 2, width_ratios=[2.3, 1.4])
    a = ax[0, 0]
    a.plot(*decimate(fp.t[:n], res[:n]), lw=0.6, color=COLORS[0], label="estimation")
    if n < res.size:
        a.plot(*decimate(fp.t[n:], res[n:]), lw=0.6, color=COLORS[1], label="validation")
    a.set_xlabel(tlabel)
    a.set_ylabel(_unit("residual", fp.target_unit))
    _legend(a)
    a.set_title("Residuals y - y_hat")
    h = ax[0, 1]
    qz, qr, line = normal_probability(res[:n])
    h.plot(qz, qr, ".", ms=2.0, color=COLORS[0], rasterized=True)
    h.plot(line[0], line[1], "-", lw=0.9, color="#333333")
    h.set_xlabel("normal quantile")
    h.set_ylabel(_unit("residual", fp.target_unit))
    h.set_title("normal probability")
    b.add(fig, "fig-fit-residuals", "fit", "Residuals over time, and their normal probability plot "
          "(estimation part): sorted residuals against the quantiles of a normal distribution; "
          "Gaussian residuals lie on the line through the quartiles, heavy tails bend away at "
          "the ends.")

    acf = fp.result.residual_acf
    fig, ax = b.new(7.2, 2.3)
    a = ax[0, 0]
    lags, vals, band = np.asarray(acf["lags"]), np.asarray(acf["acf"]), float(acf["band"])
    a.vlines(lags, 0, vals, color=COLORS[0], lw=1.4)
    a.plot(lags, vals, "o", ms=2.5, color=COLORS[0])
    a.axhspan(-band, band, color=COLORS[2], alpha=0.2, label=f"95 % band ±{band:.3g}")
    a.axhline(0, color="k", lw=0.6)
    a.set_xlabel("lag [samples]")
    a.set_ylabel("autocorrelation")
    a.set_title(f"Residual autocorrelation (estimation part): "
                f"{100 * float(acf['fraction_outside']):.0f} % of lags 1..{int(lags[-1])} outside the band")
    _legend(a)
    b.add(fig, "fig-fit-acf", "fit", "Normalised autocorrelation of the estimation residuals with "
          "the 95 % whiteness band 1.96/sqrt(n); white residuals stay inside it.")

    hist = np.asarray(fp.delta.model.loss_history_, dtype=float)
    fig, ax = b.new(7.2, 2.4)
    a = ax[0, 0]
    ls = 0.5 * fp.result.estimation.rmse ** 2
    if hist.size:
        a.plot(np.arange(1, hist.size + 1), hist, "o-", ms=2.5, color=COLORS[0],
               label="delta rule: mean e^2/2 per epoch")
        vals = np.concatenate([hist, [ls]]) if math.isfinite(ls) and ls > 0 else hist
        vals = vals[np.isfinite(vals) & (vals > 0)]
        if vals.size and float(np.max(vals)) > 20 * float(np.min(vals)):
            a.set_yscale("log")  # a log axis only when the curve spans decades
            _few_log_ticks(a)
    if f.method == "lstsq" and math.isfinite(ls) and ls > 0:
        a.axhline(ls, color=COLORS[1], ls="--", label="least squares (estimation)")
    a.set_xlabel("epoch")
    a.set_ylabel(_unit("loss", f"({fp.target_unit})^2" if fp.target_unit else ""))
    eta = fp.delta.model.learning_rate_
    a.set_title(f"Delta-rule learning curve (eta = {eta:.4g})")
    _legend(a)
    b.add(fig, "fig-fit-delta", "fit", "Learning curve of the delta rule (paper eq. 7) at the "
          "learning rate of the table below, against the least-squares optimum.")

    fig, ax = b.new(7.2, 3.1)
    a = ax[0, 0]
    idx = thin(fp.y.size, 4000)
    a.scatter(fp.velocity[idx], fp.friction[idx], s=2, color="#999999", alpha=0.4, lw=0,
              rasterized=True, label="data")
    v = fp.velocity
    vg = np.linspace(float(np.min(v)), float(np.max(v)), 801)
    if fp.grid_v is not None and fp.grid_f is not None:
        a.plot(fp.grid_v, fp.grid_f, color=COLORS[0], lw=1.6, label="FSNN")
    else:
        a.scatter(v[idx], fp.friction_hat[idx], s=2, color=COLORS[0], lw=0, rasterized=True,
                  label="FSNN (at the samples)")
    for i, bl in enumerate(s.baselines):
        if bl.model is None:
            continue
        a.plot(vg, np.asarray(bl.model(vg), dtype=float), lw=1.1, color=COLORS[(i + 1) % len(COLORS)],
               ls=("--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1)))[i % 5],
               label=f"{bl.name} (val. RMSE {bl.rmse_validation:.3g})")
    a.set_xlabel(_unit(fp.velocity_name, fp.velocity_unit))
    a.set_ylabel(_unit("friction", fp.target_unit))
    a.set_title("FSNN against parametric friction models fitted to the same data")
    _legend(a, markerscale=4)
    b.add(fig, "fig-fit-baselines", "fit", "The FSNN friction curve beside the parametric "
          "models (least squares on the estimation part); RMSE on the validation part in the legend.")


# ------------------------------------------------------------------------------ gains
def _gains(b: _Builder, s: Study) -> None:
    gc = s.gains
    if gc is None:  # an identification-only recipe
        return
    a_gain = gc.kv + gc.damping
    bnd = float(gc.eps.eps_bound) + float(gc.disturbance_bound)
    rr = gc.r_bound
    fig, ax = b.new(7.2, 2.6, 1, 2)
    a = ax[0, 0]
    rmax = 2.5 * rr if math.isfinite(rr) and rr > 0 else 1.0
    r = np.linspace(-rmax, rmax, 801)
    a.plot(r, -a_gain * r ** 2 + np.abs(r) * bnd, color=COLORS[0],
           label="L' bound -(K_v+B) r^2 + |r|(eps_N+b_d)")
    a.axhline(0, color="k", lw=0.6)
    for sgn in (-1, 1):
        a.axvline(sgn * rr, color=COLORS[1], ls="--", lw=0.9,
                  label="claimed |r| bound" if sgn > 0 else None)
    cert = gc.certificate
    if cert is not None and "r" in cert.argmax:
        a.plot([cert.argmax["r"]], [cert.max_derivative], "o", color=COLORS[3],
               label=f"certificate: max L' = {cert.max_derivative:.2g} W")
    a.set_xlabel(_unit("r", s.units["velocity"]))
    a.set_ylabel("L' [W]")
    a.set_title("Lyapunov derivative against r")
    _legend(a, fontsize=6.5)
    p = ax[0, 1]
    poles = np.asarray(gc.loop.poles)
    p.plot(poles.real, poles.imag, "x", ms=8, mew=2, color=COLORS[1])
    for z in poles:
        p.annotate(f"{z.real:.4g}", (z.real, z.imag), textcoords="offset points", xytext=(0, 8),
                   ha="center", fontsize=7)
    p.axvline(0, color="k", lw=0.6)
    lo = min(float(np.min(poles.real)) * 1.3, -1.0)
    p.set_xlim(lo, -0.08 * lo)
    p.set_ylim(-0.5 * abs(lo), 0.5 * abs(lo))
    p.set_xlabel("Re [1/s]")
    p.set_ylabel("Im [1/s]")
    p.set_title("Poles of the error loop")
    b.add(fig, "fig-gains", "gains", "Left: the Lyapunov derivative bound of paper eq. 39 and "
          "the largest L' the CasADi certificate found outside the claimed set. Right: poles of "
          "the linear (e, r) error loop (python-control).")


# ------------------------------------------------------------------------ closed loop
def _run_figs(b: _Builder, s: Study, i: int, rp: RunPart) -> None:
    res = rp.result
    t = res.t
    slug = f"run{i + 1}"
    fig, ax = b.new(7.2, 2.5, 1, 2, width_ratios=[3, 1.3])
    a = ax[0, 0]
    for nm, lab, c in (("tau", "tau (applied)", "#333333"), ("tau_pd", "K_v r (PD part)", COLORS[0]),
                       ("tau_fsnn", "adaptive part" if rp.kind != "exact" else "compensation",
                        COLORS[1])):
        a.plot(*decimate(t, res[nm]), lw=0.8, color=c, label=lab)
    a.set_xlabel("t [s]")
    a.set_ylabel("torque [N m]")
    a.set_title(plain(f"{rp.label}: control torque split"))
    _legend(a, fontsize=6.5)
    z = ax[0, 1]
    w = t >= t[-1] - min(rp.metrics["last_window"], 5.0)
    for nm, c in (("tau", "#333333"), ("tau_pd", COLORS[0]), ("tau_fsnn", COLORS[1])):
        z.plot(t[w], res[nm][w], lw=0.8, color=c)
    z.set_title("last seconds")
    z.set_xlabel("t [s]")
    b.add(fig, f"fig-{slug}-torque", "closed_loop", f"{rp.label}: applied torque and its PD and "
          "adaptive parts.")

    what = {"pd_fsnn": "FSNN output W^T phi", "regressor": "regressor estimate Y theta",
            "exact": "exact compensation"}.get(rp.kind, "adaptive part")
    fig, ax = b.new(7.2, 2.5, 1, 2, width_ratios=[3, 1.3])
    a = ax[0, 0]
    a.plot(*decimate(t, res["friction"]), lw=0.8, color="#333333", label="true friction")
    a.plot(*decimate(t, res["tau_fsnn"]), lw=0.8, color=COLORS[1], label=what)
    a.set_xlabel("t [s]")
    a.set_ylabel("torque [N m]")
    a.set_title(plain(f"{rp.label}: {what.split(' W^T')[0]} against the true friction"))
    _legend(a, fontsize=6.5)
    z = ax[0, 1]
    z.plot(t[w], res["friction"][w], lw=0.8, color="#333333")
    z.plot(t[w], res["tau_fsnn"][w], lw=0.8, color=COLORS[1])
    z.set_title("last seconds")
    z.set_xlabel("t [s]")
    b.add(fig, f"fig-{slug}-friction", "closed_loop", f"{rp.label}: the {what.split(' W^T')[0]} "
          "and the friction acting on the wheel over time"
          + (" (paper figures 7 and 8)." if rp.kind == "pd_fsnn" else "."))

    if rp.moments:
        fig, ax = b.new(7.2, 3.0)
        a = ax[0, 0]
        fr = res.scenario.plant.friction
        v = res["q_dot"]
        vg = np.linspace(float(np.min(v)), float(np.max(v)), 801)
        if fr is not None:
            a.plot(vg, np.asarray(fr(vg), dtype=float), color="#333333", lw=1.6, label="true F(v)")
        cmap = _viridis(len(rp.moments))
        for (tk, vv, ff), c in zip(rp.moments, cmap):
            # dots, not lines: with two inputs the frozen network traces loops over velocity
            a.scatter(vv, ff, s=2.5, lw=0, color=c, label=f"W at t = {tk:g} s", rasterized=True)
        a.set_xlabel("velocity q_dot [rad/s]")
        a.set_ylabel("friction [N m]")
        w0, w1 = rp.window
        a.set_title(plain(f"{rp.label}: the network frozen at several moments"))
        _legend(a, fontsize=6.5, markerscale=3)
        b.add(fig, f"fig-{slug}-moments", "closed_loop", f"{rp.label}: the FSNN with its weights "
              f"W(t_k) at several moments, evaluated on the inputs of t = {w0:.3g}..{w1:.3g} s and "
              "drawn against the measured velocity, beside the true friction curve.")


def _few_log_ticks(a: Any) -> None:
    """Major decades only (minor log ticks are dozens of Tick objects: slow, and clutter)."""
    from matplotlib.ticker import LogLocator, NullLocator

    a.yaxis.set_major_locator(LogLocator(base=10, numticks=8))
    a.yaxis.set_minor_locator(NullLocator())


def _viridis(n: int) -> list[Any]:
    from matplotlib import colormaps

    cm = colormaps["viridis"]
    return [cm(x) for x in np.linspace(0.05, 0.85, max(n, 1))]


def _closed_loop(b: _Builder, s: Study) -> None:
    if not s.runs:
        return
    ref = s.runs[0].result
    fig, ax = b.new(7.2, 2.4, 1, 2)
    a = ax[0, 0]
    a.plot(*decimate(ref.t, ref["q_d"]), color="#333333", lw=1.0, label="q_d")
    a.set_xlabel("t [s]")
    a.set_ylabel("q_d [rad]")
    a.set_title("Desired trajectory")
    c = ax[0, 1]
    fr = ref.scenario.plant.friction
    vmax = float(np.max(np.abs(ref["q_d_dot"]))) * 1.2 or 1.0
    vg = np.linspace(-vmax, vmax, 1001)
    if fr is not None:
        c.plot(vg, np.asarray(fr(vg), dtype=float), color=COLORS[1], lw=1.4)
    c.set_xlabel("velocity [rad/s]")
    c.set_ylabel("F(v) [N m]")
    c.set_title(plain(f"Plant friction ({fr.name if fr is not None else 'none'})"))
    b.add(fig, "fig-cl-reference", "closed_loop", "The desired trajectory and the plant's friction "
          "characteristic (paper figures 5 and 6).")

    fig, ax = b.new(7.2, 3.0)
    a = ax[0, 0]
    for i, rp in enumerate(s.runs):
        t, e = rp.result.t, np.abs(rp.result["e"])
        td, ed = decimate(t, e)
        a.semilogy(td, np.maximum(ed, 1e-9), lw=0.8, color=COLORS[i % len(COLORS)],
                   label=plain(rp.label))
    _few_log_ticks(a)
    if s.gains is not None and math.isfinite(s.gains.e_bound):
        a.axhline(s.gains.e_bound, color="k", ls="--", lw=0.8, label="ultimate |e| bound")
    a.set_xlabel("t [s]")
    a.set_ylabel("|e| [rad]")
    a.set_title("Tracking error of every run")
    _legend(a, fontsize=6.5)
    b.add(fig, "fig-cl-error", "closed_loop", "Tracking error |e| = |q_d - q| on a log scale, "
          "with the ultimate bound of the design check.")

    adaptive = [rp for rp in s.runs if rp.kind in ("pd_fsnn", "regressor")]
    if adaptive:
        fig, ax = b.new(7.2, 2.5)
        a = ax[0, 0]
        for i, rp in enumerate(s.runs):
            if rp in adaptive:
                a.plot(*decimate(rp.result.t, rp.result["w_norm"]), lw=0.9,
                       color=COLORS[i % len(COLORS)], label=plain(rp.label))
        a.set_xlabel("t [s]")
        a.set_ylabel("||W|| (||theta|| for the regressor)")
        a.set_title("Weight-norm convergence")
        _legend(a, fontsize=6.5)
        b.add(fig, "fig-cl-weights", "closed_loop", "Norm of the adaptive weights over time.")
    for i, rp in enumerate(s.runs):
        if rp.kind in ("pd_fsnn", "regressor", "exact") and rp.result.status == "ok":
            _run_figs(b, s, i, rp)


#: what :func:`make_figures` draws, in the report's order
PARTS = ("data", "fit", "gains", "closed loop", "sections")


def make_figures(study: Study, *, progress: Callable[[str], None] | None = None,
                 parts: tuple[str, ...] = PARTS) -> list[Figure]:
    """Render every figure of the report (or some of its parts).

    Parameters
    ----------
    study : Study
    progress : callable, optional
        Called with one line per section.
    parts : tuple of str
        Among :data:`PARTS`: ``data``, ``fit`` (with the residual analysis and the
        simulation error), ``gains``, ``closed loop`` and ``sections`` (robustness,
        machine, hunting); the first three need only the fit, so they can be drawn while the
        closed loops run.

    Returns
    -------
    list of Figure
        In report order; ids are unique.
    """
    import matplotlib

    bad = set(parts) - set(PARTS)
    if bad:
        raise ValueError(f"make_figures: unknown parts {sorted(bad)}; choose among {PARTS}")
    # no pyplot: Figure objects render through the SVG backend (Agg for rasterised parts),
    # whatever backend the caller's session uses
    b = _Builder()
    with matplotlib.rc_context(rc()):  # type: ignore[arg-type]
        for name, fn in (("data", _data), ("fit", _fit), ("gains", _gains),
                         ("closed loop", _closed_loop)):
            if name not in parts:
                continue
            n0 = len(b.figures)
            fn(b, study)
            if name == "fit":  # residual analysis and simulation error, after the fit's
                from .ident_figures import report_figures

                for fig_id, section, caption, mfig in report_figures(study, max_points=MAX_POINTS):
                    b.add(mfig, fig_id, section, caption)
            if progress:
                progress(f"figures: {name} ({len(b.figures) - n0})")
        if "sections" in parts:  # the sections after the closed loop, in the report's order
            n0 = len(b.figures)
            if study.robustness is not None:
                from .robustness import robustness_figures

                b.figures += robustness_figures(*study.robustness)
            if study.machine is not None:
                from .machine import machine_figures

                b.figures += machine_figures(study.machine)
            if study.hunting is not None:
                from .hunting import hunting_figures

                b.figures += hunting_figures(study.hunting)
            if progress and len(b.figures) > n0:
                progress(f"figures: sections ({len(b.figures) - n0})")
    return b.figures
