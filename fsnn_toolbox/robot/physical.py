"""Physically consistent identification: every link a realisable rigid body.

A link's 10 standard parameters are physically consistent when its pseudo-inertia matrix
``J = [[Sigma, h], [h^T, m]]`` (``Sigma = tr(I)/2 * 1 - I`` with ``I`` about the joint frame's
origin, ``h = m c``) is positive semi-definite — the condition that implies ``m >= 0``, a
positive-definite inertia and the triangle inequalities of its principal moments (Wensing,
Kim, Slotine 2017).  The solve parametrises ``J = L L^T`` with ``L`` lower triangular (10
numbers per link; Rucker and Wensing's log-Cholesky form keeps the diagonal positive as
``exp``), so every iterate is consistent, and minimises the same weighted least squares as the
base-parameter fit — over the full standard parameters, the rotor inertias (``>= 0``) and the
friction weights — plus ``prior * ||pi - pi_URDF||^2`` for the directions the data cannot see
(CasADi, IPOPT, started from the URDF's inertias).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import SimulationError

__all__ = ["pseudo_inertia", "params_from_pseudo", "fit_physical", "is_consistent"]


def pseudo_inertia(pi: NDArray[np.float64]) -> NDArray[np.float64]:
    """The 4x4 pseudo-inertia of one link's 10 standard parameters (Pinocchio's order)."""
    m, mx, my, mz, ixx, ixy, iyy, ixz, iyz, izz = (float(x) for x in pi)
    Ib = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    S = 0.5 * np.trace(Ib) * np.eye(3) - Ib
    J = np.zeros((4, 4))
    J[:3, :3] = S
    J[:3, 3] = J[3, :3] = (mx, my, mz)
    J[3, 3] = m
    return J


def params_from_pseudo(J: Any) -> list[Any]:
    """The 10 standard parameters of a pseudo-inertia (works on numpy and CasADi matrices)."""
    S = J[0:3, 0:3]
    tr = S[0, 0] + S[1, 1] + S[2, 2]
    # I = tr(Sigma) 1 - Sigma
    return [J[3, 3], J[0, 3], J[1, 3], J[2, 3], tr - S[0, 0], -S[0, 1], tr - S[1, 1], -S[0, 2], -S[1, 2],
            tr - S[2, 2]]


def is_consistent(pi: NDArray[np.float64], *, tol: float = 1e-9) -> bool:
    """Whether every link of ``pi`` (length ``10 n``) has a positive semi-definite pseudo-inertia.

    Parameters
    ----------
    pi : ndarray
        Standard parameters, 10 per link (Pinocchio's ``toDynamicParameters`` order).
    tol : float
        Smallest eigenvalue allowed below zero, relative to the link's mass (at least 1).

    Returns
    -------
    bool
    """
    p = np.asarray(pi, dtype=np.float64).reshape(-1, 10)
    return all(np.linalg.eigvalsh(pseudo_inertia(r)).min() >= -tol * max(1.0, abs(r[0])) for r in p)


def fit_physical(G: NDArray[np.float64], b: NDArray[np.float64], pi_nominal: NDArray[np.float64], n_joints: int,
                 *, prior: float = 1e-6, max_iter: int = 500) -> NDArray[np.float64]:
    """Minimise ``theta^T G theta - 2 b^T theta + prior ||pi - pi_nom||^2`` over consistent links.

    Parameters
    ----------
    G, b : ndarray
        Weighted normal equations on ``theta = [pi (10 n), armature (n), friction weights]``.
    pi_nominal : ndarray, shape (10 n,)
        The URDF's standard parameters (start and prior).
    n_joints : int
    prior : float
        Prior weight relative to the mean diagonal of ``G`` on the standard-parameter columns.
    max_iter : int
        IPOPT iterations.

    Returns
    -------
    ndarray
        ``theta``, its links physically consistent.

    Raises
    ------
    SimulationError
        IPOPT did not converge.
    """
    import casadi as ca

    nl = len(pi_nominal) // 10
    p = G.shape[0]
    n_std = 10 * nl
    n_rest = p - n_std
    # the variables: 10 log-Cholesky numbers per link, then armature and friction as they are
    z = ca.SX.sym("z", 10 * nl + n_rest)
    pis = []
    z0 = []
    tril = [(i, j) for i in range(4) for j in range(i + 1)]
    for k in range(nl):
        Jn = pseudo_inertia(pi_nominal[10 * k:10 * k + 10]) + 1e-6 * np.eye(4)
        Ln = np.linalg.cholesky(Jn)
        zk = z[10 * k:10 * k + 10]
        L = ca.SX.zeros(4, 4)
        for q, (i, j) in enumerate(tril):
            L[i, j] = ca.exp(zk[q]) if i == j else zk[q]
            z0.append(np.log(Ln[i, j]) if i == j else Ln[i, j])
        pis.extend(params_from_pseudo(L @ L.T))
    theta = ca.vertcat(*pis, z[10 * nl:])
    scale = float(np.mean(np.diag(G)[:n_std])) or 1.0
    pin = ca.vertcat(*pis) - pi_nominal
    obj = (ca.mtimes([theta.T, G, theta]) - 2 * ca.mtimes(b.reshape(1, -1), theta)) / scale \
        + prior * ca.dot(pin, pin)
    lbx = np.full(10 * nl + n_rest, -np.inf)
    lbx[10 * nl:10 * nl + n_joints] = 0.0  # rotor inertias >= 0
    x0 = np.concatenate([z0, np.zeros(n_rest)])
    solver = ca.nlpsol("robot_physical", "ipopt", {"x": z, "f": obj},
                       {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": max_iter})
    res = solver(x0=x0, lbx=lbx)
    stat = solver.stats()
    if not stat.get("success", False):
        raise SimulationError(f"the physically consistent fit did not converge ({stat.get('return_status')})")
    out = ca.Function("theta", [z], [theta])(res["x"])
    return np.asarray(out.full()).reshape(-1)
