"""The linear error loop ``(e, r)`` of the PD + FSNN controller as a python-control system.

With the controller of the paper (partial inverse dynamics + ``W^T phi + K_v r``) the
errors obey::

    e' = -lam e + r
    J r' = -(K_v + B) r + w,         w = W~^T phi + eps + d   (N m)

so the poles are ``-lam`` and ``-(K_v + B) / J``: always real.  Each real pole has damping
ratio 1 (that is what :func:`control.damp` reports), but the loop as a second-order system
``J e'' + (K_v + B + J lam) e' + (K_v + B) lam e = w`` is *critically* damped only when the
two poles coincide, ``lam = (K_v + B) / J``.  For the paper's ``K_v = 2``, ``K_p = 30``
(``lam = 15``), ``J = 0.003164`` the poles are -15 and -632: overdamped, not critical.

python-control is imported inside the functions (it takes 1-2 s to import).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._repr import short_repr
from .loop import LoopDescription, as_loop

__all__ = ["ErrorLoop", "error_loop", "error_loop_system", "l1_norms_closed_form"]


def _loop(inertia: float | LoopDescription, kv: float | None, lam: float | None,
          damping: float | None) -> tuple[float, float, float, float]:
    """``(J, K_v, lam, B)`` of a description, or of the arguments (validated once, here)."""
    if isinstance(inertia, LoopDescription):
        loop = as_loop("error_loop", inertia, kv=kv, lam=lam, damping=damping)
    else:
        loop = LoopDescription(owner="error_loop", inertia=inertia, kv=kv, lam=lam,
                               damping=0.0 if damping is None else damping)
    return (loop.need("inertia"), loop.need("kv"), loop.need("lam"), loop.damping)


def _system(J: float, kv: float, lam: float, B: float) -> Any:
    import control as ct

    A = np.array([[-lam, 1.0], [0.0, -(kv + B) / J]])
    Bm = np.array([[0.0], [1.0 / J]])
    C = np.array([[1.0, 0.0], [0.0, 1.0], [-lam, 1.0]])
    D = np.zeros((3, 1))
    return ct.ss(A, Bm, C, D, inputs=["w"], outputs=["e", "r", "edot"], states=["e", "r"],
                 name="error_loop")


def _l1(J: float, kv: float, lam: float, B: float) -> dict[str, float]:
    a = kv + B
    p1, p2 = a / J, lam
    if abs(p1 - p2) <= 1e-9 * max(p1, p2):
        l1_edot = 2.0 / (math.e * J * p1)
    else:
        ts = math.log(p1 / p2) / (p1 - p2)
        l1_edot = 2.0 * (math.exp(-p2 * ts) - math.exp(-p1 * ts)) / (J * (p1 - p2))
    return {"e": 1.0 / (a * lam), "r": 1.0 / a, "edot": l1_edot}


def error_loop_system(inertia: float | LoopDescription, kv: float | None = None,
                      lam: float | None = None, *, damping: float | None = None) -> Any:
    """The error loop as a :class:`control.StateSpace` system.

    States ``e`` (rad) and ``r`` (rad/s); input ``w`` (N m: reconstruction error plus
    disturbance plus ``W~^T phi``); outputs ``e`` (rad), ``r`` (rad/s), ``edot`` (rad/s).

    Parameters
    ----------
    inertia : float or LoopDescription
        ``J`` in kg m^2, or the whole loop (then no other argument).
    kv : float
        ``K_v`` in N m s/rad.
    lam : float
        ``lambda`` in 1/s.
    damping : float, optional
        ``B`` in N m s/rad (default 0).

    Returns
    -------
    control.StateSpace
    """
    return _system(*_loop(inertia, kv, lam, damping))


def l1_norms_closed_form(inertia: float | LoopDescription, kv: float | None = None,
                         lam: float | None = None, *,
                         damping: float | None = None) -> dict[str, float]:
    """Closed-form L1 norms of the impulse responses from ``w`` to ``e``, ``r`` and ``e'``.

    With ``p1 = (K_v + B) / J`` and ``p2 = lam``: the responses to ``e`` and ``r`` are
    positive, so their L1 norms are the DC gains ``1 / ((K_v + B) lam)`` and
    ``1 / (K_v + B)``; the response to ``e'`` is ``(p1 e^{-p1 t} - p2 e^{-p2 t}) / (J (p1 -
    p2))``, which changes sign once at ``t* = ln(p1/p2) / (p1 - p2)`` and integrates to 0, so
    its L1 norm is ``2 (e^{-p2 t*} - e^{-p1 t*}) / (J (p1 - p2))`` (``2 / (e J p)`` when
    ``p1 = p2 = p``).

    Parameters
    ----------
    inertia : float or LoopDescription
        ``J`` in kg m^2, or the whole loop (then no other argument).
    kv : float
        PD gain ``K_v`` in N m s/rad.
    lam : float
        ``lambda`` in 1/s.
    damping : float, optional
        Plant damping ``B`` in N m s/rad (``>= 0``, default 0).

    Returns
    -------
    dict
        ``{"e": ..., "r": ..., "edot": ...}``: gains in rad/(N m) for ``e`` and
        rad/(N m s) for ``r`` and ``e'`` (multiply by a bound on ``|w|`` in N m).
    """
    return _l1(*_loop(inertia, kv, lam, damping))


@short_repr("inertia", "kv", "lam", "damping", "critically_damped", "verdict")
@dataclass(frozen=True)
class ErrorLoop:
    """Poles, damping and L1 gains of the error loop.

    Attributes
    ----------
    inertia, kv, lam, damping : float
        ``J`` (kg m^2), ``K_v`` (N m s/rad), ``lambda`` (1/s), ``B`` (N m s/rad).
    poles : ndarray
        Closed-loop poles in 1/s, slowest first (``-lam`` and ``-(K_v + B) / J``).
    damping_ratios : ndarray
        Per-pole damping ratios from :func:`control.damp` (1 for every real pole).
    natural_frequencies : ndarray
        Per-pole natural frequencies ``|p|`` in rad/s.
    zeta_second_order : float
        Damping ratio of ``J e'' + (K_v + B + J lam) e' + (K_v + B) lam e = w``:
        ``(lam + p1) / (2 sqrt(lam p1))``; 1 only for a repeated pole.
    wn_second_order : float
        ``sqrt(lam (K_v + B) / J)`` in rad/s.
    critically_damped : bool
        True when the two poles coincide (relative tolerance 1e-6).
    kv_critical : float
        The ``K_v`` that would make the loop critical at this ``lam``: ``J lam - B``
        (NaN when <= 0).
    lam_critical : float
        The ``lam`` that would make it critical at this ``K_v``: ``(K_v + B) / J``.
    step_info : dict
        :func:`control.step_info` of ``e`` for a unit step in ``w`` (times in s).
    l1_numeric : dict
        L1 norms of the impulse responses ``w -> e, r, e'``, integrated numerically from
        :func:`control.impulse_response`.
    l1_closed_form : dict
        The same from :func:`l1_norms_closed_form`.
    verdict : str
        One plain sentence about the damping.
    system : control.StateSpace
        The system itself (not in :meth:`to_dict`).
    """

    inertia: float
    kv: float
    lam: float
    damping: float
    poles: np.ndarray
    damping_ratios: np.ndarray
    natural_frequencies: np.ndarray
    zeta_second_order: float
    wn_second_order: float
    critically_damped: bool
    kv_critical: float
    lam_critical: float
    step_info: dict[str, float]
    l1_numeric: dict[str, float]
    l1_closed_form: dict[str, float]
    verdict: str
    system: Any = field(repr=False, compare=False)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary (poles as real numbers: they are always real here)."""
        return {
            "poles": [float(p.real) for p in self.poles],
            "damping_ratios": [float(z) for z in self.damping_ratios],
            "natural_frequencies": [float(w) for w in self.natural_frequencies],
            "zeta_second_order": self.zeta_second_order,
            "wn_second_order": self.wn_second_order,
            "critically_damped": self.critically_damped,
            "kv_critical": self.kv_critical,
            "lam_critical": self.lam_critical,
            "step_info": dict(self.step_info),
            "l1_numeric": dict(self.l1_numeric),
            "l1_closed_form": dict(self.l1_closed_form),
            "verdict": self.verdict,
        }


def error_loop(inertia: float | LoopDescription, kv: float | None = None,
               lam: float | None = None, *, damping: float | None = None,
               n_per_tau: int = 60) -> ErrorLoop:
    """Analyse the linear error loop with python-control.

    Parameters
    ----------
    inertia, kv, lam, damping : float
        ``J`` (kg m^2), ``K_v`` (N m s/rad), ``lambda`` (1/s), ``B`` (N m s/rad, default
        0); or ``inertia`` the whole :class:`LoopDescription` (then no other argument).
    n_per_tau : int
        Time steps per fastest time constant for the numerical L1 norms.

    Returns
    -------
    ErrorLoop

    Examples
    --------
    >>> loop = error_loop(0.003164, 2, 15)
    >>> [round(float(p.real), 1) for p in loop.poles], loop.critically_damped
    ([-15.0, -632.1], False)
    """
    import control as ct

    J, kv_, lam_, B = _loop(inertia, kv, lam, damping)
    sys_ = _system(J, kv_, lam_, B)
    wn, zeta, poles = ct.damp(sys_, doprint=False)
    order = np.argsort(np.abs(poles))
    poles, wn, zeta = poles[order], wn[order], zeta[order]
    a = kv_ + B
    p1, p2 = a / J, lam_
    wn2 = math.sqrt(p1 * p2)
    zeta2 = (p1 + p2) / (2 * wn2)
    critical = abs(p1 - p2) <= 1e-6 * max(p1, p2)
    kv_crit = J * p2 - B
    # step response of e to a unit step in w (output 0)
    try:
        info = ct.step_info(sys_[0, 0])
    except (IndexError, ValueError):
        # python-control's automatic time grid fails for very slow loops (poles ~1e-9 1/s):
        # a grid over 40 slow time constants
        slowest = float(np.min(np.abs(poles)))
        info = ct.step_info(sys_[0, 0], T=np.linspace(0.0, 40.0 / slowest, 40 * n_per_tau + 1))
    # numerical L1 norms: a fine uniform grid over 40 fast time constants (impulse response),
    # then a coarse one over 40 slow ones, continued from the state reached (initial response)
    from scipy.integrate import simpson

    slow, fast = float(np.min(np.abs(poles))), float(np.max(np.abs(poles)))
    t_fast = 40.0 / fast
    t_end = 40.0 / slow
    t1 = np.linspace(0.0, min(t_fast, t_end), 40 * n_per_tau + 1)
    r1 = ct.impulse_response(sys_, t1, return_states=True)
    y1 = np.asarray(r1.outputs).reshape(3, -1)
    l1_num = {k: float(simpson(np.abs(y1[i]), x=t1)) for i, k in enumerate(("e", "r", "edot"))}
    if t_end > t_fast * (1 + 1e-12):
        x1 = np.asarray(r1.states).reshape(2, -1)[:, -1]
        t2 = np.linspace(0.0, t_end - t_fast, 40 * n_per_tau + 1)
        y2 = np.asarray(ct.initial_response(sys_, t2, x1).outputs).reshape(3, -1)
        for i, k in enumerate(("e", "r", "edot")):
            l1_num[k] += float(simpson(np.abs(y2[i]), x=t2))
    l1_cf = _l1(J, kv_, lam_, B)
    if critical:
        verdict = (f"critically damped: repeated pole at {-p1:.6g} 1/s")
    else:
        kind = "overdamped" if zeta2 > 1 else "underdamped"
        verdict = (
            f"K_v = {kv_:.6g}, K_p = K_v lam = {kv_ * p2:.6g} with J = {J:.6g} is "
            f"NOT critically damped: real poles at {poles[0].real:.6g} and {poles[1].real:.6g} 1/s "
            f"({kind}, second-order zeta = {zeta2:.3g}); each real pole has damping ratio 1, "
            f"critical damping needs a repeated pole, i.e. lam = (K_v + B)/J = {p1:.6g} 1/s"
            + (f" or K_v = J lam - B = {kv_crit:.6g} N m s/rad" if kv_crit > 0 else "")
        )
    return ErrorLoop(
        inertia=J, kv=kv_, lam=p2, damping=B,
        poles=poles, damping_ratios=np.asarray(zeta, float),
        natural_frequencies=np.asarray(wn, float),
        zeta_second_order=zeta2, wn_second_order=wn2, critically_damped=bool(critical),
        kv_critical=kv_crit if kv_crit > 0 else math.nan, lam_critical=p1,
        step_info={k: float(v) for k, v in info.items()},
        l1_numeric=l1_num, l1_closed_form=l1_cf, verdict=verdict, system=sys_,
    )
