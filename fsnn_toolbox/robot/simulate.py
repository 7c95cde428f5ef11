"""Validation by simulation: the identified arm driven by the logged torque over short windows.

A physically consistent model (``[fit] physical = true``) is a rigid-body arm: its forward
dynamics is Pinocchio's articulated-body algorithm (``aba``) on the identified link inertias
and rotor inertias (the payload added to the flange's link), with the friction subtracted
from the logged torque.  Otherwise the base parameters are not a full set of link inertias, so the forward dynamics is built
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

__all__ = ["simulate_window", "simulate_windows"]


def _regressors(model: Any, log: RobotLog, q: NDArray[np.float64], v: NDArray[np.float64],
                a: NDArray[np.float64]) -> RunRegressors:
    n = q.shape[0]
    sub = RobotLog(log.label, np.zeros(n), q, v, a, np.zeros_like(q), np.zeros_like(q), log.payload_mass,
                   log.payload_com)
    return RunRegressors.build(model.arm, sub, armature=model.armature)


def _torque(model: Any, kind: str, log: RobotLog, q: NDArray[np.float64], v: NDArray[np.float64],
            a: NDArray[np.float64], states: list[NDArray[np.float64]], loads: NDArray[np.float64]
            ) -> NDArray[np.float64]:
    rr = _regressors(model, log, q, v, a)
    fit = model.fits[kind]
    X = design_matrix(rr, model.base, fit.friction, fit.payload_masses, states, loads)
    return np.asarray(X @ fit.theta + rr.payload)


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
        ``rms_rad`` (per joint) and ``method`` (``"aba"`` or ``"regressor"``).
    """
    nj = log.q.shape[1]
    fit = model.fits[kind]
    aba = None
    if fit.standard is not None:
        from .arm import pinocchio

        pin = pinocchio()
        arm = model.arm
        pi = fit.standard[:10 * nj] + arm.payload_params(log.payload_mass, log.payload_com)
        mc = fit.payload_moment(log.payload_mass)
        if mc is not None:
            pi = pi + arm.payload_moment_columns() @ mc
        pm = arm._model_with(pi, fit.standard[10 * nj:])
        pd = pm.createData()
        inv = np.empty_like(arm.order)
        inv[arm.order] = np.arange(arm.order.size)
        w_f = fit.split(model.n_base)[1]

        def aba(q: NDArray[np.float64], v: NDArray[np.float64], tau: NDArray[np.float64],
                st: list[NDArray[np.float64]], ld: NDArray[np.float64]) -> NDArray[np.float64]:
            f = np.array([fr.features(v[j:j + 1], q[j:j + 1], st[j][None, :], ld[j:j + 1])[0] @ w_f[j]
                          for j, fr in enumerate(fit.friction)])
            return np.asarray(pin.aba(pm, pd, q[inv], v[inv], (tau - f)[inv]))[arm.order]
    stop = min(start + n_samples, log.n_samples)
    # each joint's pre-sliding state: the log's up to the window's start, then the simulation's
    st = [fr.initial_state(log.q[:start + 1, j]) for j, fr in enumerate(fit.friction)]
    q = log.q[start].copy()
    v = log.v[start].copy()
    # a load-dependent friction's load: the nominal rigid-body torque at the state and the last
    # step's acceleration (the logged one at the start), so the step stays explicit in q''
    has_load = any(fr.load for fr in fit.friction)
    acc = log.a[start].copy()

    def load_now() -> NDArray[np.float64]:
        if not has_load:
            return np.zeros(nj)
        t_nom = _regressors(model, log, q[None, :], v[None, :], acc[None, :]).tau_nominal
        assert t_nom is not None
        return np.asarray(t_nom[0])

    dt = float(log.t[1] - log.t[0]) / substeps
    eye = np.eye(nj)
    out = np.empty((stop - start, nj))
    for k in range(start, stop):
        out[k - start] = q
        for s in range(substeps):
            frac = s / substeps
            tau = log.tau[k] if k + 1 >= stop else (1 - frac) * log.tau[k] + frac * log.tau[k + 1]
            if aba is not None:
                acc = aba(q, v, tau, st, load_now())
                v = v + dt * acc
                q = q + dt * v
                st = [fr.advance(st[j], dt * v[j]) for j, fr in enumerate(fit.friction)]
                continue
            Q = np.repeat(q[None, :], nj + 1, axis=0)
            V = np.repeat(v[None, :], nj + 1, axis=0)
            A = np.vstack([np.zeros(nj), eye])
            T = _torque(model, kind, log, Q, V, A, [np.repeat(s[None, :], nj + 1, axis=0) for s in st],
                        np.repeat(load_now()[None, :], nj + 1, axis=0))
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
            st = [fr.advance(st[j], dt * v[j]) for j, fr in enumerate(fit.friction)]
    ql = log.q[start:stop]
    return {"t": log.t[start:stop], "q": out, "q_log": ql,
            "rms_rad": np.sqrt(np.mean((out - ql) ** 2, axis=0)).tolist(),
            "method": "aba" if aba is not None else "regressor"}


def simulate_windows(model: Any, log: RobotLog, n_windows: int, window: float, *, substeps: int = 5) -> dict[str, Any]:
    """``n_windows`` windows of ``window`` seconds, evenly spread over the log, for both models.

    Parameters
    ----------
    model : RobotModel
        The identified arm (both friction models are simulated).
    log : RobotLog
        The run: each window starts from its logged state and is driven by its logged torque.
    n_windows : int
        Number of windows (one: centred in the log).
    window : float
        Window duration, s: ``round(window fs) + 1`` samples (at least 2), which span
        ``window_s`` = ``(n - 1) / fs`` seconds.
    substeps : int
        Integration steps per log sample.

    Returns
    -------
    dict
        ``window_s`` (the duration the windows span, s), ``starts`` (sample indices),
        ``method`` and per model (``fsnn``, ``linear``) ``rms_rad``: each joint's position
        RMS averaged over the windows.

    Raises
    ------
    SimulationError
        The identified mass matrix is singular or not positive definite along a window.
    """
    n = max(2, int(round(window * log.fs)) + 1)
    last = max(log.n_samples - n, 0)
    starts = [int(round(x)) for x in np.linspace(0, last, n_windows)] if n_windows > 1 else [last // 2]
    out: dict[str, Any] = {"window_s": (n - 1) / log.fs, "starts": starts}
    for kind in model.fits:
        rms = [simulate_window(model, log, s0, n, kind=kind, substeps=substeps) for s0 in starts]
        out["method"] = rms[0]["method"]
        out[kind] = {"rms_rad": np.mean([r["rms_rad"] for r in rms], axis=0).tolist()}
    return out
