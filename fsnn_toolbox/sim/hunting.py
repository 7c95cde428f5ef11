"""Hunting: the friction-induced stick-slip limit cycle of a loop with integral action.

:func:`characterise_hunting` reads a logged trajectory ``(t, q, q')`` and decides, from the
slip onsets (a Poincare section at breakaway), whether the axis hunts: it finds the stick
phases (``|q'|`` below a threshold for several log samples), takes the instants where the
axis breaks away, and discards the transient until the section's points repeat (the same
position at every breakaway in the same direction, the same time between breakaways).
:func:`hunting` runs a scenario long enough for that and returns the characterisation.

Nothing here is tuned to one plant: the velocity threshold is relative to the run's own
velocity scale, and the repeat tolerance is relative to the cycle's own size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError
from .scenario import Scenario

__all__ = ["HuntingResult", "characterise_hunting", "hunting"]


@dataclass
class HuntingResult:
    """The steady state of a loop, as seen at its slip onsets.

    Attributes
    ----------
    hunting : bool
        A stick-slip cycle recurs to the end of the run.
    amplitude : float or None
        Half the peak-to-peak of ``q`` about its mean over whole cycles after the
        transient (the unit of ``q``: rad or m); None when not hunting.
    mean : float or None
        Mean of ``q`` over the same cycles.
    slip_interval_s : float or None
        Mean time between consecutive slip onsets, s.
    period_s : float or None
        Mean time between slip onsets in the same direction (twice the slip interval
        when the direction alternates), s.
    stick_fraction : float or None
        Fraction of the analysed time spent stuck.
    transient_s : float
        The end of the transient: the first slip onset from which the Poincare points
        repeat within ``tol`` (s).  It does not depend on the run's length: a longer run
        of the same loop only adds onsets that repeat.  (With ``transient_s`` given, that
        time; when the points never repeat, the start of the run's second half.)
    window_start_s : float or None
        Start of the window the statistics are taken over (the later half of the whole
        cycles after the transient), s.
    converged : bool
        The Poincare points (position and time between breakaways) repeated within
        ``tol`` from ``transient_s`` on; False when hunting but still drifting (the window
        is then the second half of the run).
    n_slips : int
        Slip onsets in the analysed window.
    onsets : list of (t, q, direction)
        Every slip onset of the run (s, unit of q, +1/-1).
    velocity_threshold : float
        ``|q'|`` below which the axis counts as stuck.
    duration_s : float
        Length of the run analysed, s.
    reason : str
        The verdict in words.
    """

    hunting: bool
    amplitude: float | None
    mean: float | None
    slip_interval_s: float | None
    period_s: float | None
    stick_fraction: float | None
    transient_s: float
    converged: bool
    n_slips: int
    onsets: list[tuple[float, float, int]] = field(repr=False)
    velocity_threshold: float
    duration_s: float
    reason: str
    window_start_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (onsets as ``{"t", "q", "direction"}`` rows)."""
        d = {k: getattr(self, k) for k in ("hunting", "amplitude", "mean", "slip_interval_s", "period_s",
                                            "stick_fraction", "transient_s", "window_start_s", "converged",
                                            "n_slips", "velocity_threshold", "duration_s", "reason")}
        d["onsets"] = [{"t": t, "q": q, "direction": s} for t, q, s in self.onsets]
        return d


def _stick_runs(stuck: np.ndarray, min_len: int) -> list[tuple[int, int]]:
    """``[start, stop)`` index ranges where ``stuck`` holds for at least ``min_len`` samples."""
    x = np.concatenate([[False], stuck, [False]]).astype(np.int8)
    d = np.diff(x)
    starts = np.nonzero(d == 1)[0]
    stops = np.nonzero(d == -1)[0]
    return [(int(a), int(b)) for a, b in zip(starts, stops) if b - a >= min_len]


def characterise_hunting(t: Any, q: Any, v: Any, *, velocity_threshold: float | None = None,
                         min_stick_samples: int = 3, transient_s: float | None = None,
                         tol: float = 0.01) -> HuntingResult:
    """Characterise the steady state of a logged trajectory by its slip onsets.

    Parameters
    ----------
    t, q, v : array_like
        Log times (s, uniform), position and velocity.
    velocity_threshold : float, optional
        ``|v|`` at or below which the axis is stuck; default 1 % of the run's largest
        ``|v|`` (exact-stick friction models give exactly 0; LuGre creeps slowly).
    min_stick_samples : int
        Log samples a stick must last (a velocity zero crossing without a stick is no
        stick).
    transient_s : float, optional
        Discard everything before this time; default: automatic (the first slip onset
        from which the Poincare points repeat within ``tol``).
    tol : float
        Relative repeat tolerance of the Poincare points: position to ``tol`` times the
        cycle's peak-to-peak, time between onsets to ``tol`` times itself.

    Returns
    -------
    HuntingResult
    """
    tt = np.asarray(t, dtype=float)
    qq = np.asarray(q, dtype=float)
    vv = np.asarray(v, dtype=float)
    if not (tt.ndim == qq.ndim == vv.ndim == 1 and tt.size == qq.size == vv.size and tt.size >= 10):
        raise ParameterError("characterise_hunting needs t, q, v of one length (at least 10 samples)")
    if not (np.all(np.isfinite(qq)) and np.all(np.isfinite(vv))):
        raise ParameterError("characterise_hunting: q or v is not finite")
    if not (isinstance(min_stick_samples, int) and min_stick_samples >= 1):
        raise ParameterError(f"min_stick_samples must be an int >= 1, got {min_stick_samples!r}")
    if not (0 < tol < 1):
        raise ParameterError(f"tol must be in (0, 1), got {tol!r}")
    vmax = float(np.max(np.abs(vv)))
    vth = float(velocity_threshold) if velocity_threshold is not None else 0.01 * vmax
    t_end = float(tt[-1])
    dur = t_end - float(tt[0])

    def result(hunt: bool, reason: str, **kw: Any) -> HuntingResult:
        base: dict[str, Any] = dict(amplitude=None, mean=None, slip_interval_s=None, period_s=None,
                                    stick_fraction=None, transient_s=float(tt[0]), converged=False,
                                    n_slips=0)
        base.update(kw)
        return HuntingResult(hunting=hunt, onsets=onsets, velocity_threshold=vth, duration_s=dur,
                             reason=reason, **base)

    onsets: list[tuple[float, float, int]] = []
    if vmax == 0.0:
        return result(False, "the axis never moved")
    stuck = np.abs(vv) <= vth
    runs = _stick_runs(stuck, min_stick_samples)
    for _a, b in runs:
        if b < tt.size:
            onsets.append((float(tt[b]), float(qq[b]), 1 if vv[b] > 0 else -1))
    if not onsets:
        if runs and runs[-1][1] == tt.size:
            return result(False, f"no slip: the axis sticks from t = {tt[runs[-1][0]]:.6g} s to the end")
        return result(False, "no stick phase: the axis never sticks (no stick-slip)")
    ends_stuck = bool(runs) and runs[-1][1] == tt.size
    last_stick_s = t_end - float(tt[runs[-1][0]]) if ends_stuck else 0.0
    ot = np.array([o[0] for o in onsets])
    oq = np.array([o[1] for o in onsets])
    od = np.array([o[2] for o in onsets])
    gaps = np.diff(ot)
    longest = float(np.max(gaps)) if gaps.size else 0.0
    # still hunting at the end: slips in the last third and no final stick longer than
    # the longest cycle seen (with integral action a stuck axis breaks away again unless
    # the error is gone; a stick that outlasts every earlier one is the axis at rest)
    recurring = (ot.size >= 3 and ot[-1] >= tt[0] + 2.0 * dur / 3.0
                 and (not ends_stuck or last_stick_s <= 1.5 * longest))
    if not recurring:
        where = (f"the axis sticks from t = {tt[runs[-1][0]]:.6g} s to the end"
                 if ends_stuck else "no stick-slip in the last third of the run")
        return result(False, f"no hunting: {ot.size} slip onset(s), the last at t = {ot[-1]:.6g} s; {where}",
                      n_slips=0)
    alternating = ot.size >= 2 and bool(np.all(od[1:] != od[:-1]))
    p = 2 if alternating else 1
    k0: int | None = None
    if transient_s is not None:
        idx = np.nonzero(ot >= transient_s)[0]
        k0 = int(idx[0]) if idx.size else None
        converged = False
    else:
        span = float(np.ptp(qq[tt >= ot[max(0, ot.size // 2)]])) or 1.0
        ok = np.zeros(ot.size, dtype=bool)
        for k in range(2 * p, ot.size):
            dq = abs(oq[k] - oq[k - p])
            g1 = ot[k] - ot[k - 1]
            g0 = ot[k - p] - ot[k - p - 1]
            ok[k] = dq <= tol * span and abs(g1 - g0) <= tol * max(g0, g1)
        # the first onset from which every later one repeats
        bad = np.nonzero(~ok[2 * p:])[0]
        first_ok = 2 * p + (int(bad[-1]) + 1 if bad.size else 0)
        converged = first_ok <= ot.size - 1 - 2 * p
        k0 = first_ok - p if converged else None
        if k0 is None:
            half = np.nonzero(ot >= tt[0] + 0.5 * dur)[0]
            k0 = int(half[0]) if half.size else None
    if k0 is None or ot.size - k0 < p + 1:
        return result(True, "stick-slip recurs, but fewer than one whole cycle lies after the "
                            "transient: lengthen the run", transient_s=float(ot[-1]))
    t_transient = float(ot[k0])
    n_all = (ot.size - 1 - k0) // p
    k1 = k0 + n_all * p
    # the statistics over the later half of the repeating cycles (the section repeats to
    # tol; the excursion between sections settles a little later)
    n_cyc = max(1, n_all // 2) if converged else n_all
    k0 = k1 - n_cyc * p
    w = (tt >= ot[k0]) & (tt <= ot[k1])
    qw = qq[w]
    amp = 0.5 * float(np.max(qw) - np.min(qw))
    interval = float((ot[k1] - ot[k0]) / (k1 - k0))
    period = float((ot[k1] - ot[k0]) / n_cyc)
    if not (amp > 0 and period > 0):
        # slip onsets that do not move the axis (a velocity flickering about the threshold)
        return result(False, f"no hunting: the {k1 - k0} slip onsets after the transient move the axis "
                             f"by {2 * amp:.3g} over {period:.3g} s (a degenerate cycle)",
                      transient_s=t_transient)
    what = "alternating" if alternating else "one-directional"
    return result(
        True,
        f"hunting: {k1 - k0} slip onsets ({what}) after the transient, "
        f"{'repeating within ' + format(tol, 'g') if converged else 'not yet repeating (second half analysed)'}",
        amplitude=amp, mean=float(np.mean(qw)), slip_interval_s=interval, period_s=period,
        stick_fraction=float(np.mean(stuck[w])), transient_s=t_transient, converged=bool(converged),
        n_slips=int(k1 - k0), window_start_s=float(ot[k0]),
    )


def hunting(scenario: Scenario, *, duration: float | None = None, transient_s: float | None = None,
            tol: float = 0.01, max_duration: float | None = None,
            velocity_threshold: float | None = None,
            progress: Any = None) -> tuple[HuntingResult, Any]:
    """Run a scenario past its transient and characterise its steady state.

    The run is lengthened (doubled, up to ``max_duration``) while the axis still hunts but
    its Poincare points have not repeated over at least two cycles, or while it ends stuck
    with integral action and an error left (the integrator will break it away again).

    Parameters
    ----------
    scenario : Scenario
        The loop (for instance ``[controller] kind = "pid"``), with a constant target:
        reference kind ``step`` or ``none`` (a tracking reference sticks at every reversal,
        which is not hunting).
    duration : float, optional
        First run length, s (default the scenario's ``time.duration``).
    transient_s : float, optional
        Fixed transient to discard, s (default automatic).
    tol : float
        Repeat tolerance (see :func:`characterise_hunting`).
    max_duration : float, optional
        Longest run, s (default 8 times the first).
    velocity_threshold : float, optional
        Stuck below this ``|q'|`` (default 1 % of the run's largest).
    progress : callable, optional
        Called with each run's length (s) before it starts.

    Returns
    -------
    (HuntingResult, SimulationResult)
        The characterisation and the last run.

    Raises
    ------
    ConfigError
        The reference is not a constant target.
    """
    from ..errors import ConfigError
    from .simulator import simulate

    if scenario.reference.kind not in ("step", "none"):
        raise ConfigError(f"{scenario.name}: hunting is a steady state about a constant target: the "
                          f"reference must be of kind 'step' or 'none', not {scenario.reference.kind!r}")
    d0 = float(duration if duration is not None else scenario.time.duration)
    if not (math.isfinite(d0) and d0 > 0):
        raise ParameterError(f"hunting: duration must be a finite number > 0, got {duration!r}")
    dmax = float(max_duration if max_duration is not None else 8 * d0)
    d = d0
    while True:
        sc = scenario if d == scenario.time.duration else scenario.with_overrides({"time.duration": d})
        if progress is not None:
            progress(d)
        res = simulate(sc)
        hr = characterise_hunting(res.t, res["q"], res["q_dot"], transient_s=transient_s, tol=tol,
                                  velocity_threshold=velocity_threshold)
        if hr.converged or transient_s is not None or 2 * d > dmax:
            return hr, res
        if not hr.hunting and not _may_break_away(scenario, res):
            return hr, res
        d *= 2


def _may_break_away(scenario: Scenario, res: Any) -> bool:
    """A run that ends stuck with integral action and an error left will break away again
    (the integrator ramps the drive to the static level): it needs a longer run."""
    if not (scenario.controller.has_integral and scenario.controller.ki > 0):
        return False
    v = res["q_dot"]
    e = res["e"]
    vth = 0.01 * float(np.max(np.abs(v))) if v.size else 0.0
    tail = max(3, v.size // 20)
    ends_stuck = bool(np.all(np.abs(v[-tail:]) <= vth))
    return ends_stuck and abs(float(e[-1])) > 1e-6 * max(float(np.max(np.abs(e))), 1e-300)
