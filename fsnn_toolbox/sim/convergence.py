"""Convergence of the adaptive weights, measured (not inferred from the run's length).

The criterion
-------------
Let ``P`` be the reference period (:func:`reference_period`).  At a time ``t >= 2 P`` the
run is *settled at t* when both hold:

* **weights**: ``||W(t) - W(t - P)|| <= weights_tol ||W(t)||`` (the weights moved by less
  than ``weights_tol`` of their size over the last period; default 5 %);
* **error**: ``E(t - P) - E(t) <= error_tol E(t - P) + error_floor``, where ``E(t)`` is the
  RMS tracking error over ``[t - P, t]`` (the per-period RMS has stopped falling by more
  than ``error_tol`` per period; default 5 %, ``error_floor = 1e-9`` rad so that an error
  at round-off level counts as settled).

The settle time ``t_s`` is the earliest sample time from which the run stays settled at
every later sample to the end, and the run is **converged** only when that holds over at
least ``min_periods`` reference periods (default 3) before the run ends.  Each test's own
settle time is reported too (``weights_settle_time_s``, ``error_settle_time_s``: the
weights can settle well before the error stops falling), and ``decided_by`` names the test
whose settle time is ``t_s`` (the later one).  Every test uses
data up to ``t`` only, so a longer run of the same loop (bit-identical up to the shorter
one's end) either confirms ``t_s`` or finds a later violation: it never moves ``t_s``
earlier, and a short run that has not settled reports "not converged" (``None``), never
its own end.  A run that stopped (blow-up) or whose ``W`` is zero is not converged.

``W(t - P)`` is interpolated in the weights sampled at every log instant (every ``s``-th
one only for runs too long to hold them, :data:`~fsnn_toolbox.sim.simulator.CONVERGENCE_WEIGHT_VALUES`),
while the test itself runs on a coarser grid of about 20 instants per period: a grid step
that does not divide ``P`` would otherwise blend two phases of the period into ``W(t - P)``.
In a stick-slip loop ``W`` moves quickly within each period while repeating from one period
to the next, and that blend read as a change of up to 13 % per period where the weights
repeat to 0.5 % (the brake-wheel regressor run at h = 1 ms: "settled only from 565.2 s" of 600 s, where
it is settled from 128.8 s).

The tolerances can be set per scenario in its ``[metrics]`` table:
``reference_period`` (s), ``weights_tol``, ``error_tol``, ``min_periods``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

__all__ = ["ConvergenceCriterion", "Convergence", "weights_convergence", "reference_period",
           "CONVERGENCE_KEYS"]

#: scenario ``[metrics]`` keys of the criterion
CONVERGENCE_KEYS = ("reference_period", "weights_tol", "error_tol", "min_periods")


@dataclass(frozen=True)
class ConvergenceCriterion:
    """The stated tolerances of :func:`weights_convergence` (module docstring).

    Parameters
    ----------
    period : float
        Reference period ``P``, s.
    period_source : str
        How ``P`` was chosen, in words.
    weights_tol : float
        Largest relative change of ``W`` over one period, ``||dW|| / ||W||``.
    error_tol : float
        Largest relative fall of the per-period RMS error from one period to the next.
    min_periods : float
        Periods the run must stay settled before its end to count as converged.
    error_floor : float
        Absolute slack of the error test, rad.
    """

    period: float
    period_source: str = "given"
    weights_tol: float = 0.05
    error_tol: float = 0.05
    min_periods: float = 3.0
    error_floor: float = 1e-9

    def __post_init__(self) -> None:
        from ..errors import param_error

        o = "ConvergenceCriterion"
        if not (math.isfinite(self.period) and self.period > 0):
            raise param_error(o, "period", "a float in (0, inf) (s)", self.period)
        for name in ("weights_tol", "error_tol", "min_periods"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise param_error(o, name, "a float in (0, inf)", v)
        if not (math.isfinite(self.error_floor) and self.error_floor >= 0):
            raise param_error(o, "error_floor", "a float in [0, inf) (rad)", self.error_floor)

    def describe(self) -> str:
        """The criterion in one sentence."""
        return (f"settled from t on when ||W(t) - W(t-P)|| <= {self.weights_tol:g} ||W(t)|| and the "
                f"RMS error over [t-P, t] fell by <= {self.error_tol:g} of the previous period's, at "
                f"every later sample; converged when settled for >= {self.min_periods:g} periods "
                f"before the end; P = {self.period:.6g} s ({self.period_source})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (with the sentence under ``criterion``)."""
        d = dict(self.__dict__)
        d["criterion"] = self.describe()
        return d


@dataclass(frozen=True)
class Convergence:
    """What :func:`weights_convergence` measured.

    Attributes
    ----------
    converged : bool
        The criterion held for at least ``min_periods`` periods before the end.
    settle_time_s : float or None
        ``t_s`` (s), None when not converged.
    reason : str
        Why not converged (or ``"converged"``).
    weights_change_last : float
        ``||W(T) - W(T - P)|| / ||W(T)||`` at the end ``T`` (NaN when the run is shorter
        than one period).
    error_change_last : float
        ``(E(T - P) - E(T)) / E(T - P)`` at the end (NaN when shorter than two periods).
    rms_e_last_period : float
        ``E(T)``, rad.
    criterion : ConvergenceCriterion
    weights_settle_time_s, error_settle_time_s : float or None
        The settle time of each test alone (the weights test, the error test), by the
        same rule (settled at every later sample, for at least ``min_periods``); None when
        that test alone does not get there.  ``settle_time_s`` is the later of the two.
    decided_by : str
        Which test decided: ``"weights"`` or ``"error"`` (the one that settles later, or
        that fails at the end), ``"both"`` (they settle together or both fail), or
        ``""`` (no test ran: no weights, a stopped or too short run).
    """

    converged: bool
    settle_time_s: float | None
    reason: str
    weights_change_last: float
    error_change_last: float
    rms_e_last_period: float
    criterion: ConvergenceCriterion
    weights_settle_time_s: float | None = None
    error_settle_time_s: float | None = None
    decided_by: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        d = {k: v for k, v in self.__dict__.items() if k != "criterion"}
        d["criterion"] = self.criterion.to_dict()
        return d


def reference_period(reference: Any, *, fallback: float = 5.0) -> tuple[float, str]:
    """The period ``P`` the convergence test compares over, and how it was chosen.

    * ``sine``: ``2 pi / frequency``;
    * ``multisine``: the common period ``2 pi / w_g`` when the frequencies are integer
      multiples of one ``w_g`` (ratios rational with denominators <= 50, to 1e-9) and that
      period is at most 20 times the slowest component's; otherwise the slowest
      component's ``2 pi / min |w_k|`` (not a true period: stated);
    * ``chirp``: the slowest instantaneous period, ``2 pi / min(|w_start|, |w_end|)``;
    * anything else (``ramp``, ``none``, a logged signal): ``fallback`` (the scenario's
      ``metrics.last_window``, 5 s by default).

    Parameters
    ----------
    reference : Signal
        The reference ``q_d(t)``.
    fallback : float
        Window (s) for a reference without a period.

    Returns
    -------
    (float, str)
        ``P`` in s and a phrase saying where it comes from.
    """
    kind = getattr(reference, "kind", None)
    p = getattr(reference, "params", {}) or {}
    if kind == "sine" and abs(p.get("frequency", 0.0)) > 0:
        return 2 * math.pi / abs(p["frequency"]), "the sine reference's period"
    if kind == "multisine":
        ws = [abs(w) for w in p.get("frequencies", []) if abs(w) > 0]
        if ws:
            wmin = min(ws)
            fr = [Fraction(w / wmin).limit_denominator(50) for w in ws]
            if all(abs(float(f) - w / wmin) <= 1e-9 * (w / wmin) for f, w in zip(fr, ws)):
                den = 1
                for f in fr:
                    den = den * f.denominator // math.gcd(den, f.denominator)
                nums = [int(f * den) for f in fr]
                g = 0
                for n in nums:
                    g = math.gcd(g, n)
                wg = wmin * g / den
                if 2 * math.pi / wg <= 20 * 2 * math.pi / wmin:
                    return 2 * math.pi / wg, "the multisine reference's common period"
            return 2 * math.pi / wmin, ("the slowest multisine component's period (the "
                                        "components have no common period)")
    if kind == "chirp":
        w = min(abs(p.get("frequency_start", 0.0)), abs(p.get("frequency_end", 0.0)))
        if w > 0:
            return 2 * math.pi / w, "the chirp's slowest instantaneous period (not periodic)"
    return float(fallback), f"no periodic reference: the metrics window {fallback:g} s"


def criterion_for(scenario: Any) -> ConvergenceCriterion:
    """The criterion of a scenario: its ``[metrics]`` overrides, else the defaults.

    Parameters
    ----------
    scenario : Scenario
        The run.

    Returns
    -------
    ConvergenceCriterion
    """
    m = dict(scenario.metrics)
    if m.get("reference_period") is not None:
        period, src = float(m["reference_period"]), "metrics.reference_period"
    else:
        period, src = reference_period(scenario.reference, fallback=float(m.get("last_window", 5.0)))
    kw = {k: float(m[k]) for k in ("weights_tol", "error_tol", "min_periods") if m.get(k) is not None}
    return ConvergenceCriterion(period, src, **kw)


def _window_rms(t: np.ndarray, e: np.ndarray, t_query: np.ndarray, period: float) -> np.ndarray:
    """RMS of ``e`` over the log samples in ``(t_q - P, t_q]``, for each ``t_q``."""
    c = np.concatenate(([0.0], np.cumsum(e * e)))
    hi = np.searchsorted(t, t_query + 1e-9 * period, side="right")
    lo = np.searchsorted(t, t_query - period + 1e-9 * period, side="right")
    n = hi - lo
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.sqrt(np.where(n > 0, (c[hi] - c[lo]) / np.maximum(n, 1), np.nan))
    return out


def weights_convergence(t_w: np.ndarray, weights: np.ndarray, t: np.ndarray, e: np.ndarray,
                        criterion: ConvergenceCriterion, *, status_ok: bool = True,
                        test_every: int = 1) -> Convergence:
    """Measure when (and whether) the adaptive weights converged (module docstring).

    Parameters
    ----------
    t_w : ndarray, shape (n,)
        Times of the weight samples, s (increasing).
    weights : ndarray, shape (n, n_weights)
        ``W`` at those times.
    t : ndarray, shape (m,)
        Times of the tracking-error log, s.
    e : ndarray, shape (m,)
        Tracking error ``e = q_d - q``, rad.
    criterion : ConvergenceCriterion
        Period and tolerances.
    status_ok : bool
        False for a run that stopped early (never converged).
    test_every : int
        Test the criterion at every ``test_every``-th weight sample (from the first one a
        period after the start, and always at the last sample); ``W(t - P)`` is interpolated
        in all the samples, so a coarse test grid that does not divide ``P`` does not blend
        two phases of the reference into ``W(t - P)``.

    Returns
    -------
    Convergence
    """
    P = criterion.period
    t_w = np.asarray(t_w, dtype=float)
    W = np.asarray(weights, dtype=float)
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    nan = float("nan")

    def result(ok: bool, ts: float | None, reason: str, dw: float, de: float, el: float,
               tw: float | None = None, te: float | None = None, by: str = "") -> Convergence:
        return Convergence(ok, ts, reason, dw, de, el, criterion, tw, te, by)

    if W.ndim != 2 or W.shape[0] != t_w.shape[0] or W.shape[1] == 0:
        return result(False, None, "no adaptive weights", nan, nan, nan)
    if not status_ok:
        return result(False, None, "the run stopped before its end", nan, nan, nan)
    t_end = float(t_w[-1])
    # W(t - P) by linear interpolation in the weight history
    sel = t_w >= t_w[0] + P - 1e-9 * P
    if not sel.any():
        return result(False, None, f"the run ({t_end:g} s) is shorter than one reference period "
                                   f"({P:.4g} s)", nan, nan, nan)
    if int(test_every) < 1:
        raise ValueError(f"test_every must be >= 1, got {test_every}")
    idx = np.nonzero(sel)[0]
    if int(test_every) > 1:
        idx = np.unique(np.append(idx[::int(test_every)], idx[-1]))
    tq = t_w[idx]
    wq = W[idx]
    wp = np.empty_like(wq)
    for j in range(W.shape[1]):
        wp[:, j] = np.interp(tq - P, t_w, W[:, j])
    norm = np.linalg.norm(wq, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        dw = np.where(norm > 0, np.linalg.norm(wq - wp, axis=1) / norm, np.inf)
    e_now = _window_rms(t, e, tq, P)
    e_prev = _window_rms(t, e, tq - P, P)
    with np.errstate(invalid="ignore", divide="ignore"):
        de = np.where(e_prev > 0, (e_prev - e_now) / e_prev, 0.0)
    has_prev = tq >= t_w[0] + 2 * P - 1e-9 * P
    ok_w = dw <= criterion.weights_tol
    ok_e = has_prev & (e_prev - e_now <= criterion.error_tol * e_prev + criterion.error_floor)
    ok = ok_w & ok_e
    dw_last = float(dw[-1])
    de_last = float(de[-1]) if has_prev[-1] else nan
    e_last = float(e_now[-1])
    t_min = criterion.min_periods * P - 1e-9 * P

    def settle(good: np.ndarray) -> float | None:
        """The settle time of one test alone (None when it fails at the end or too late)."""
        if not good[-1]:
            return None
        bad_ = np.nonzero(~good)[0]
        t0 = float(tq[int(bad_[-1]) + 1 if bad_.size else 0])
        return t0 if t_end - t0 >= t_min else None

    tw, te = settle(ok_w), settle(ok_e)
    if not ok[-1]:
        by = "both" if not (ok_w[-1] or ok_e[-1]) else ("weights" if not ok_w[-1] else "error")
        if not has_prev[-1]:
            why = f"the run ({t_end:g} s) is shorter than two reference periods ({2 * P:.4g} s)"
        elif not ok_w[-1]:
            why = (f"at the end W still changes by {dw_last:.3g} of ||W|| per period "
                   f"(tolerance {criterion.weights_tol:g})" if np.isfinite(dw_last)
                   else "||W|| = 0 at the end (nothing learned)")
        else:
            why = (f"at the end the per-period RMS error still falls by {de_last:.3g} per period "
                   f"(tolerance {criterion.error_tol:g})")
        return result(False, None, why, dw_last, de_last, e_last, tw, te, by)
    bad = np.nonzero(~ok)[0]
    i0 = int(bad[-1]) + 1 if bad.size else 0
    ts = float(tq[i0])
    # the test whose own last violation is the combined one decided
    bw = np.nonzero(~ok_w)[0]
    be = np.nonzero(~ok_e)[0]
    lw = int(bw[-1]) if bw.size else -1
    le = int(be[-1]) if be.size else -1
    by = "both" if lw == le else ("weights" if lw > le else "error")
    if t_end - ts < t_min:
        return result(False, None, f"settled only from {ts:.4g} s: {(t_end - ts) / P:.2f} periods before "
                                   f"the end, {criterion.min_periods:g} needed", dw_last, de_last, e_last,
                      tw, te, by)
    return result(True, ts, "converged (decided by " + ("both tests)" if by == "both" else f"the {by} test)"),
                  dw_last, de_last, e_last, tw, te, by)
