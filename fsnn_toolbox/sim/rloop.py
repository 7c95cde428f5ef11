"""The torque error the filtered-error loop sees: the one definition of "realised eps".

With ``e = q_d - q``, ``r = e' + lam e`` and the plant ``J q'' + B q' + F(q') + d = tau``
under ``tau = J_hat (q_d'' + lam e') + B_hat (q_d' + lam e) + tau_fsnn + K_v r``,
``J r' = J (q_d'' + lam e') - tau + B q' + F + d`` and ``B q' = B (q_d' + lam e) - B r``
give::

    J r' = -(K_v + B) r + w,
    w = F - tau_fsnn - d + (J - J_hat)(q_d'' + lam e') + (B - B_hat)(q_d' + lam e)

(``J_hat = B_hat = 0`` for PD alone; ``w = 0`` for exact compensation).  ``sup |w| / (K_v +
B)`` bounds ``|r|`` after the transient (comparison lemma): the *realised* bound that the
sweep's ``eps_realised`` figure and :func:`fsnn_toolbox.design.crosscheck_simulation`
both take from :func:`torque_error` (the closed-loop kernel evaluates the same expression,
in the same order, so the figures agree bit for bit).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba.extending import register_jitable

from .controllers import CONTROLLER_KIND_SPECS

__all__ = ["MISMATCH_KINDS", "model_mismatch", "torque_error", "realised_torque_error"]

#: controller kinds whose r-loop torque error is defined here (the others: NaN): those
#: registered with ``r_loop`` (:class:`fsnn_toolbox.sim.controllers.ControllerKind`)
MISMATCH_KINDS = tuple(n for n, k in CONTROLLER_KIND_SPECS.items() if k.r_loop)


def model_mismatch(scenario: Any) -> tuple[float, float]:
    """``(J - J_hat, B - B_hat)`` of a scenario's partial inverse dynamics.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    (float, float)
        kg m^2 and N m s/rad; ``(J, B)`` for PD alone, ``(0, 0)`` for exact compensation,
        NaN for a controller without that structure (regressor, cascade, spring, PID, open
        loop).
    """
    pl, c = scenario.plant, scenario.controller
    if c.kind in ("inverse_dynamics", "pd_fsnn"):
        _, cp, _ = c.kernel_params(pl.inertia, pl.damping)
        return float(pl.inertia - cp[2]), float(pl.damping - cp[3])
    if c.kind == "pd":
        return float(pl.inertia), float(pl.damping)
    if c.kind == "exact":
        return 0.0, 0.0
    return math.nan, math.nan


@register_jitable
def torque_error(friction: Any, tau_fsnn: Any, disturbance: Any, e: Any, e_dot: Any,
                 qd_dot: Any, qd_ddot: Any, lam: float, dj: float, db: float) -> Any:
    """``w = F - tau_fsnn - d + dJ (q_d'' + lam e') + dB (q_d' + lam e)`` (N m).

    Plain arithmetic, elementwise on arrays or on floats; a compiled kernel calls the same
    function (``register_jitable``), so the kernel's figure and the Python value agree.

    Parameters
    ----------
    friction, tau_fsnn, disturbance : float or ndarray
        N m, as logged.
    e, e_dot : float or ndarray
        Tracking error (rad) and its rate (rad/s).
    qd_dot, qd_ddot : float or ndarray
        Reference velocity and acceleration (rad/s, rad/s^2).
    lam : float
        ``lambda`` in 1/s.
    dj, db : float
        ``J - J_hat`` and ``B - B_hat`` (:func:`model_mismatch`).

    Returns
    -------
    float or ndarray
    """
    return (friction - tau_fsnn - disturbance
            + dj * (qd_ddot + lam * e_dot) + db * (qd_dot + lam * e))


def realised_torque_error(result: Any) -> np.ndarray:
    """:func:`torque_error` along a finished run, one value per logged row.

    Parameters
    ----------
    result : SimulationResult
        A run (its scenario gives the reference, ``lambda`` and the mismatch).

    Returns
    -------
    ndarray
        N m; NaN throughout for a controller outside :data:`MISMATCH_KINDS`.
    """
    sc = result.scenario
    dj, db = model_mismatch(sc)
    t = np.asarray(result.t, dtype=float)
    ref = sc.reference.evaluate(t)
    return np.asarray(torque_error(
        np.asarray(result["friction"], dtype=float), np.asarray(result["tau_fsnn"], dtype=float),
        np.asarray(result["disturbance"], dtype=float), np.asarray(result["e"], dtype=float),
        np.asarray(result["e_dot"], dtype=float), ref[1], ref[2], float(sc.controller.lam),
        dj, db))
