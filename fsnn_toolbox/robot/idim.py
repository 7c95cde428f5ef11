"""Inverse-dynamics identification (IDIM) of an arm: base parameters and per-joint friction
in one weighted least squares.

For joint ``j`` at sample ``k``::

    tau_j = Y_j(q, q', q'') beta  +  I_a,j q''_j  +  f_j(q'_j [, q_j])  +  Y_j pi_payload

``beta`` are the base parameters (the columns of the rigid-body regressor, armature columns
included, that QR with column pivoting keeps independent on the fit data), ``I_a,j`` the rotor
inertia, ``f_j`` the joint's friction (:class:`~fsnn_toolbox.robot.friction.JointFriction`)
and ``pi_payload`` the run's known payload at the flange (a load term, not identified).

The solve is Gautier's weighted least squares: a first ordinary pass gives the residual
standard deviation of each joint, the rows of joint ``j`` are divided by it, and the columns
are scaled to unit norm; ``ridge`` is added to that scaled Gram matrix.  Standard deviations of
the parameters are ``sqrt(diag(s^2 (X^T X + ridge)^-1))`` of the weighted problem.

With a friction shape (``[friction] shape``, :mod:`fsnn_toolbox.model.shape`) every solve
(the folds' and the final one) is the QP under every joint's shape constraints on its whole
velocity curve (FSNN neurons and the viscous term); the weighting pass stays unconstrained.

Harmonics and ridge are chosen by blocked cross-validation **on the fit runs only**: each run
is cut into ``folds`` contiguous blocks, fold ``i`` holds out the ``i``-th block of every run,
and the score is the six-joint mean of ``100 ||tau_hat - tau|| / ||tau||`` on the held-out
blocks (the logged, unfiltered torque).  The linear-friction baseline gets the same solve and
the same ridge selection.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from .arm import Arm
from .friction import JointFriction
from .logs import RobotLog
from .spec import FrictionSpec

__all__ = ["BaseParameters", "FrictionFit", "base_parameters", "fit_friction_model", "design_matrix",
           "relative_error", "RunRegressors", "friction_constraints", "make_physical", "data_hash"]


@dataclass(frozen=True)
class BaseParameters:
    """Which regressor columns are identifiable, and how the others fold into them.

    Attributes
    ----------
    index : tuple of int
        Columns of ``[Y | armature]`` kept (sorted).
    names : tuple of str
        Their names (``<joint>.<m|mx|...>`` or ``<joint>.armature``).
    grouping : ndarray, shape (n_base, n_dependent)
        ``beta = pi[index] + grouping @ pi[dependent]``.
    dependent : tuple of int
        The other columns.
    """

    index: tuple[int, ...]
    names: tuple[str, ...]
    grouping: NDArray[np.float64]
    dependent: tuple[int, ...]

    def describe(self, i: int, *, tol: float = 1e-6, top: int = 4) -> str:
        """``beta_i`` as ``pi_a + k pi_b + ...`` (the largest ``top`` terms)."""
        terms = [self.names[i]]
        g = self.grouping[i]
        order = np.argsort(-np.abs(g))[:top]
        allnames = self._all_names
        for k in order:
            if abs(g[k]) > tol:
                terms.append(f"{g[k]:+.4g} {allnames[self.dependent[k]]}")
        return " ".join(terms)

    _all_names: tuple[str, ...] = ()


def base_parameters(W: NDArray[np.float64], names: Sequence[str], *, rtol: float = 1e-8) -> BaseParameters:
    """Base parameters of a stacked regressor by QR with column pivoting.

    Parameters
    ----------
    W : ndarray, shape (rows, p)
        Stacked regressor (rigid body and armature columns) of the fit data.
    names : sequence of str
        Column names.
    rtol : float
        A column is dependent when its pivot ``|R_kk|`` is below ``rtol * p * |R_00|``.

    Returns
    -------
    BaseParameters
    """
    import scipy.linalg as sl

    scale = np.linalg.norm(W, axis=0)
    keep = scale > 1e-12 * max(float(scale.max()), 1e-300)
    Ws = W[:, keep] / scale[keep]
    _, R, P = sl.qr(Ws, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    nb = int(np.sum(d > rtol * Ws.shape[1] * d[0]))
    cols = np.flatnonzero(keep)
    ind = cols[P[:nb]]
    dep_s = P[nb:]
    # beta (scaled) = pi_ind + R11^-1 R12 pi_dep, back in the original units
    G = sl.solve_triangular(R[:nb, :nb], R[:nb, nb:]) if dep_s.size else np.zeros((nb, 0))
    G = G / scale[ind][:, None] * scale[cols[dep_s]][None, :]
    dep = np.concatenate([cols[dep_s], np.flatnonzero(~keep)]).astype(np.int64)
    G = np.concatenate([G, np.zeros((nb, int((~keep).sum())))], axis=1)
    order = np.argsort(ind)
    bp = BaseParameters(tuple(int(i) for i in ind[order]), tuple(names[int(i)] for i in ind[order]),
                        G[order], tuple(int(i) for i in dep))
    object.__setattr__(bp, "_all_names", tuple(names))
    return bp


@dataclass
class RunRegressors:
    """One run's rigid-body regressor, armature columns and known payload torque (and the
    rigid-body torque of the URDF's nominal inertias with the payload: a load-dependent
    friction's load)."""

    log: RobotLog
    W: NDArray[np.float64]          # (n, nj, 10 nj + nj)
    payload: NDArray[np.float64]    # (n, nj)
    P: NDArray[np.float64] | None = None   # (n, nj, 3): per unit first moment of the payload
    tau_nominal: NDArray[np.float64] | None = None  # (n, nj)

    @classmethod
    def build(cls, arm: Arm, log: RobotLog, *, armature: bool = True) -> RunRegressors:
        """Regressor of ``log`` on ``arm`` (payload from the log's mass and centre)."""
        Y = arm.regressor(log.q, log.v, log.a)
        pl = Y @ arm.payload_params(log.payload_mass, log.payload_com)
        P = Y @ arm.payload_moment_columns() if log.payload_mass > 0 else None
        n, nj = log.q.shape
        A = np.zeros((n, nj, nj))
        if armature:
            A[:, np.arange(nj), np.arange(nj)] = log.a
        return cls(log, np.concatenate([Y, A], axis=2), pl, P, Y @ arm.nominal_params() + pl)


def design_matrix(rr: RunRegressors, base: BaseParameters, friction: Sequence[JointFriction],
                  payloads: Sequence[float] = (), states: Sequence[NDArray[np.float64]] | None = None,
                  loads: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """The IDIM design matrix of one run: base columns, each joint's friction block, then
    the first moment ``m c`` (3 columns) of each identified payload.

    Parameters
    ----------
    rr : RunRegressors
        The run's rigid-body regressor (and payload regressor).
    base : BaseParameters
        Which regressor columns are the base parameters.
    friction : sequence of JointFriction
        One per joint (log order): its block of friction features.
    payloads : sequence of float
        Masses (kg) of the payloads whose first moment is identified; a block is zero on
        runs with another payload.
    states : sequence of ndarray, optional
        Per joint, ``(n, len(presliding))`` pre-sliding states to use (a simulation's);
        default: each joint's states integrated along the run's joint angle from 0.
    loads : ndarray, optional
        ``(n, nj)`` load torques of a load-dependent friction (a simulation's); default: the
        run's nominal rigid-body torque (``rr.tau_nominal``).

    Returns
    -------
    ndarray
        ``(n, nj, n_base + sum n_features + 3 len(payloads))``: sample, joint, column.
    """
    log = rr.log
    n, nj = log.q.shape
    blocks = [rr.W[:, :, list(base.index)]]
    for j, fr in enumerate(friction):
        lt = loads if loads is not None else rr.tau_nominal
        F = fr.features(log.v[:, j], log.q[:, j], None if states is None else states[j],
                        None if lt is None else lt[:, j])
        B = np.zeros((n, nj, F.shape[1]))
        B[:, j, :] = F
        blocks.append(B)
    for m in payloads:
        blocks.append(rr.P if rr.P is not None and log.payload_mass == m else np.zeros((n, nj, 3)))
    return np.concatenate(blocks, axis=2)


def relative_error(tau_hat: NDArray[np.float64], tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per joint ``100 ||tau_hat - tau|| / ||tau||`` (percent).

    Parameters
    ----------
    tau_hat, tau : ndarray
        ``(n, nj)`` predicted and logged torques.

    Returns
    -------
    ndarray
        ``(nj,)`` percentages; NaN for a joint whose logged torque is all zero.
    """
    den = np.linalg.norm(tau, axis=0)
    return np.asarray(100.0 * np.linalg.norm(tau_hat - tau, axis=0) / np.where(den > 0, den, np.nan))


@dataclass
class FrictionFit:
    """One solved IDIM model (a friction kind with its chosen harmonics and ridge).

    Attributes
    ----------
    kind : str
    friction : list of JointFriction
    theta : ndarray
        Base parameters then each joint's friction weights.
    std : ndarray
        Standard deviation of each entry of ``theta``.
    n_harmonics : int or None
    ridge : float
    cv : list of dict
        Candidate, fold scores and mean score of the cross-validation.
    joint_sigma : ndarray
        Residual standard deviation per joint of the first pass (N m), the WLS weights.
    standard : ndarray or None
        With the physically consistent variant: the standard parameters of every link then
        the rotor inertias (``beta`` is their grouping); None otherwise.
    payload_masses : tuple of float
        Payloads (kg) whose first moment ``m c`` (kg m, flange frame, beyond the given centre)
        is identified: the last ``3 len(payload_masses)`` entries of ``theta``.
    presliding : tuple of float
        The chosen pre-sliding distances (rad) of every joint's Dahl elements; empty: none.
    load : bool
        Whether the chosen friction has the load-dependent column.
    """

    kind: str
    friction: list[JointFriction]
    theta: NDArray[np.float64]
    std: NDArray[np.float64]
    n_harmonics: int | None
    ridge: float
    cv: list[dict[str, Any]] = field(default_factory=list)
    joint_sigma: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    standard: NDArray[np.float64] | None = None
    payload_masses: tuple[float, ...] = ()
    presliding: tuple[float, ...] = ()
    load: bool = False

    def payload_moment(self, mass: float) -> NDArray[np.float64] | None:
        """The identified first moment (kg m) of the payload of ``mass`` kg, or None."""
        if mass not in self.payload_masses:
            return None
        k = self.theta.size - 3 * len(self.payload_masses) + 3 * self.payload_masses.index(mass)
        return self.theta[k:k + 3]

    def split(self, n_base: int) -> tuple[NDArray[np.float64], list[NDArray[np.float64]]]:
        """``(beta, [w_j])``."""
        out = []
        k = n_base
        for fr in self.friction:
            out.append(self.theta[k:k + fr.n_features])
            k += fr.n_features
        return self.theta[:n_base], out


@dataclass
class _Grams:
    """Per-joint normal equations ``G_j = X_j^T X_j``, ``b_j = X_j^T y_j``, ``y_j^T y_j``, ``n``."""

    G: NDArray[np.float64]   # (nj, p, p)
    b: NDArray[np.float64]   # (nj, p)
    yy: NDArray[np.float64]  # (nj,)
    n: int

    @classmethod
    def of(cls, X3: NDArray[np.float64], Y2: NDArray[np.float64]) -> _Grams:
        return cls(np.einsum("njp,njq->jpq", X3, X3, optimize=True), np.einsum("njp,nj->jp", X3, Y2),
                   np.einsum("nj,nj->j", Y2, Y2), int(X3.shape[0]))

    def __sub__(self, o: _Grams) -> _Grams:
        return _Grams(self.G - o.G, self.b - o.b, self.yy - o.yy, self.n - o.n)


def _solve_grams(g: _Grams, ridge: float, w: NDArray[np.float64], constraints: Any = None
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Ridge LS with joint weights ``w`` on unit-norm columns: ``theta`` and the covariance factor.

    With ``constraints`` (a :class:`~fsnn_toolbox.model.shape.ShapeConstraints` on ``theta``)
    the same problem is the QP of :func:`~fsnn_toolbox.model.shape.solve_shaped_normal`; the
    covariance factor is then the unconstrained one (a local figure where no row is active)."""
    import scipy.linalg as sl

    G = np.einsum("j,jpq->pq", w, g.G)
    b = np.einsum("j,jp->p", w, g.b)
    sc = np.sqrt(np.clip(np.diag(G), 0, None))
    sc[sc == 0] = 1.0
    A = G / sc[:, None] / sc[None, :]
    if constraints is not None:
        from ..model.shape import ShapeConstraints, solve_shaped_normal

        cs = ShapeConstraints.from_arrays(constraints.G / sc[None, :], constraints.h,
                                          constraints.E / sc[None, :], constraints.e)
        ths, info = solve_shaped_normal(A, b / sc, cs, ridge=ridge)
        if not info.success:
            from ..errors import SimulationError

            raise SimulationError(f"the shape-constrained least squares did not solve ({info.status})")
        A2 = A.copy()
        A2[np.diag_indices_from(A2)] += ridge
        return ths / sc, np.linalg.pinv(A2) / sc[:, None] / sc[None, :]
    A[np.diag_indices_from(A)] += ridge
    try:
        c = sl.cho_factor(A)
        th = sl.cho_solve(c, b / sc)
        inv = sl.cho_solve(c, np.eye(A.shape[0]))
    except (np.linalg.LinAlgError, ValueError):
        th = np.linalg.lstsq(A, b / sc, rcond=None)[0]
        inv = np.linalg.pinv(A)
    return th / sc, inv / sc[:, None] / sc[None, :]


def _residual_ss(g: _Grams, th: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per-joint residual sum of squares from the normal equations."""
    return np.asarray(g.yy - 2.0 * g.b @ th + np.einsum("p,jpq,q->j", th, g.G, th))


def _wls(g: _Grams, ridge: float, constraints: Any = None
         ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Two-pass weighted LS (Gautier): theta, its standard deviations, sigma_j (N m); the
    first (weighting) pass is unconstrained, the second honours ``constraints``."""
    nj = g.b.shape[0]
    th0, _ = _solve_grams(g, ridge, np.ones(nj))
    sig = np.sqrt(np.clip(_residual_ss(g, th0), 0, None) / max(g.n, 1))
    sig = np.where(sig > 0, sig, 1.0)
    w = 1.0 / sig ** 2
    th, inv = _solve_grams(g, ridge, w, constraints)
    s2 = float(np.sum(w * _residual_ss(g, th))) / max(g.n * nj - th.size, 1)
    return th, np.sqrt(np.clip(np.diag(inv), 0, None) * s2), sig


def _stack(runs: Sequence[RunRegressors], base: BaseParameters, friction: Sequence[JointFriction],
           filtered: bool, payloads: Sequence[float] = ()
           ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Design matrix and fit / scoring torques (known payload removed) of all runs, stacked."""
    X = np.concatenate([design_matrix(rr, base, friction, payloads) for rr in runs])
    y = np.concatenate([(rr.log.tau_filtered if filtered else rr.log.tau) - rr.payload for rr in runs])
    y_raw = np.concatenate([rr.log.tau - rr.payload for rr in runs])
    return X, y, y_raw


def _make_friction(kind: str, runs: Sequence[RunRegressors], spec: FrictionSpec, nh: int | None,
                   joint_names: Sequence[str], presliding: Sequence[float] = (),
                   load: bool = False) -> list[JointFriction]:
    """Each joint's friction features; an FSNN basis spans the fit runs' velocities (inputs
    only: every fold of the cross-validation uses the same basis)."""
    nj = runs[0].log.q.shape[1]
    out = []
    for j in range(nj):
        v = np.concatenate([rr.log.v[:, j] for rr in runs])
        out.append(JointFriction.build(kind, v, n_harmonics=nh or 1, jump=spec.jump,
                                       stribeck_velocity=spec.stribeck_velocity,
                                       stick_velocity=spec.stick_velocity,
                                       position_harmonics=spec.position_harmonics if kind == "fsnn" else 0,
                                       name=f"{joint_names[j]}.v", presliding=presliding, load=load))
    return out


def friction_constraints(friction: Sequence[JointFriction], n_base: int, shape: str, n_extra: int = 0) -> Any:
    """The shape constraints of every joint's FSNN friction on the whole ``theta``.

    Each joint's velocity curve (FSNN neurons and the viscous column,
    :meth:`JointFriction.curve_basis`) gets :func:`~fsnn_toolbox.model.shape.shape_constraints`
    of ``shape`` on the basis domain; position terms stay free.

    Parameters
    ----------
    friction : sequence of JointFriction
        One per joint, each with an FSNN basis.
    n_base : int
        Base parameters ahead of the friction blocks in ``theta``.
    shape : str
        A shape spec (:meth:`fsnn_toolbox.model.shape.ShapeSpec.parse`).
    n_extra : int
        Columns after the friction blocks (identified payload moments), left free.

    Returns
    -------
    ShapeConstraints
        ``G theta <= h`` and ``E theta = e`` on the whole ``theta``.
    """
    from ..model.shape import ShapeConstraints, shape_constraints

    n = n_base + sum(fr.n_features for fr in friction) + n_extra
    Gs, hs, Es, es = [], [], [], []
    k = n_base
    for fr in friction:
        cb = fr.curve_basis()
        c = shape_constraints(cb, shape, n_linear=fr.n_features - cb.n_neurons).embed(n, k)
        Gs.append(c.G)
        hs.append(c.h)
        Es.append(c.E)
        es.append(c.e)
        k += fr.n_features
    return ShapeConstraints.from_arrays(np.vstack(Gs), np.concatenate(hs), np.vstack(Es), np.concatenate(es))


def _folds(runs: Sequence[RunRegressors], k: int) -> list[NDArray[np.bool_]]:
    """Fold ``i`` holds out the ``i``-th of ``k`` contiguous blocks of every run (stacked mask)."""
    out = []
    for i in range(k):
        masks = []
        for rr in runs:
            n = rr.log.n_samples
            m = np.zeros(n, dtype=bool)
            m[i * n // k:(i + 1) * n // k] = True
            masks.append(m)
        out.append(np.concatenate(masks))
    return out


def fit_friction_model(kind: str, runs: Sequence[RunRegressors], base: BaseParameters, spec: FrictionSpec,
                       joint_names: Sequence[str], *, filtered: bool = True,
                       payloads: Sequence[float] = ()) -> FrictionFit:
    """Choose harmonics and ridge by blocked CV on ``runs``, then solve on all of them.

    Parameters
    ----------
    kind : {"fsnn", "linear"}
    runs : sequence of RunRegressors
        The fit runs.
    base : BaseParameters
    spec : FrictionSpec
        Candidates (``n_harmonics``, ``presliding``, ``load``, ``ridge``; the linear baseline:
        ridge only), the jump neuron, the stick velocity, folds.
    joint_names : sequence of str
    filtered : bool
        Fit on the low-passed torque (scores are always on the logged torque).
    payloads : sequence of float
        Payload masses whose first moment is identified (see :func:`design_matrix`).

    Returns
    -------
    FrictionFit
    """
    if kind not in ("fsnn", "linear"):
        raise ParameterError(f"friction model must be 'fsnn' or 'linear', got {kind!r}")
    folds = _folds(runs, spec.folds)
    harmonics: tuple[int | None, ...] = spec.n_harmonics if kind == "fsnn" else (None,)
    presl: tuple[tuple[float, ...], ...] = (tuple(sorted(set(spec.presliding), key=lambda c: (len(c), c)))
                                           if kind == "fsnn" else ((),))
    loads: tuple[bool, ...] = tuple(sorted(set(spec.load))) if kind == "fsnn" else (False,)
    many = len(spec.ridge) * len(harmonics) * len(presl) * len(loads) > 1
    table: list[dict[str, Any]] = []
    best: tuple[float, int, int, tuple[float, ...], bool, float] | None = None
    chosen: tuple[int | None, float, list[JointFriction], _Grams, Any, tuple[float, ...], bool] | None = None
    for nh, x0, ld in ((h, x, b) for h in harmonics for x in presl for b in loads):
        fr = _make_friction(kind, runs, spec, nh, joint_names, x0, ld)
        X, y, y_raw = _stack(runs, base, fr, filtered, payloads)
        cons = (friction_constraints(fr, len(base.index), spec.shape, 3 * len(payloads))
                if kind == "fsnn" and spec.shape else None)
        g_all = _Grams.of(X, y)
        holds = [_Grams.of(X[m], y[m]) for m in folds] if many else []
        for rg in spec.ridge:
            scores = []
            for m, gh in zip(folds, holds):
                th, _, _ = _wls(g_all - gh, rg, cons)
                scores.append(float(np.nanmean(relative_error(X[m] @ th, y_raw[m]))))
            score = float(np.mean(scores)) if scores else math.nan
            table.append({"n_harmonics": nh, "presliding": list(x0), "load": ld, "ridge": rg, "folds": scores,
                          "score": score if scores else None})
            key = (score if scores else 0.0, nh or 0, len(x0), x0, ld, -rg)
            if best is None or key < best:
                best, chosen = key, (nh, rg, fr, g_all, cons, x0, ld)
    assert chosen is not None
    nh_b, rg_b, fr_b, g_b, cons_b, x0_b, ld_b = chosen
    th, std, sig = _wls(g_b, rg_b, cons_b)
    return FrictionFit(kind, fr_b, th, std, nh_b, rg_b, table, sig, None, tuple(payloads), x0_b, ld_b)


def data_hash(logs: Sequence[RobotLog]) -> str:
    """sha256 of the fit data (time, position, torque of every run).

    Parameters
    ----------
    logs : sequence of RobotLog

    Returns
    -------
    str
        Hex digest.
    """
    h = hashlib.sha256()
    for lg in logs:
        for a in (lg.t, lg.q, lg.tau):
            h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    return h.hexdigest()


def make_physical(fit: FrictionFit, runs: Sequence[RunRegressors], base: BaseParameters, pi_nominal: NDArray[np.float64],
                  *, filtered: bool = True) -> FrictionFit:
    """The physically consistent variant of a solved fit (same friction features, same joint
    weights): full standard parameters by :func:`fsnn_toolbox.robot.physical.fit_physical`,
    then ``beta`` as their grouping, so prediction is unchanged in form.

    The standard deviations stay those of the unconstrained base-parameter fit.

    Parameters
    ----------
    fit : FrictionFit
        The solved (unconstrained) fit: its friction features and joint weights are kept.
    runs : sequence of RunRegressors
        The fit runs.
    base : BaseParameters
        The base parameters of ``fit``.
    pi_nominal : ndarray
        The URDF's standard parameters (the start, and the prior of the consistent fit).
    filtered : bool
        Fit the low-passed torque (as the unconstrained fit did).

    Returns
    -------
    FrictionFit
        Same kind, features and standard deviations; ``theta`` from the consistent
        standard parameters, which it also holds as ``standard``.

    Raises
    ------
    SimulationError
        The constrained solve did not converge.
    """
    from .physical import fit_physical

    p_full = runs[0].W.shape[2]
    ident = BaseParameters(tuple(range(p_full)), tuple(f"c{i}" for i in range(p_full)), np.zeros((p_full, 0)), ())
    X, y, _ = _stack(runs, ident, fit.friction, filtered, fit.payload_masses)
    g = _Grams.of(X, y)
    w = 1.0 / fit.joint_sigma ** 2
    G = np.einsum("j,jpq->pq", w, g.G)
    b = np.einsum("j,jp->p", w, g.b)
    nj = runs[0].log.q.shape[1]
    th = fit_physical(G, b, pi_nominal, nj)
    std_part = th[:p_full]
    beta = std_part[list(base.index)] + base.grouping @ std_part[list(base.dependent)]
    theta = np.concatenate([beta, th[p_full:]])
    return FrictionFit(fit.kind, fit.friction, theta, fit.std, fit.n_harmonics, fit.ridge, fit.cv, fit.joint_sigma,
                       std_part, fit.payload_masses, fit.presliding, fit.load)
