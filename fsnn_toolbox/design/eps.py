"""The reconstruction-error bound ``eps_N`` and the weight bound ``W_B``.

Three sources, from the weakest assumption to the strongest:

* given directly (``eps_bound``);
* from a fitted model and a log: ``max |y - y^|`` (the empirical bound), a high quantile of
  ``|y - y^|`` and a bootstrap confidence interval of that quantile
  (:func:`eps_from_residuals`, :func:`eps_from_model`);
* from a friction model over a velocity domain: ``sup_v |F(v) - W^T phi(v)|`` by CasADi
  multistart NLP on each side of ``v = 0`` (:func:`eps_sup`).  The jump at 0 is handled
  explicitly: the one-sided limits ``F(0+)``, ``F(0-)`` are evaluated and a continuous
  network cannot do better than half the jump it does not model (the Gibbs floor).

``W_B`` (N m) is the Euclidean norm of the fitted basis weights: the ideal weights are not
known, the fitted ones are the best estimate of them.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .._repr import short_repr
from ..errors import DatasetError, param_error
from ._casadi import casadi, ipopt_options

__all__ = ["EpsBound", "eps_from_residuals", "eps_from_model", "eps_sup", "weight_bound"]


@short_repr("eps_bound", "source", "max_abs", "n_samples")
@dataclass(frozen=True)
class EpsBound:
    """A bound on the reconstruction error and where it came from.

    Attributes
    ----------
    eps_bound : float
        The value used downstream as ``eps_N`` (N m): the given value, ``max |residual|``,
        or the supremum found.
    source : str
        ``"given"``, ``"residuals"`` or ``"sup"``.
    max_abs : float
        ``max |residual|`` (N m) (``"residuals"``) or the supremum (``"sup"``).
    quantile : float
        The ``quantile_level`` quantile of ``|residual|`` (N m); NaN for other sources.
    quantile_level : float
        E.g. 0.99.
    ci_low, ci_high : float
        Percentile-bootstrap confidence interval of that quantile (N m).
    confidence : float
        Level of the interval (e.g. 0.95).
    n_samples : int
        Residuals used (or grid points for ``"sup"``).
    n_boot : int
        Bootstrap resamples.
    w_bound : float
        ``W_B = ||W||`` of the fitted weights (N m); NaN when unknown.
    argmax : float
        Where the supremum is attained (velocity, in the input's unit); NaN otherwise.
    jump : float
        ``F(0+) - F(0-)`` (N m) of the friction model; NaN when not applicable.
    jump_unmodelled : float
        The part of the jump the network does not reproduce (N m).
    gibbs_floor : float
        ``|jump_unmodelled| / 2``: no continuous fit gets a sup error below this.
    sides : dict
        Per side of 0 (``"negative"``, ``"positive"``): the largest error found and where.
    details : dict
        Anything else (the model file, the data file, solver counts).
    """

    eps_bound: float
    source: str
    max_abs: float = math.nan
    quantile: float = math.nan
    quantile_level: float = math.nan
    ci_low: float = math.nan
    ci_high: float = math.nan
    confidence: float = math.nan
    n_samples: int = 0
    n_boot: int = 0
    w_bound: float = math.nan
    argmax: float = math.nan
    jump: float = math.nan
    jump_unmodelled: float = math.nan
    gibbs_floor: float = math.nan
    sides: dict[str, Any] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return asdict(self)


def weight_bound(weights: Any) -> float:
    """``W_B = ||W||_2`` of a weight vector (N m).

    Parameters
    ----------
    weights : array_like
        Fitted weights in N m (finite, non-empty).

    Returns
    -------
    float
    """
    w = np.asarray(weights, dtype=float).ravel()
    if w.size == 0 or not np.all(np.isfinite(w)):
        raise param_error("weight_bound", "weights", "a non-empty finite array", weights)
    return float(np.linalg.norm(w))


def eps_from_residuals(residuals: Any, *, quantile: float = 0.99, n_boot: int = 1000,
                       confidence: float = 0.95, seed: int = 0,
                       w_bound: float = math.nan) -> EpsBound:
    """``eps_N`` from residuals ``y - y^``: the max, a high quantile and its bootstrap CI.

    Parameters
    ----------
    residuals : array_like
        Residuals in N m (finite).
    quantile : float
        Level of the reported quantile of ``|residual|``, in (0, 1).
    n_boot : int
        Bootstrap resamples (percentile interval); 0 skips the interval.
    confidence : float
        Level of the interval, in (0, 1).
    seed : int
        Seed of the resampling.
    w_bound : float
        ``W_B`` to record with the result.

    Returns
    -------
    EpsBound
        ``eps_bound`` is ``max |residual|``: on the data, no smaller value bounds them all.
        The quantile and its interval show how much that depends on a few samples.
    """
    owner = "eps_from_residuals"
    r = np.abs(np.asarray(residuals, dtype=float).ravel())
    if r.size == 0:
        raise param_error(owner, "residuals", "a non-empty array", "an empty array")
    if not np.all(np.isfinite(r)):
        raise param_error(owner, "residuals", "finite values", "NaN or inf")
    if not 0 < quantile < 1:
        raise param_error(owner, "quantile", "a float in (0, 1)", quantile)
    if not 0 < confidence < 1:
        raise param_error(owner, "confidence", "a float in (0, 1)", confidence)
    if int(n_boot) < 0:
        raise param_error(owner, "n_boot", "an int >= 0", n_boot)
    q = float(np.quantile(r, quantile))
    lo = hi = math.nan
    if n_boot > 0:
        rng = np.random.default_rng(seed)
        qs = np.empty(int(n_boot))
        # resample in blocks to bound memory on long logs
        block = max(1, int(2e7 // max(r.size, 1)))
        for s in range(0, int(n_boot), block):
            k = min(block, int(n_boot) - s)
            idx = rng.integers(0, r.size, size=(k, r.size))
            qs[s:s + k] = np.quantile(r[idx], quantile, axis=1)
        alpha = (1 - confidence) / 2
        lo, hi = (float(v) for v in np.quantile(qs, [alpha, 1 - alpha]))
    mx = float(r.max())
    return EpsBound(eps_bound=mx, source="residuals", max_abs=mx, quantile=q,
                    quantile_level=float(quantile), ci_low=lo, ci_high=hi,
                    confidence=float(confidence), n_samples=int(r.size), n_boot=int(n_boot),
                    w_bound=float(w_bound))


def eps_from_model(model: Any, data: str | os.PathLike[str], **kwargs: Any) -> EpsBound:
    """``eps_N`` and ``W_B`` from a model file (or loaded model) and a log with its target.

    Parameters
    ----------
    model : path-like or SavedModel
        From ``fsnn fit`` / :func:`fsnn_toolbox.model.load_model`.
    data : path-like
        A CSV log holding the model's inputs and target (loaded as the training log was).
    **kwargs
        Passed to :func:`eps_from_residuals` (``quantile``, ``n_boot``, ...).

    Returns
    -------
    EpsBound

    Raises
    ------
    DatasetError
        The log lacks the model's target column.
    """
    from ..model import load_model
    from ..model.workflow import predict_log

    saved = model if hasattr(model, "estimator") else load_model(model)
    res = predict_log(saved, data)
    target = saved.target
    if res.metrics is None or target is None or target not in res.frame.columns:
        raise DatasetError(f"{data}: no target column {target!r} to compute residuals against")
    y = np.asarray(res.frame[target], dtype=float)
    yh = np.asarray(res.frame["prediction"], dtype=float)
    est = saved.estimator
    wb = weight_bound(np.asarray(est.weights_)[: est.basis_.n_neurons])
    out = eps_from_residuals(y - yh, w_bound=wb, **kwargs)
    details = {"model": str(getattr(saved, "path", "") or ""), "data": str(data),
               "target": target, "n_neurons": int(est.basis_.n_neurons),
               "phi_norm_sq": float(est.basis_.sup_phi_norm_sq),
               "outside_domain_fraction": float(res.outside_domain_fraction)}
    return EpsBound(**{**asdict(out), "details": details})


def _side_grid(lo: float, hi: float, n: int) -> np.ndarray:
    return np.linspace(lo, hi, n)


def eps_sup(friction: Callable[[np.ndarray], Any], basis: Any, weights: Any, *,
            domain: tuple[float, float] | None = None, n_grid: int = 2001, n_starts: int = 8,
            seed: int = 0) -> EpsBound:
    """``sup_v |F(v) - W^T phi(v)|`` over a velocity domain, by CasADi multistart.

    Parameters
    ----------
    friction : callable
        ``F(v)`` for an array of velocities, returning N m (the sim stage's friction
        models qualify).
    basis : FourierBasis
        A basis with one input (the velocity).
    weights : array_like
        Its weights (N m), length ``basis.n_neurons``.
    domain : (float, float), optional
        Velocity interval; the basis domain by default.
    n_grid : int
        Grid points per side used to place the starts (and as a check of the optimum).
    n_starts : int
        IPOPT starts per side: the best grid points (separated local maxima) and seeded
        random ones.
    seed : int
        Seed of the random starts.

    Returns
    -------
    EpsBound
        ``eps_bound`` is the supremum over both sides and the one-sided limits at 0.
    """
    owner = "eps_sup"
    if getattr(basis, "n_inputs", None) != 1:
        raise param_error(owner, "basis", "a FourierBasis with one input (velocity)", basis)
    w = np.asarray(weights, dtype=float).ravel()
    if w.size != basis.n_neurons or not np.all(np.isfinite(w)):
        raise param_error(owner, "weights", f"{basis.n_neurons} finite values", w.size)
    lo, hi = (float(v) for v in (domain if domain is not None else basis.domain[0]))
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise param_error(owner, "domain", "finite (lo, hi) with hi > lo", domain)
    if n_starts < 1 or n_grid < 3:
        raise param_error(owner, "n_starts/n_grid", "n_starts >= 1 and n_grid >= 3",
                          (n_starts, n_grid))

    buf = np.empty((1, basis.n_neurons))
    xin = np.empty((1, 1))

    def g(v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, float).ravel()
        if v.size > 8:
            return np.asarray(basis.evaluate(v.reshape(-1, 1)) @ w).ravel()
        # one point at a time (the NLP): one row (the basis' serial kernel), one buffer
        out = np.empty(v.size)
        for i, x in enumerate(v):
            xin[0, 0] = x
            out[i] = float(basis.evaluate(xin, out=buf)[0] @ w)
        return out

    def f(v: np.ndarray) -> np.ndarray:
        return np.asarray(friction(np.asarray(v, float)), dtype=float).ravel() * np.ones(
            np.size(v))

    def err(v: np.ndarray) -> np.ndarray:
        return np.abs(f(v) - g(v))

    ca = casadi()

    class _Err(ca.Callback):  # type: ignore[name-defined]
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct("fsnn_reconstruction_error_sq", {"enable_fd": True})

        def get_n_in(self) -> int:
            return 1

        def get_n_out(self) -> int:
            return 1

        def eval(self, arg: Any) -> list[Any]:
            v = float(np.asarray(arg[0]).ravel()[0])
            e = float(f(np.array([v]))[0] - g(np.array([v]))[0])
            return [e * e]

    cb = _Err()
    x = ca.MX.sym("v")
    scale = max(hi - lo, 1e-300)
    solver = ca.nlpsol("fsnn_eps_sup", "ipopt", {"x": x, "f": -cb(x)},
                       ipopt_options(**{"ipopt.hessian_approximation": "limited-memory",
                                        "ipopt.tol": 1e-12, "ipopt.max_iter": 200}))
    delta = 1e-9 * scale
    sides: dict[str, Any] = {}
    rng = np.random.default_rng(seed)
    best_v, best_e = math.nan, -1.0
    n_solves = 0
    intervals = []
    if lo < 0:
        intervals.append(("negative", lo, min(hi, -delta)))
    if hi > 0:
        intervals.append(("positive", max(lo, delta), hi))
    for name, a, b in intervals:
        if b <= a:
            continue
        grid = _side_grid(a, b, n_grid)
        eg = err(grid)
        # local maxima of the grid as starts, best first
        peaks = [i for i in range(len(eg)) if (i == 0 or eg[i] >= eg[i - 1])
                 and (i == len(eg) - 1 or eg[i] >= eg[i + 1])]
        peaks.sort(key=lambda i: -eg[i])
        starts = [float(grid[i]) for i in peaks[:n_starts]]
        starts += list(rng.uniform(a, b, max(0, n_starts - len(starts))))
        side_v, side_e = float(grid[int(np.argmax(eg))]), float(eg.max())
        for v0 in starts:
            sol = solver(x0=v0, lbx=a, ubx=b)
            n_solves += 1
            v = float(np.asarray(sol["x"].full()).ravel()[0])
            e = float(err(np.array([v]))[0])
            if e > side_e:
                side_v, side_e = v, e
        sides[name] = {"max": side_e, "argmax": side_v, "interval": [a, b]}
        if side_e > best_e:
            best_v, best_e = side_v, side_e
    jump = jump_un = floor = math.nan
    if lo < 0 < hi:
        fp, fm = f(np.array([delta]))[0], f(np.array([-delta]))[0]
        gp, gm = g(np.array([delta]))[0], g(np.array([-delta]))[0]
        jump = float(fp - fm)
        jump_un = float((fp - fm) - (gp - gm))
        floor = abs(jump_un) / 2
        for v, e in ((delta, abs(fp - gp)), (-delta, abs(fm - gm))):
            if e > best_e:
                best_v, best_e = v, float(e)
    return EpsBound(
        eps_bound=float(best_e), source="sup", max_abs=float(best_e), n_samples=int(n_grid),
        w_bound=weight_bound(w), argmax=float(best_v), jump=jump, jump_unmodelled=jump_un,
        gibbs_floor=floor, sides=sides,
        details={"domain": [lo, hi], "n_solves": n_solves, "solver": "ipopt (casadi)"},
    )
