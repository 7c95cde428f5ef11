"""Figures of the ident stage: measured against simulated output, and residual analysis
(MATLAB's ``compare`` and ``resid`` plots).  matplotlib without pyplot (Agg)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

__all__ = ["compare_figure", "resid_figure", "save_figure", "report_figures"]


def _label(name: str, unit: str) -> str:
    from ..data.units import show_unit

    return f"{name} [{show_unit(unit)}]".replace("$", r"\$")


def _envelope(t: np.ndarray, *ys: np.ndarray, n: int | None) -> tuple[np.ndarray, ...]:
    """At most about ``n`` points per line (the report's envelope decimation; None: all)."""
    if n is None or t.size <= n:
        return (t, *ys)
    from .base import decimate

    return decimate(t, *ys, n=n)


def compare_figure(result: Any, *, max_points: int | None = None) -> Any:
    """Measured and simulated (or predicted) output over time, and their difference.

    Parameters
    ----------
    result : CompareResult
        From :func:`fsnn_toolbox.ident.compare_log`.
    max_points : int, optional
        Draw at most about this many points per line (an envelope keeps the extremes);
        default all.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fr = result.frame
    sk = result.skip
    t = np.asarray(fr.iloc[:, 0])[sk:]
    y = np.asarray(fr[result.output])[sk:]
    yh = np.asarray(fr["simulated_position" if result.mode == "simulation" else "prediction"])[sk:]
    fig = Figure(figsize=(8, 5.2), layout="constrained")
    ax, ex = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
    what = "simulated" if result.mode == "simulation" else "predicted"
    ax.plot(*_envelope(t, y, n=max_points), lw=1.0, label="measured")
    ax.plot(*_envelope(t, yh, n=max_points), lw=1.0,
            label=f"{what} (FIT {result.metrics.fit_percent:.1f} %)")
    ax.set_ylabel(_label(result.output, result.units.get("output", "")))
    ax.legend(fontsize=8)
    ex.plot(*_envelope(t, y - yh, n=max_points), lw=0.8, color="C3")
    ex.set_ylabel(_label("error", result.units.get("output", "")))
    ex.set_xlabel(_label(str(fr.columns[0]), result.units.get("time", "s")))
    ax.set_title(f"{result.mode}: RMSE {result.metrics.rmse:.4g} "
                 f"{result.units.get('output', '') or 'unknown unit'}", fontsize=9)
    return fig


def resid_figure(analysis: Any) -> Any:
    """Residual autocorrelation and cross-correlation with the input, with 95 % bands.

    Parameters
    ----------
    analysis : ResidAnalysis
        From :func:`fsnn_toolbox.model.resid.resid`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    n = 2 if analysis.ccf is not None else 1
    fig = Figure(figsize=(8, 2.4 * n), layout="constrained")
    axes = np.atleast_1d(fig.subplots(n, 1))
    axes[0].stem(analysis.lags, analysis.acf, basefmt="k-")
    axes[0].axhspan(-analysis.band, analysis.band, color="C0", alpha=0.15)
    axes[0].set_ylabel("autocorrelation")
    axes[0].set_xlabel("lag [samples]")
    if analysis.ccf is not None:
        axes[1].stem(analysis.xlags, analysis.ccf, basefmt="k-")
        axes[1].axhspan(-analysis.band, analysis.band, color="C0", alpha=0.15)
        axes[1].set_ylabel(f"x-corr with {analysis.input_name}".replace("$", r"\$"))
        axes[1].set_xlabel("lag [samples]")
    fig.suptitle(analysis.verdict(), fontsize=7)
    return fig


def report_figures(study: Any, *, max_points: int = 2400) -> list[tuple[str, str, str, Any]]:
    """The report's residual-analysis and simulation-error figures.

    Parameters
    ----------
    study : Study
        From :func:`fsnn_toolbox.report.run_study`; its ``ident`` part is drawn.
    max_points : int
        Longest line of the simulation figure.

    Returns
    -------
    list of (id, section, caption, matplotlib.figure.Figure)
        Sections ``fit_resid`` (the one-step residuals) and ``fit_compare`` (the
        simulation); empty when the study has no ``ident`` part.
    """
    idn = getattr(study, "ident", None)
    out: list[tuple[str, str, str, Any]] = []
    if idn is None:
        return out
    if idn.resid is not None:
        out.append(("fig-fit-resid", "fit_resid", (
            f"Residual analysis of the one-step fit ({idn.resid_part} part) as MATLAB's resid: "
            "autocorrelation of the residuals and their cross-correlation with the input "
            f"{idn.resid.input_name}, with the 95 % band ±1.96/sqrt(n) (shaded); white residuals "
            "independent of the input stay inside it."), resid_figure(idn.resid)))
    c = idn.compare
    if c is not None:
        out.append(("fig-fit-compare", "fit_compare", (
            f"Simulation error (fsnn compare): the logged {c.output} against the position of the "
            f"fitted plant driven by the logged {c.drive} from the first logged state, and "
            "their difference."), compare_figure(c, max_points=max_points)))
        if c.resid is not None:
            out.append(("fig-fit-compare-resid", "fit_compare", (
                "Residual analysis of the simulated position error: autocorrelation and "
                f"cross-correlation with the drive {c.drive}, with 95 % bands."),
                resid_figure(c.resid)))
    return out


def save_figure(fig: Any, path: str | os.PathLike[str]) -> None:
    """Write a figure as SVG or PNG (by the suffix), atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : path-like
        ``.svg`` or ``.png``.
    """
    import io

    from .._files import write_bytes_atomic
    from ..errors import ParameterError

    ext = os.fspath(path).rsplit(".", 1)[-1].lower() if "." in os.fspath(path) else ""
    if ext not in ("svg", "png"):
        raise ParameterError(f"{os.fspath(path)}: the figure must be .svg or .png")
    buf = io.BytesIO()
    fig.savefig(buf, format=ext, dpi=110)
    write_bytes_atomic(path, buf.getvalue())
