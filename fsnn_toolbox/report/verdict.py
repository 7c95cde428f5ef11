"""The verdict of a report: checks of the identification, the design and the closed loop that
can each fail.

* identification: ``fit_quality`` (one-step validation FIT on the slipping samples, where
  friction is a function of velocity, outside the transitions' windows when the fit drops
  them), ``residual_whiteness`` and ``residual_input_independence`` (Ljung's tests of those
  residuals' autocorrelation and of their cross-correlation with past inputs, evaluated at
  the rate the derivative filter supports: decimated by ``fs / cutoff``), ``inertia`` (the
  identified acceleration coefficient against the design value), and the checks that look
  where friction matters: ``stick_band`` (the model's ``F(0+-)`` against the log's breakaway
  events), ``low_speed_error`` (friction error below a stated velocity, against the log's
  true friction where it has one, else the one-step residual) and ``simulation_fit`` (the
  replay of the logged loop under its own controller, or the free run).  A check the log
  does not allow is a *skipped* row that says why (it neither passes nor fails the verdict);
  ``residual_input_independence`` is always shown that way, with its value: the golden tests
  found it does not tell the poor fit from the true model (:data:`INDEPENDENCE_NOT_JUDGED`);
* design: the checks of :func:`fsnn_toolbox.design.check_gains`;
* closed loop, per adaptive run: ``weights_converged`` (the simulation's own convergence
  criterion, independent of the run's length), ``improvement_over_pd`` (RMS tracking error
  after learning against PD alone's, by a recipe factor) and, for PD + FSNN, the ultimate
  bound of the design check.  A run that did not finish is a failing check, never a
  skipped one.

Every limit comes from the recipe's ``[verdict]`` table (see
:class:`~fsnn_toolbox.report.recipe.VerdictSpec`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import short_repr
from ..sim.controllers import CONTROLLER_KIND_SPECS

__all__ = ["VerdictRow", "identification_rows", "closed_loop_rows", "weights_converged_of",
           "slip_mask", "whiteness_row", "independence_row", "stick_band_row", "low_speed_row",
           "simulation_fit_row", "skipped_row", "information_row", "filter_decimation"]


@short_repr("section", "name", "value", "limit", "unit", "passed")
@dataclass
class VerdictRow:
    """One row of the first-page verdict table.

    Attributes
    ----------
    section : str
        ``"identification"``, ``"design"`` or ``"closed loop"``.
    name : str
        The check's name (``fit_quality``, ``residual_whiteness``, ``inertia``, a design
        check's name, or ``"<run label>: weights_converged"``, ...).
    value, limit : float
        The measured value and the limit it is compared with (NaN when it could not be
        measured: the check then fails).
    unit : str
    passed : bool
    detail : str
        What was compared, and why it failed when it did.
    relation : str
        ``"<="`` or ``">="``: how ``value`` must stand to ``limit`` to pass.
    skipped : bool
        The log does not allow the check (``detail`` says why): it counts as passed, and
        the report shows it as skipped.
    """

    section: str
    name: str
    value: float
    limit: float
    unit: str
    passed: bool
    detail: str
    relation: str = "<="
    skipped: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return dict(self.__dict__)


def _row(section: str, name: str, value: float, limit: float, unit: str, relation: str,
         detail: str) -> VerdictRow:
    ok = math.isfinite(value) and (value <= limit if relation == "<=" else value >= limit)
    return VerdictRow(section, name, float(value), float(limit), unit, bool(ok), detail, relation)


def skipped_row(section: str, name: str, limit: float, unit: str, relation: str,
                why: str) -> VerdictRow:
    """A check the log does not allow: counted as passed, shown as skipped, with why."""
    return VerdictRow(section, name, math.nan, float(limit), unit, True, f"skipped: {why}",
                      relation, skipped=True)


#: why ``residual_input_independence`` is shown but not judged
INDEPENDENCE_NOT_JUDGED = (
    "information only, not a verdict check: at the filter's decimation it does not tell the "
    "deliberately poor fit (1 harmonic, no jump neuron) from the true model on the shipped "
    "brake-wheel log nor on a second generated one (tests/test_verdict_golden.py); its least-"
    "squares residual is a nonlinear function of the velocity nearly uncorrelated with it")


def information_row(row: VerdictRow, why: str) -> VerdictRow:
    """``row`` shown with its value but not judged (counted as passed, shown as skipped)."""
    import dataclasses

    verdict = "would pass" if row.passed else "would fail"
    return dataclasses.replace(row, passed=True, skipped=True,
                               detail=f"{why}; {verdict}: {row.detail}")


def filter_decimation(fs: float, cutoff: float | None) -> int:
    """Decimation at which the derived signals' samples are about independent: ``fs / cutoff``
    (rounded, at least 1); 1 without a derivative filter (``cutoff`` None)."""
    if cutoff is None or not (cutoff > 0 and math.isfinite(fs) and fs > 0):
        return 1
    return max(1, int(round(fs / cutoff)))


def _decimated(x: np.ndarray, d: int) -> np.ndarray:
    return np.asarray(x, dtype=float)[::d]


def whiteness_row(residual: np.ndarray, *, decimation: int, lags: int, max_fraction: float,
                  what: str, section: str = "identification") -> VerdictRow:
    """``residual_whiteness``: share of lags ``1..lags`` of the residual's autocorrelation,
    decimated by ``decimation``, outside the 95 % band ``+-1.96 / sqrt(n)``.

    Parameters
    ----------
    residual : ndarray
        The residuals, in time order (of the rows judged).
    decimation : int
        Keep every ``decimation``-th residual (:func:`filter_decimation`).
    lags : int
        Largest lag, in decimated samples.
    max_fraction : float
        Largest share outside that passes (white: about 0.05).
    what : str
        Which residuals, for the detail.
    section : str

    Returns
    -------
    VerdictRow
    """
    from ..model.resid import resid

    e = _decimated(residual, decimation)
    if e.size < lags + 3:
        return skipped_row(section, "residual_whiteness", max_fraction, "", "<=",
                           f"{what}: {e.size} samples after decimation by {decimation}, fewer than "
                           f"the {lags + 3} the test needs")
    r = resid(e, max_lag=lags)
    m = r.lags.shape[0] - 1
    return _row(section, "residual_whiteness", r.acf_outside / m, max_fraction, "", "<=",
                f"share of lags 1..{m} of the autocorrelation of the {what}, decimated by "
                f"{decimation} (the derivative filter's fs / cutoff; {r.n} samples), outside the "
                f"95 % band +-{r.band:.3g} (about 0.05 when white); lag-1 autocorrelation "
                f"{float(r.acf[1]):.2f}")


def independence_row(residual: np.ndarray, inp: np.ndarray, *, decimation: int, lags: int,
                     max_fraction: float, what: str, input_name: str,
                     section: str = "identification") -> VerdictRow:
    """``residual_input_independence``: Ljung's test of the cross-correlation of the residual
    with past inputs (lags ``0..lags``, the residual after the input), decimated like
    :func:`whiteness_row`; the share of lags outside ``+-1.96 / sqrt(n)`` (the band of a
    white residual independent of the input, whatever the input's own spectrum).

    Parameters
    ----------
    residual, inp : ndarray
        Residuals and the input, same rows.
    decimation, lags, max_fraction, what, section
        As :func:`whiteness_row`.
    input_name : str

    Returns
    -------
    VerdictRow
    """
    from ..model.resid import resid

    e, u = _decimated(residual, decimation), _decimated(inp, decimation)
    name = "residual_input_independence"
    if e.size < lags + 3:
        return skipped_row(section, name, max_fraction, "", "<=",
                           f"{what}: {e.size} samples after decimation by {decimation}, fewer than "
                           f"the {lags + 3} the test needs")
    r = resid(e, u, max_lag=lags, input_name=input_name)
    assert r.ccf is not None
    past = r.xlags >= 0
    out = int(np.count_nonzero(np.abs(r.ccf[past]) > r.band))
    k = int(np.count_nonzero(past))
    return _row(section, name, out / k, max_fraction, "", "<=",
                f"share of lags 0..{k - 1} of the cross-correlation of the {what} with past "
                f"{input_name}, decimated by {decimation} ({r.n} samples), outside the 95 % band "
                f"+-{r.band:.3g} (about 0.05 when independent); largest "
                f"{float(np.max(np.abs(r.ccf[past]))):.2f}")


def stick_band_row(model_band: tuple[float, float], events: Any, tolerance: float, unit: str,
                   section: str = "identification") -> VerdictRow:
    """``stick_band``: the model's one-sided limits at rest against the breakaway events.

    Parameters
    ----------
    model_band : (float, float)
        The model's ``(F(0-), F(0+))``.
    events : StaticBand
        From :func:`fsnn_toolbox.data.static_band_from_events` (both sides estimated).
    tolerance : float
        Largest relative deviation of either side that passes.
    unit : str
        Force or torque unit.
    section : str

    Returns
    -------
    VerdictRow
        Value: the larger of ``|F(0+)_model / F(0+)_events - 1|`` and the same for
        ``F(0-)``, in %.
    """
    lo, hi = model_band
    dp = abs(hi / events.f0_plus - 1.0) if events.f0_plus else math.inf
    dn = abs(lo / events.f0_minus - 1.0) if events.f0_minus else math.inf
    u = f" {unit}" if unit else ""
    return _row(section, "stick_band", 100.0 * max(dp, dn), 100.0 * tolerance, "%", "<=",
                f"model F(0+) = {hi:.4g}{u}, F(0-) = {lo:.4g}{u} against the {events.n_plus} + "
                f"{events.n_minus} breakaway events' {events.f0_plus:.4g}{u} (95 % CI "
                f"{events.ci95_plus[0]:.4g} .. {events.ci95_plus[1]:.4g}) and "
                f"{events.f0_minus:.4g}{u} (95 % CI {events.ci95_minus[0]:.4g} .. "
                f"{events.ci95_minus[1]:.4g}); stuck: |v| < {events.stick_velocity:.4g} for at "
                f"least {events.min_stuck:g} s")


def low_speed_row(error: np.ndarray, *, velocity_limit: float, stick_velocity: float,
                  limit: float, unit: str, against: str, velocity_name: str,
                  section: str = "identification") -> VerdictRow:
    """``low_speed_error``: RMS friction error on the slipping samples below a velocity.

    Parameters
    ----------
    error : ndarray
        Model minus reference on the rows with ``stick_velocity <= |v| < velocity_limit``.
    velocity_limit, stick_velocity : float
        The window (velocity unit).
    limit : float
        Largest RMS that passes (force unit).
    unit : str
    against : str
        What the reference is (the true friction column, or the logged drive).
    velocity_name : str
    section : str

    Returns
    -------
    VerdictRow
    """
    n = int(error.size)
    window = f"{stick_velocity:.4g} <= |{velocity_name}| < {velocity_limit:.4g}"
    if n < 10:
        return skipped_row(section, "low_speed_error", limit, unit, "<=",
                           f"{n} samples with {window}, fewer than the 10 an RMS needs")
    rms = float(np.sqrt(np.mean(np.square(error))))
    peak = float(np.max(np.abs(error)))
    return _row(section, "low_speed_error", rms, limit, unit, "<=",
                f"RMS of the model's friction minus {against} on the {n} samples with "
                f"{window} (largest {peak:.3g}{' ' + unit if unit else ''})")


def simulation_fit_row(fit_percent: float, limit: float, what: str,
                       section: str = "identification") -> VerdictRow:
    """``simulation_fit``: a simulation's MATLAB-style FIT (%), ``100 (1 - ||y - y_sim|| /
    ||y - mean(y)||)``, at least ``limit``.

    Parameters
    ----------
    fit_percent : float
        NaN when the simulation failed (the row fails).
    limit : float
    what : str
        Which simulation of which signal.
    section : str

    Returns
    -------
    VerdictRow
    """
    return _row(section, "simulation_fit", fit_percent, limit, "%", ">=", what)


def slip_mask(velocity: np.ndarray, stick_velocity: float | None) -> tuple[np.ndarray, float]:
    """Samples where the axis slips: ``|velocity| >= stick_velocity``.

    Parameters
    ----------
    velocity : ndarray
        Velocity of every row.
    stick_velocity : float or None
        The stuck band; default ``STICK_FRACTION * max |velocity|`` (as
        :func:`fsnn_toolbox.data.find_transitions`).

    Returns
    -------
    mask : ndarray of bool
    stick_velocity : float
        The band used.
    """
    from ..data import STICK_FRACTION

    v = np.abs(np.asarray(velocity, dtype=float))
    if stick_velocity is None:
        vmax = float(np.max(v)) if v.size else 0.0
        stick_velocity = STICK_FRACTION * vmax if vmax > 0 else math.inf
    return v >= stick_velocity, float(stick_velocity)


def identification_rows(recipe: Any, fp: Any, evidence: dict[str, Any] | None = None) -> list[VerdictRow]:
    """The identification checks (see the module docstring).

    Parameters
    ----------
    recipe : Recipe
        Its ``[verdict]`` limits, ``[fit]`` terms and ``[checks].inertia``.
    fp : FitPart
        The study's fit (``y``, ``y_hat``, ``slip``, ``n_estimation``).
    evidence : dict, optional
        What the study measured for the checks that need more than the fit's rows
        (:func:`fsnn_toolbox.report.study.identification_evidence`): ``near`` (rows of
        ``fp`` within the transitions' windows, or None), ``decimation`` and
        ``decimation_why``, ``events`` (StaticBand or None) and ``events_why``,
        ``model_band``, ``low_speed`` (dict or None) and ``low_speed_why``, ``sim`` ((FIT,
        what) or None) and ``sim_why``.  Without it only ``fit_quality``, the residual
        tests (undecimated) and ``inertia`` are made.

    Returns
    -------
    list of VerdictRow
    """
    from ..model.metrics import fit_metrics

    ev = evidence or {}
    vs = recipe.verdict
    sec = "identification"
    rows = []
    n = fp.n_estimation
    val = np.zeros(fp.y.shape, dtype=bool)
    val[n:] = True
    near = ev.get("near")
    sel = val & fp.slip & (~near if near is not None else True)
    k = int(np.count_nonzero(sel))
    band = f"|{fp.velocity_name}| >= {fp.stick_velocity:.4g}"
    where = (f"slipping validation samples ({band}) outside the transitions' +-"
             f"{recipe.fit.exclude_transitions:g} s windows" if near is not None
             else f"slipping validation samples ({band})")
    dec = int(ev.get("decimation", 1))
    lags = int(vs.whiteness_lags)
    if k < 2:
        why = ("no validation part ([fit].valid_fraction = 0)" if not np.any(val)
               else f"fewer than 2 {where}")
        rows.append(_row(sec, "fit_quality", math.nan, vs.fit_min_percent, "%", ">=",
                         f"one-step FIT on the {where}: {why}"))
        rows.append(_row(sec, "residual_whiteness", math.nan, vs.whiteness_max_fraction, "", "<=",
                         f"residual autocorrelation of the {where}: {why}"))
        rows.append(skipped_row(sec, "residual_input_independence", vs.whiteness_max_fraction, "", "<=",
                                f"residual-input cross-correlation of the {where}: {why} "
                                f"(and {INDEPENDENCE_NOT_JUDGED})"))
    else:
        m = fit_metrics(fp.y[sel], fp.y_hat[sel])
        rows.append(_row(
            sec, "fit_quality", m.fit_percent, vs.fit_min_percent, "%", ">=",
            f"one-step FIT (validation, slipping) on the {k} {where}, {fp.target_name} against "
            "the model's prediction"))
        e = fp.y[sel] - fp.y_hat[sel]
        what = f"one-step residuals of the {where}"
        rows.append(whiteness_row(e, decimation=dec, lags=lags,
                                  max_fraction=vs.whiteness_max_fraction, what=what))
        rows[-1].detail += ev.get("decimation_why", "")
        rows.append(information_row(
            independence_row(e, fp.velocity[sel], decimation=dec, lags=lags,
                             max_fraction=vs.whiteness_max_fraction, what=what,
                             input_name=fp.velocity_name), INDEPENDENCE_NOT_JUDGED))
    lin = list(recipe.fit.linear)
    if "acceleration" in lin:
        j_hat = float(fp.result.model.linear_coef_[lin.index("acceleration")])
        j = getattr(recipe.checks, "inertia", None) if recipe.checks is not None else None
        if j is None:
            rows.append(skipped_row(sec, "inertia", 100.0 * vs.inertia_tolerance, "%", "<=",
                                    f"no design value to compare the identified {j_hat:.6g} with "
                                    "(no [checks].inertia)"))
        else:
            rel = 100.0 * (j_hat / float(j) - 1.0)
            rows.append(_row(
                sec, "inertia", abs(rel), 100.0 * vs.inertia_tolerance, "%", "<=",
                f"identified acceleration coefficient {j_hat:.6g} against the design value "
                f"[checks].inertia = {float(j):.6g} ({rel:+.2f} %)"))
    if not ev:
        return rows
    unit = fp.target_unit
    if ev.get("events") is not None and ev.get("model_band") is not None:
        rows.append(stick_band_row(ev["model_band"], ev["events"], vs.stick_band_tolerance, unit))
        rows[-1].detail += f"; events of the {ev.get('events_part', 'whole log')} part"
    else:
        rows.append(skipped_row(sec, "stick_band", 100.0 * vs.stick_band_tolerance, "%", "<=",
                                ev.get("events_why", "no breakaway events")))
    ls = ev.get("low_speed")
    if ls is not None:
        rows.append(low_speed_row(ls["error"], velocity_limit=ls["velocity_limit"],
                                  stick_velocity=ls["stick_velocity"], limit=ls["limit"],
                                  unit=unit, against=ls["against"],
                                  velocity_name=ls["velocity_name"]))
    else:
        rows.append(skipped_row(sec, "low_speed_error", math.nan, unit, "<=",
                                ev.get("low_speed_why", "no low-speed samples")))
    sim = ev.get("sim")
    if sim is not None:
        rows.append(simulation_fit_row(sim[0], vs.simulation_fit_min, sim[1]))
    else:
        rows.append(skipped_row(sec, "simulation_fit", vs.simulation_fit_min, "%", ">=",
                                ev.get("sim_why", "not simulated")))
    return rows


def weights_converged_of(summary: dict[str, Any]) -> tuple[bool | None, float | None, bool]:
    """Read the simulation's convergence verdict from a run's summary.

    Adapter for the interface shared with the sim stage: ``weights_converged`` (bool, None
    without weights) and ``settle_time_s`` (s, the converged time: both the weights' and the
    error's tests settled; None when not converged).  A summary from a sim stage without
    ``settle_time_s`` falls back to ``weights_settle_time_s`` (the weights' test alone).  A
    summary without ``weights_converged`` (a sim stage that does not measure convergence)
    gives ``(None, None, False)``: nothing is inferred from the run's length.

    Parameters
    ----------
    summary : dict
        ``SimulationResult.summary``.

    Returns
    -------
    converged : bool or None
    settle_time_s : float or None
    reported : bool
        Whether the summary has the key at all.
    """
    if "weights_converged" not in summary:
        return None, None, False
    c = summary["weights_converged"]
    t = summary.get("settle_time_s", summary.get("weights_settle_time_s"))
    t_f = float(t) if isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t) else None
    return (None if c is None else bool(c)), t_f, True


#: controller kinds that are "PD alone" (no friction compensation): the baseline of
#: improvement_over_pd (the paper's PD alone is the inverse-dynamics PD without friction term)
_PD_KINDS = ("pd", "inverse_dynamics")


def _run_e_bound(gains: Any, eps_network: float) -> tuple[float, str]:
    """The design's ``|e|`` bound for one PD + FSNN run and what ``eps_N`` it used.

    For the gradient law the radius is ``r = b / a`` with ``b = eps_N + b_d``, so the bound
    scales with ``b`` at fixed gains: the run's own network ``eps_N`` (``report.study``) then
    replaces the fit's.  For the other laws the design check's bound stands.
    """
    e_fit = float(gains.e_bound)
    if not (math.isfinite(eps_network) and gains.law == "gradient"):
        return e_fit, "eps_N from the fit"
    b_fit = float(gains.bounds.disturbance_total)
    if b_fit > 0 and math.isfinite(e_fit):
        b_run = eps_network + float(gains.disturbance_bound)
        return e_fit * b_run / b_fit, (f"eps_N = {eps_network:.3g} N m of this run's network "
                                       f"(least squares of its basis to the plant's friction "
                                       f"over the window; the fit's is {gains.eps.eps_bound:.3g})")
    return e_fit, "eps_N from the fit"


def closed_loop_rows(runs: list[Any], gains: Any, recipe: Any) -> list[VerdictRow]:
    """Per run: a failing row when it did not finish; per adaptive run ``weights_converged``
    and ``improvement_over_pd``; per PD + FSNN run the design's ultimate bound.

    Parameters
    ----------
    runs : list of RunPart
    gains : GainCheck
        For the ultimate bound ``e_bound``.
    recipe : Recipe
        Its ``[verdict].improvement_factor``.

    Returns
    -------
    list of VerdictRow
    """
    sec = "closed loop"
    factor = float(recipe.verdict.improvement_factor)
    rows: list[VerdictRow] = []
    pd = next((r for r in runs if r.kind in _PD_KINDS), None)
    pd_ok = pd is not None and pd.result.status == "ok"
    for r in runs:
        ok = r.result.status == "ok"
        if not ok:
            rows.append(_row(sec, f"{r.label}: simulation", math.nan, 1.0, "", ">=",
                             f"the run did not finish: status {r.result.status}"))
        if not CONTROLLER_KIND_SPECS[r.kind].adapts:  # the kind's fact (as Controller.is_adaptive)
            continue
        conv, settle, reported = weights_converged_of(r.result.summary)
        if not reported:
            detail = ("not measured: the simulation summary has no 'weights_converged' (the sim "
                      "stage's convergence criterion); a run's end is not a settle time")
        elif conv:
            detail = (f"converged at {settle:.3g} s (the weights and the error settled) by the "
                      "simulation's criterion"
                      if settle is not None else "converged by the simulation's criterion")
        else:
            detail = "the weights did not settle within the run by the simulation's criterion"
        why = (getattr(r.result, "extra", None) or {}).get("convergence", {})
        if reported and isinstance(why, dict) and why.get("reason"):
            detail += f" ({why['reason']})"
        rows.append(_row(sec, f"{r.label}: weights_converged",
                         1.0 if (ok and conv) else 0.0, 1.0, "", ">=",
                         detail if ok else f"the run did not finish ({r.result.status})"))
        last = r.metrics.get("last_window", math.nan)
        if pd is None:
            rows.append(_row(sec, f"{r.label}: improvement_over_pd", math.nan, factor, "x", ">=",
                             "no PD alone run in the recipe (a [[closed_loop.run]] with "
                             "controller.kind 'pd' or 'inverse_dynamics') to compare with"))
        else:
            e_run = r.metrics.get("rms_e_last", math.nan) if ok else math.nan
            e_pd = pd.metrics.get("rms_e_last", math.nan) if pd_ok else math.nan
            ratio = e_pd / e_run if (e_run > 0 and math.isfinite(e_pd)) else math.nan
            rows.append(_row(
                sec, f"{r.label}: improvement_over_pd", ratio, factor, "x", ">=",
                f"RMS e over the last {last:g} s: {e_run:.3g} rad against PD alone's "
                f"{e_pd:.3g} rad (PD's RMS e / this run's, at least [verdict].improvement_factor)"
                + ("" if ok and pd_ok else "; a run did not finish")))
        if r.kind == "pd_fsnn":
            v = r.metrics.get("max_e_last", math.nan) if ok else math.nan
            bound, how = _run_e_bound(gains, r.metrics.get("eps_network", math.nan))
            rows.append(_row(
                sec, f"{r.label}: |e| within the ultimate bound", v, bound, "rad",
                "<=", f"max |e| over the last {last:g} s of the run <= r_bound / lambda of the "
                f"design check, {how}"))
    return rows
