"""The static band ``[F(0-), F(0+)]`` of a logged axis from its stick/slip events.

At rest the friction is set-valued: the axis stays stuck while the drive lies between the
one-sided limits ``F(0-)`` and ``F(0+)``, and breaks away when it leaves that band.  A
stuck axis does not accelerate, so while it is stuck the logged drive (force or torque)
*is* the friction acting on it, and at the slip onset it is the breakaway force.  This is
an event statistic, not a Fourier curve's value at zero: the curve's limits are decided by
the few samples beside the jump, the events by every breakaway in the log.

:func:`stick_events` finds the stuck intervals (``|velocity| < stick_velocity`` for at least
``min_stuck`` s, so that a fast reversal through zero is not a stick) and the slip onset
that ends each one (its direction: the sign of the velocity after it);
:func:`static_band_from_events` estimates ``F(0+)`` and ``F(0-)`` as the mean drive at the
onsets in each direction (the drive of the last stuck sample: it held over the interval in
which the axis broke away), with a 95 % confidence interval from the events' spread
(Student's t), and records the largest drive held while stuck beside it (a lower bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._repr import short_repr
from ..errors import param_error
from .transitions import STICK_FRACTION, _check_stick

__all__ = ["StickEvents", "StaticBand", "stick_events", "static_band_from_events", "MIN_STUCK_S"]

#: default shortest stuck interval, s: a reversal through the band at the log's accelerations
#: lasts well under 1 ms; a stick lasts as long as the drive needs to cross the band
MIN_STUCK_S = 0.02


@dataclass(frozen=True)
class StickEvents:
    """Stuck intervals of a log and the slip onsets that end them.

    Attributes
    ----------
    start, stop : ndarray of int
        Each stuck interval is the rows ``start[k]:stop[k]``; ``stop[k]`` is the first moving
        row after it (the slip onset).  Intervals that reach the end of the log are left out
        (no onset), and so are those that begin at its first row (their start is unknown).
    direction : ndarray of float
        ``+1`` or ``-1``: the sign of the velocity after the onset.
    breakaway : ndarray
        The drive at the last stuck row of each interval (force or torque unit).
    held_max : ndarray
        ``direction * max(direction * drive)`` over each stuck interval (the largest drive held
        in the direction of the coming slip).
    stick_velocity : float
        The stuck band used (velocity unit).
    min_stuck : float
        The shortest interval kept, s.
    stuck_start, stuck_stop : ndarray of int
        Every stuck interval of at least ``min_stuck`` (those at the log's ends included):
        the rows :meth:`stuck_mask` marks.
    """

    start: NDArray[np.int64]
    stop: NDArray[np.int64]
    direction: NDArray[np.float64]
    breakaway: NDArray[np.float64]
    held_max: NDArray[np.float64]
    stick_velocity: float
    min_stuck: float
    stuck_start: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    stuck_stop: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __len__(self) -> int:
        """Number of slip onsets."""
        return int(self.start.size)

    def select(self, keep: ArrayLike) -> StickEvents:
        """The events where ``keep`` (one bool per event) is true; the stuck intervals stay.

        Parameters
        ----------
        keep : array_like of bool

        Returns
        -------
        StickEvents
        """
        k = np.asarray(keep, dtype=bool)
        return StickEvents(self.start[k], self.stop[k], self.direction[k], self.breakaway[k],
                           self.held_max[k], self.stick_velocity, self.min_stuck,
                           self.stuck_start, self.stuck_stop)

    def stuck_mask(self, n: int) -> NDArray[np.bool_]:
        """Rows inside a stuck interval of at least ``min_stuck`` (of a log of ``n`` rows),
        those at the log's ends included."""
        m = np.zeros(n, dtype=bool)
        for a, b in zip(self.stuck_start, self.stuck_stop):
            m[a:b] = True
        return m


@short_repr("f0_plus", "f0_minus", "n_plus", "n_minus")
@dataclass(frozen=True)
class StaticBand:
    """``F(0+)`` and ``F(0-)`` estimated from the breakaway events.

    Attributes
    ----------
    f0_plus, f0_minus : float
        Mean drive at the slip onsets in positive / negative direction (NaN without events).
    ci95_plus, ci95_minus : (float, float)
        95 % confidence intervals of those means (Student's t on the events; NaN with fewer
        than two events).
    sd_plus, sd_minus : float
        Standard deviation of the breakaway drive over the events.
    held_plus, held_minus : float
        Mean of the largest drive held while stuck before each onset.
    n_plus, n_minus : int
        Events in each direction.
    stick_velocity, min_stuck : float
        How the events were found (velocity unit, s).
    method : str
        What was measured, in words.
    """

    f0_plus: float
    f0_minus: float
    ci95_plus: tuple[float, float]
    ci95_minus: tuple[float, float]
    sd_plus: float
    sd_minus: float
    held_plus: float
    held_minus: float
    n_plus: int
    n_minus: int
    stick_velocity: float
    min_stuck: float
    method: str = field(default="mean drive at the last stuck sample before each slip onset")

    @property
    def complete(self) -> bool:
        """Both sides estimated (at least two events each)."""
        return self.n_plus >= 2 and self.n_minus >= 2

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (what the model file's ``stick_band`` holds)."""
        def fin(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "f0_plus": fin(self.f0_plus), "f0_minus": fin(self.f0_minus),
            "ci95_plus": [fin(x) for x in self.ci95_plus],
            "ci95_minus": [fin(x) for x in self.ci95_minus],
            "sd_plus": fin(self.sd_plus), "sd_minus": fin(self.sd_minus),
            "held_plus": fin(self.held_plus), "held_minus": fin(self.held_minus),
            "n_plus": int(self.n_plus), "n_minus": int(self.n_minus),
            "stick_velocity": float(self.stick_velocity), "min_stuck_s": float(self.min_stuck),
            "method": self.method,
        }

    def summary(self, unit: str = "") -> str:
        """One line: both limits with their intervals and event counts."""
        u = f" {unit}" if unit else ""

        def side(f: float, ci: tuple[float, float], n: int) -> str:
            return f"{f:.4g}{u} (95 % CI {ci[0]:.4g} .. {ci[1]:.4g}, {n} events)"

        return (f"static band from the breakaway events: F(0+) = "
                f"{side(self.f0_plus, self.ci95_plus, self.n_plus)}, F(0-) = "
                f"{side(self.f0_minus, self.ci95_minus, self.n_minus)}")


def stick_events(t: ArrayLike, velocity: ArrayLike, drive: ArrayLike, *,
                 stick_velocity: float | None = None, min_stuck: float = MIN_STUCK_S) -> StickEvents:
    """Find the stuck intervals and the slip onsets that end them.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, increasing.
    velocity : array_like, shape (n,)
        Velocity (any unit; the derived one of a log).
    drive : array_like, shape (n,)
        The drive force or torque.
    stick_velocity : float, optional
        ``|velocity|`` below this is stuck; default ``STICK_FRACTION * max |velocity|`` (as
        :func:`~fsnn_toolbox.data.find_transitions`).
    min_stuck : float
        Shortest stuck interval, s (> 0).

    Returns
    -------
    StickEvents

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(200) * 1e-3
    >>> v = np.where((t > 0.05) & (t < 0.12), 0.0, 1.0)
    >>> u = np.where(t < 0.12, 0.5 + 5 * t, 0.8)
    >>> ev = stick_events(t, v, u, stick_velocity=0.1)
    >>> len(ev), int(ev.stop[0]), round(float(ev.breakaway[0]), 3)
    (1, 120, 1.095)
    """
    owner = "stick_events"
    tt = np.asarray(t, dtype=np.float64).ravel()
    vv = np.asarray(velocity, dtype=np.float64).ravel()
    uu = np.asarray(drive, dtype=np.float64).ravel()
    if not (tt.shape == vv.shape == uu.shape):
        raise param_error(owner, "drive", f"arrays of the same length as t ({tt.size})",
                          f"{vv.size} and {uu.size}")
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(vv)) and np.all(np.isfinite(uu))):
        raise param_error(owner, "velocity", "finite values (with finite t and drive)", "non-finite values")
    try:
        ms = float(min_stuck)
    except (TypeError, ValueError):
        raise param_error(owner, "min_stuck", "a finite number > 0", min_stuck) from None
    if not (math.isfinite(ms) and ms > 0):
        raise param_error(owner, "min_stuck", "a finite number > 0", min_stuck)
    s = _check_stick(owner, stick_velocity)
    if s is None:
        vmax = float(np.max(np.abs(vv))) if vv.size else 0.0
        s = STICK_FRACTION * vmax if vmax > 0 else math.inf
    stuck = np.abs(vv) < s
    d = np.diff(np.concatenate(([0], stuck.astype(np.int8), [0])))
    a_all, b_all = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    long = (tt[b_all - 1] - tt[a_all] >= ms - 1e-12) if a_all.size else np.zeros(0, dtype=bool)
    sa, sb = a_all[long], b_all[long]
    keep = (sa > 0) & (sb < tt.size)
    a, b = sa[keep], sb[keep]
    direction = np.sign(vv[b]) if a.size else np.zeros(0)
    breakaway = uu[b - 1] if a.size else np.zeros(0)
    held = np.array([dk * np.max(dk * uu[ak:bk]) for ak, bk, dk in zip(a, b, direction)])
    return StickEvents(a.astype(np.int64), b.astype(np.int64), direction.astype(np.float64),
                       breakaway.astype(np.float64), held.astype(np.float64), float(s), ms,
                       sa.astype(np.int64), sb.astype(np.int64))


def _mean_ci(x: NDArray[np.float64]) -> tuple[float, tuple[float, float], float]:
    if x.size == 0:
        return math.nan, (math.nan, math.nan), math.nan
    m = float(np.mean(x))
    if x.size < 2:
        return m, (math.nan, math.nan), math.nan
    from scipy import stats

    sd = float(np.std(x, ddof=1))
    h = float(stats.t.ppf(0.975, x.size - 1)) * sd / math.sqrt(x.size)
    return m, (m - h, m + h), sd


def static_band_from_events(events: StickEvents) -> StaticBand:
    """``F(0+)``, ``F(0-)`` and their 95 % confidence intervals from the breakaway events.

    Parameters
    ----------
    events : StickEvents
        From :func:`stick_events`.

    Returns
    -------
    StaticBand
    """
    pos, neg = events.direction > 0, events.direction < 0
    fp, cip, sdp = _mean_ci(events.breakaway[pos])
    fn, cin, sdn = _mean_ci(events.breakaway[neg])
    hp = float(np.mean(events.held_max[pos])) if np.any(pos) else math.nan
    hn = float(np.mean(events.held_max[neg])) if np.any(neg) else math.nan
    return StaticBand(fp, fn, cip, cin, sdp, sdn, hp, hn, int(np.count_nonzero(pos)),
                      int(np.count_nonzero(neg)), events.stick_velocity, events.min_stuck)
