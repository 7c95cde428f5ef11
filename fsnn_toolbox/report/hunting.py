"""The report's hunting section: a loop with integral action, simulated past its transient,
beside the describing-function and switch-model predictions
(:func:`fsnn_toolbox.design.hunting.hunting_check`).

A recipe asks for it with ``[hunting] scenario = "hunting_lugre_pid"`` (a shipped name or a
scenario file relative to the recipe; optional ``model``, a fitted model file whose static
band feeds the predictions).  :func:`hunting_section` returns the section's content for
the report template: escaped text, a table and an inline SVG figure.
"""

from __future__ import annotations

from typing import Any

from .figures import Figure, _plain, _rc, svg_from_figure

__all__ = ["hunting_section"]


def _fmt(x: Any, nd: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.{nd}g}"
    return str(x)


def _figure(res: Any, hr: Any, prefix: str) -> Figure:
    import matplotlib
    from matplotlib.figure import Figure as MplFigure

    cap = ("Position (top) and integrator state (bottom) of the hunting run; red dots: the slip "
           "onsets (the Poincare section); grey: the transient discarded.")
    with matplotlib.rc_context(_rc()):  # type: ignore[arg-type]
        fig = MplFigure(figsize=(7.6, 3.6))
        ax = fig.subplots(2, 1, sharex=True)
        ax[0].plot(res.t, res["q"], lw=0.8)
        for t_on, q_on, _d in hr.onsets:
            ax[0].plot(t_on, q_on, ".", color="C3", ms=4)
        ax[0].axvspan(float(res.t[0]), hr.transient_s, color="0.9")
        ax[0].set_ylabel(_plain("q"))
        if "integral" in res.columns:
            ax[1].plot(res.t, res["integral"], lw=0.8)
            ax[1].set_ylabel(_plain("integral of e"))
        else:
            ax[1].plot(res.t, res["q_dot"], lw=0.8)
            ax[1].set_ylabel(_plain("q'"))
        ax[1].set_xlabel("t [s]")
        fig.subplots_adjust(left=0.1, right=0.98, bottom=0.14, top=0.96, hspace=0.12)
        fid = f"{prefix}-trajectory"
        return Figure(fid, "hunting", cap, svg_from_figure(fig, fid, cap))


def hunting_section(scenario: Any, *, model_file: Any = None, prefix: str = "fig-hunting") -> dict[str, Any]:
    """The report's hunting section.

    Parameters
    ----------
    scenario : Scenario
        The loop (a PID or PI cascade with a step reference, typically).
    model_file : path-like, optional
        A fitted model file: its static band feeds the predictions.
    prefix : str
        HTML id prefix of the figure.

    Returns
    -------
    dict
        ``{"title": str, "html": str, "table": list of dict, "check": dict}``: ``html`` is
        escaped text, the table and the inline SVG figure; ``check`` is
        :meth:`HuntingCheck.to_dict`.
    """
    from markupsafe import Markup

    from ..design.hunting import hunting_check
    from ..sim.hunting import hunting
    from .render import _render_fragment

    chk = hunting_check(scenario, model_file=model_file, simulate=False)
    hr, res = hunting(scenario)
    chk.simulation = hr
    from ..design.hunting import df_agrees

    chk.df_agrees = (None if chk.df_prediction is None
                     else df_agrees(chk.df_prediction, hr.hunting, hr.amplitude, hr.period_s))
    sw = chk.switch_model
    df = chk.df_prediction
    rows: list[dict[str, Any]] = [
        {"source": "simulation", "hunting": hr.hunting, "amplitude": hr.amplitude,
         "slip_interval_s": hr.slip_interval_s, "period_s": hr.period_s},
        {"source": "describing function", "hunting": None if df is None else bool(df),
         "amplitude": df[0]["position_amplitude"] if df else None, "slip_interval_s": None,
         "period_s": df[0]["period_s"] if df else None},
        {"source": "switch model (Coulomb + static band)", "hunting": None if sw is None else sw.hunting,
         "amplitude": None if sw is None else sw.amplitude,
         "slip_interval_s": None if sw is None else sw.slip_interval_s,
         "period_s": None if sw is None else sw.period_s},
    ]
    c = scenario.controller
    gains = ", ".join(f"{k} = {getattr(c, k):g}" for k in ("kp", "kd", "ki") if getattr(c, k))
    intro = (f"Scenario {scenario.name}: controller {c.kind} ({gains}); {hr.reason}. "
             + chk.expectation[0].upper() + chk.expectation[1:] + ". "
             + ("" if chk.df_agrees is None else "The describing function "
                + ("agrees" if chk.df_agrees else "does not agree") + " with the simulation."))
    note = ("Friction for the predictions: " + chk.friction_source + ". "
            + "Transient discarded: " + _fmt(hr.transient_s) + " s of " + _fmt(hr.duration_s) + " s; "
            + "stuck " + _fmt(None if hr.stick_fraction is None else 100 * hr.stick_fraction, 3)
            + " % of the time. "
            + "The describing function of a static friction curve misses the cycle: it is made "
              "by sticking, where the friction is not a function of the velocity."
            + "".join(" " + n + "." for n in chk.notes))
    f = _figure(res, hr, prefix)
    html = _render_fragment(
        "hunting.html.j2", intro=intro, note=note,
        rows=[[_fmt(r[k]) for k in ("source", "hunting", "amplitude", "slip_interval_s", "period_s")]
              for r in rows],
        figure={"id": f.id, "svg": Markup(f.svg), "caption": f.caption})
    return {"title": f"Hunting: {scenario.name}", "html": html, "table": rows,
            "check": chk.to_dict()}
