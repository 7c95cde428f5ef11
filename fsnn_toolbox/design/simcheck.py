"""Check the design bounds against a closed-loop simulation of :mod:`fsnn_toolbox.sim`.

After the transient, the simulated ``sup |r|`` must stay below ``r_bound``.  Two bounds are
compared:

* the *a-priori* one, computed before the run (``GainCheck.r_bound`` or any number), e.g.
  for PD with partial inverse dynamics and no network ``eps = F(v)``, so
  ``eps_N = max |F| = F_s``;
* the *realised* one, from the torque error the filtered-error loop actually saw,
  ``w(t) = friction - tau_fsnn - disturbance + (J - J_hat)(q_d'' + lam e') + (B -
  B_hat)(q_d' + lam e)`` (``J r' = -(K_v + B) r + w``;
  :func:`fsnn_toolbox.sim.rloop.torque_error`, the definition the sweep's
  ``eps_realised`` uses too): ``sup |r| <= sup |w| / (K_v + B)`` after the transient
  (comparison lemma).  This holds for every law and every run, and tests the simulator and
  the bound formula together.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._repr import short_repr
from ..errors import param_error

__all__ = ["SimulationCheck", "crosscheck_simulation"]


@short_repr("sup_r", "r_bound", "ratio", "passed")
@dataclass(frozen=True)
class SimulationCheck:
    """Result of :func:`crosscheck_simulation`.

    Attributes
    ----------
    t_from : float
        Start of the post-transient window, s.
    sup_r, sup_e, sup_edot : float
        Simulated sups after ``t_from`` (rad/s, rad, rad/s).
    realised_eps : float
        ``sup |w|`` of the r-loop's torque error :func:`~fsnn_toolbox.sim.rloop.torque_error`
        over the window (started ``20 J / (K_v + B)`` earlier), N m.
    r_bound_realised : float
        ``realised_eps / (K_v + B)``, rad/s.
    r_bound : float
        The a-priori bound checked (NaN when not given), rad/s.
    ratio : float
        ``sup_r / r_bound`` (or over ``r_bound_realised`` when no a-priori bound is given).
    passed : bool
        ``sup_r`` within the bound(s), up to the discretisation slack ``rtol``.
    """

    t_from: float
    sup_r: float
    sup_e: float
    sup_edot: float
    realised_eps: float
    r_bound_realised: float
    r_bound: float
    ratio: float
    passed: bool

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return asdict(self)


def crosscheck_simulation(result: Any, *, r_bound: float | None = None,
                          transient: float | None = None, rtol: float = 1e-3) -> SimulationCheck:
    """Compare a :class:`~fsnn_toolbox.sim.SimulationResult` with the design bounds.

    Parameters
    ----------
    result : SimulationResult
        A finished run (its scenario gives ``J``, ``B``, ``K_v``, ``lam``) of a controller
        with the filtered-error structure (:data:`~fsnn_toolbox.sim.rloop.MISMATCH_KINDS`).
    r_bound : float, optional
        An a-priori bound on ``|r|`` to check, rad/s.
    transient : float, optional
        Length of the transient to skip, s; default ``20 max(J / (K_v + B), 1 / lam)``
        (at most half the run).
    rtol : float
        Slack for the simulator's time discretisation: ``sup_r <= bound (1 + rtol) + rtol
        (max|friction| + max|disturbance|) / (K_v + B)``.  The bounds are exact for the
        continuous-time loop and tight in long slip phases (PD alone settles to
        ``r = F_c / (K_v + B)``), while the simulator holds the feed-forward over each step.

    Returns
    -------
    SimulationCheck
    """
    from ..sim.rloop import MISMATCH_KINDS, realised_torque_error

    owner = "crosscheck_simulation"
    sc = result.scenario
    if sc.controller.kind not in MISMATCH_KINDS:
        raise param_error(owner, "result", f"a run of a controller in {MISMATCH_KINDS}",
                          sc.controller.kind)
    J, B = float(sc.plant.inertia), float(sc.plant.damping)
    kv, lam = float(sc.controller.kv), float(sc.controller.lam)
    a = kv + B
    if not a > 0:
        raise param_error(owner, "result", "a run with K_v + B > 0", a)
    t = np.asarray(result.t)
    if t.size < 3:
        raise param_error(owner, "result", "a run with at least 3 logged rows", t.size)
    tau_r = J / a
    t_from = 20 * max(tau_r, 1 / lam) if transient is None else float(transient)
    t_from = min(t_from, 0.5 * float(t[-1]))
    m = t >= t_from
    m_eps = t >= t_from - 20 * tau_r
    w = realised_torque_error(result)
    eps_real = float(np.max(np.abs(w[m_eps])))
    sup_r = float(np.max(np.abs(result["r"][m])))
    rb_real = eps_real / a
    rb = math.nan if r_bound is None else float(r_bound)
    scale = (float(np.max(np.abs(result["friction"]))) + float(np.max(np.abs(
        result["disturbance"])))) / a
    atol = rtol * scale
    ok = sup_r <= rb_real * (1 + rtol) + atol
    if r_bound is not None:
        ok = ok and sup_r <= rb * (1 + rtol) + atol
    return SimulationCheck(
        t_from=float(t_from), sup_r=sup_r, sup_e=float(np.max(np.abs(result["e"][m]))),
        sup_edot=float(np.max(np.abs(result["e_dot"][m]))), realised_eps=eps_real,
        r_bound_realised=rb_real, r_bound=rb,
        ratio=sup_r / (rb if r_bound is not None else rb_real) if (
            rb if r_bound is not None else rb_real) > 0 else math.inf,
        passed=bool(ok),
    )
