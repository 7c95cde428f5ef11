"""The report's hunting section: a loop with integral action, simulated past its transient,
beside the describing-function and switch-model predictions
(:func:`fsnn_toolbox.design.hunting.hunting_check`).

A recipe asks for it with ``[hunting] scenario = "hunting_lugre_pid"`` (a shipped name or a
scenario file relative to the recipe; optional ``model``, a fitted model file whose static
band feeds the predictions).  :func:`hunting_section` returns the section's content for
the report template: escaped text, a table and an inline SVG figure.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .base import Figure, fmt_text, plain, rc, svg_from_figure

__all__ = ["hunting_section", "hunting_study", "hunting_figures", "hunting_html", "hunting_rows", "HuntingStudy"]

_fmt = fmt_text


def _figure(res: Any, hr: Any, prefix: str) -> Figure:
    import matplotlib
    from matplotlib.figure import Figure as MplFigure

    cap = ("Position (top) and integrator state (bottom) of the hunting run; red dots: the slip "
           "onsets (the Poincare section); grey: the transient discarded.")
    with matplotlib.rc_context(rc()):  # type: ignore[arg-type]
        fig = MplFigure(figsize=(7.6, 3.6))
        ax = fig.subplots(2, 1, sharex=True)
        ax[0].plot(res.t, res["q"], lw=0.8)
        for t_on, q_on, _d in hr.onsets:
            ax[0].plot(t_on, q_on, ".", color="C3", ms=4)
        ax[0].axvspan(float(res.t[0]), hr.transient_s, color="0.9")
        ax[0].set_ylabel(plain("q"))
        if "integral" in res.columns:
            ax[1].plot(res.t, res["integral"], lw=0.8)
            ax[1].set_ylabel(plain("integral of e"))
        else:
            ax[1].plot(res.t, res["q_dot"], lw=0.8)
            ax[1].set_ylabel(plain("q'"))
        ax[1].set_xlabel("t [s]")
        fig.subplots_adjust(left=0.1, right=0.98, bottom=0.14, top=0.96, hspace=0.12)
        fid = f"{prefix}-trajectory"
        return Figure(fid, "hunting", cap, svg_from_figure(fig, fid, cap))


@dataclass
class HuntingStudy:
    """A hunting loop simulated past its transient beside the two predictions
    (:func:`hunting_study`).

    Attributes
    ----------
    scenario : Scenario
    check : HuntingCheck
        With its ``simulation`` and ``df_agrees`` filled in.
    result : SimulationResult
        The simulated run (for the figure).
    """

    scenario: Any
    check: Any
    result: Any

    @property
    def table(self) -> list[dict[str, Any]]:
        """Rows ``source, hunting, amplitude, slip_interval_s, period_s``: the simulation, the
        describing function and the switch model."""
        hr, sw, df = self.check.simulation, self.check.switch_model, self.check.df_prediction
        return [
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


def hunting_study(scenario: Any, *, model_file: Any = None) -> HuntingStudy:
    """Simulate the loop past its transient and set the predictions beside it.

    Parameters
    ----------
    scenario : Scenario
        The loop (a PID or PI cascade with a step reference, typically).
    model_file : path-like, optional
        A fitted model file: its static band feeds the predictions.

    Returns
    -------
    HuntingStudy
    """
    from ..design.hunting import df_agrees, hunting_check
    from ..sim.hunting import hunting

    chk = hunting_check(scenario, model_file=model_file, simulate=False)
    hr, res = hunting(scenario)
    chk.simulation = hr
    chk.df_agrees = (None if chk.df_prediction is None
                     else df_agrees(chk.df_prediction, hr.hunting, hr.amplitude, hr.period_s))
    return HuntingStudy(scenario, chk, res)


def hunting_rows(hs: HuntingStudy, *, expect: str | None = None,
                 max_amplitude: float | None = None) -> list[Any]:
    """The verdict rows of a hunting study, when the recipe asks for them.

    * ``hunting``: the simulated loop hunts (``expect = "hunting"``) or does not
      (``"no_hunting"``): value 1 or 0 against the expected 1 or 0;
    * ``hunting_amplitude``: the simulated hunting's amplitude (0 without hunting) is at
      most ``max_amplitude``.

    Parameters
    ----------
    hs : HuntingStudy
    expect : {"hunting", "no_hunting"}, optional
    max_amplitude : float, optional
        In the unit of the loop's position.

    Returns
    -------
    list of VerdictRow
        Empty when neither is given.
    """
    import math

    from .verdict import VerdictRow

    hr, chk = hs.check.simulation, hs.check
    name = hs.scenario.name
    preds = (f"the describing function {'predicts no limit cycle' if not chk.df_prediction else 'predicts one'}"
             if chk.df_prediction is not None else "no describing-function prediction")
    sw = chk.switch_model
    preds += "; " + ("no switch-model prediction" if sw is None else
                     f"the switch model predicts {'hunting' if sw.hunting else 'no hunting'}")
    out: list[Any] = []
    if expect is not None:
        want = expect == "hunting"
        out.append(VerdictRow(
            "closed loop", "hunting", float(bool(hr.hunting)), float(want), "", bool(hr.hunting) == want,
            f"the loop {name} simulated past its transient {'hunts' if hr.hunting else 'does not hunt'} "
            f"({hr.reason}); the recipe expects {'hunting' if want else 'none'} ([hunting].expect); {preds}",
            ">=" if want else "<="))
    if max_amplitude is not None:
        amp = (float(hr.amplitude) if hr.amplitude is not None else math.nan) if hr.hunting else 0.0
        out.append(VerdictRow(
            "closed loop", "hunting_amplitude", amp, float(max_amplitude), "", math.isfinite(amp)
            and amp <= max_amplitude,
            f"amplitude of the simulated hunting of {name} past its transient (0: no hunting) "
            "<= [hunting].max_amplitude"))
    return out


def hunting_figures(hs: HuntingStudy, prefix: str = "fig-hunting") -> list[Figure]:
    """The section's figure: position and integrator state of the run, the slip onsets.

    Parameters
    ----------
    hs : HuntingStudy
    prefix : str
        HTML id prefix.

    Returns
    -------
    list of Figure
    """
    return [_figure(hs.result, hs.check.simulation, prefix)]


def hunting_html(hs: HuntingStudy, figures: dict[str, Any], prefix: str = "fig-hunting") -> str:
    """The section's HTML: escaped text, the table and the figure.

    Parameters
    ----------
    hs : HuntingStudy
    figures : dict
        Figure id -> ``{"id", "svg" (Markup), "caption"}`` (the rendered
        :func:`hunting_figures`).
    prefix : str
        Their id prefix.

    Returns
    -------
    str
    """
    from .base import render_fragment

    chk, scenario = hs.check, hs.scenario
    hr = chk.simulation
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
    return render_fragment(
        "hunting.html.j2", intro=intro, note=note,
        rows=[[_fmt(r[k]) for k in ("source", "hunting", "amplitude", "slip_interval_s", "period_s")]
              for r in hs.table],
        figure=figures[f"{prefix}-trajectory"])


def hunting_section(scenario: Any, *, model_file: Any = None, prefix: str = "fig-hunting") -> dict[str, Any]:
    """The report's hunting section in one call (:func:`hunting_study`,
    :func:`hunting_figures`, :func:`hunting_html`).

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
    from .base import figure_cells

    hs = hunting_study(scenario, model_file=model_file)
    figs = figure_cells(hunting_figures(hs, prefix))
    return {"title": f"Hunting: {scenario.name}", "html": hunting_html(hs, figs, prefix), "table": hs.table,
            "check": hs.check.to_dict()}
