"""Validation by simulation: the identified arm driven by the logged torque over short windows.

The base parameters are not a full set of link inertias, so the forward dynamics is built
from the identified inverse dynamics itself: ``T(q, q', q'') = W(q, q', q'') beta + payload +
friction`` is affine in ``q''``, so ``M(q) = [T(q, q', e_k) - T(q, q', 0)]_k`` and
``q'' = M^-1 (tau_log - T(q, q', 0))``.  Semi-implicit Euler with ``substeps`` per log sample;
a window starts from the logged state.  An ``M`` that is not positive definite (the base
parameters of a poorly excited arm can give one) is a :class:`~fsnn_toolbox.errors.SimulationError`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import SimulationError
from .idim import RunRegressors, design_matrix
from .logs import RobotLog

__all__ = ["simulate_window"]


def _torque(model: Any, kind: str, log: RobotLog, q: NDArray[np.float64], v: NDArray[np.float64],
            a: NDArray[np.float64]) -> NDArray[np.float64]:
    n = q.shape[0]
    sub = RobotLog(log.label, np.zeros(n), q, v, a, np.zeros_like(q), np.zeros_like(q), log.payload_mass,
                   log.payload_com)
    rr = RunRegressors.build(model.arm, sub, armature=model.armature)
    fit = model.fits[kind]
    return np.asarray(design_matrix(rr, model.base, fit.friction) @ fit.theta + rr.payload)


def simulate_window(model: Any, log: RobotLog, start: int, n_samples: int, *, kind: str = "fsnn",
                    substeps: int = 10) -> dict[str, Any]:
    """Simulate ``n_samples`` log samples from sample ``start`` driven by the logged torque.

    Parameters
    ----------
    model : RobotModel
    log : RobotLog
    start, n_samples : int
        The window, in samples of the log.
    kind : {"fsnn", "linear"}
    substeps : int
        Integration steps per log sample.

    Returns
    -------
    dict
        ``t`` (s), ``q`` (simulated, rad, shape (n_samples, n_joints)), ``q_log`` and
        ``rms_rad`` (per joint).
    """
    nj = log.q.shape[1]
    stop = min(start + n_samples, log.n_samples)
    q = log.q[start].copy()
    v = log.v[start].copy()
    dt = float(log.t[1] - log.t[0]) / substeps
    eye = np.eye(nj)
    out = np.empty((stop - start, nj))
    for k in range(start, stop):
        out[k - start] = q
        for s in range(substeps):
            frac = s / substeps
            tau = log.tau[k] if k + 1 >= stop else (1 - frac) * log.tau[k] + frac * log.tau[k + 1]
            Q = np.repeat(q[None, :], nj + 1, axis=0)
            V = np.repeat(v[None, :], nj + 1, axis=0)
            A = np.vstack([np.zeros(nj), eye])
            T = _torque(model, kind, log, Q, V, A)
            M = (T[1:] - T[0]).T
            try:
                acc = np.linalg.solve(M, tau - T[0])
            except np.linalg.LinAlgError:
                raise SimulationError(f"{log.label}: the identified mass matrix is singular at sample {k}") from None
            if np.any(np.linalg.eigvalsh(0.5 * (M + M.T)) <= 0):
                raise SimulationError(f"{log.label}: the identified mass matrix is not positive definite at "
                                      f"sample {k} (the base parameters are not a physical arm there)")
            v = v + dt * acc
            q = q + dt * v
    ql = log.q[start:stop]
    return {"t": log.t[start:stop], "q": out, "q_log": ql,
            "rms_rad": np.sqrt(np.mean((out - ql) ** 2, axis=0)).tolist()}
