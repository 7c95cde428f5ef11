"""A numerical Lyapunov certificate: CasADi maximises L' outside the claimed ultimate set.

With ``L = J r^2 / 2 + W~^T F^-1 W~ / 2`` the derivative along the loop (paper eq. 36 with
the weight law's modification) is::

    gradient, dead zone:  L' = -a r^2 + r (eps + d)
    sigma-mod:            L' = -a r^2 + r (eps + d) + sigma W~^T W^
    e-mod:                L' = -a r^2 + r (eps + d) + kappa |r| W~^T W^
    projection:           L' = -a r^2 + r (eps + d) + [active] (W~^T W^)(W^^T phi) r / M^2

with ``a = K_v + B``, ``W^ = W - W~``, ``|eps| <= eps_N``, ``|d| <= b_d``, ``||W|| <= W_B``
and, for projection, ``||W^|| <= M``, ``||phi||^2 <= P`` (the projection term is active
when ``||W^|| = M`` and ``W^^T phi r > 0``).  IPOPT maximises ``L'`` over the part of a box
``|r| <= R``, ``||W~|| <= R_W`` that lies outside the claimed ultimate set
``{|r| <= r_radius, ||W~|| <= w_radius}`` from many seeded starts; the certificate holds when
the maximum is <= 0 (to a tolerance of 1e-6 of ``a r_radius^2``).  ``L'`` is even in
``(r, eps, d, phi)``, so ``r >= 0`` is enough; three dimensions suffice for the weight
vectors (``W``, ``W~`` and ``phi`` span at most three), whatever the number of neurons.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .._repr import short_repr
from ..errors import param_error
from ..sim.laws import law_kind
from ._casadi import casadi, ipopt_options, solve_multistart
from .bounds import UltimateBounds, ultimate_bounds
from .loop import LoopDescription, as_loop

__all__ = ["Certificate", "lyapunov_derivative", "lyapunov_certificate"]

_DIM = 3
#: (law, projection-active) -> casadi nlpsol, built once
_SOLVERS: dict[tuple[str, bool], Any] = {}
# parameter vector layout
_P = ("a", "eps_N", "b_d", "sigma", "kappa", "W_B", "M", "P", "rs", "ws")


def lyapunov_derivative(law: str, r: float, eps: float, d: float, w_tilde: Any, w_ideal: Any, *,
                        a: float, sigma: float = 0.0, kappa: float = 0.0,
                        w_max: float = math.inf, phi: Any = None) -> float:
    """``L'`` at one point, in NumPy (the same formula the certificate maximises).

    Parameters
    ----------
    law : str
        One of :data:`fsnn_toolbox.design.bounds.LAWS`.
    r : float
        Filtered error, rad/s.
    eps, d : float
        Reconstruction error and disturbance, N m.
    w_tilde, w_ideal : array_like
        ``W~`` and ``W`` (N m).
    a : float
        ``K_v + B`` in N m s/rad.
    sigma, kappa, w_max : float
        Law parameters.
    phi : array_like, optional
        Regressor (projection law only).

    Returns
    -------
    float
        ``L'`` in N m rad/s (W).
    """
    kind = law_kind(law, "lyapunov_derivative")
    wt = np.asarray(w_tilde, float)
    w = np.asarray(w_ideal, float)
    wh = w - wt
    val = -a * r * r + r * (eps + d)
    term = kind.lyapunov_term(abs(r), float(wt @ wh), sigma=sigma, kappa=kappa)
    if term is not None:
        val += term
    elif kind.projects and phi is not None:
        ph = np.asarray(phi, float)
        nh = float(wh @ wh)
        if nh >= w_max * w_max * (1 - 1e-12) and float(wh @ ph) * r > 0:
            val += float(wt @ wh) * float(wh @ ph) * r / nh
    return float(val)


def _solver(law: str, active: bool) -> Any:
    key = (law, active)
    if key in _SOLVERS:
        return _SOLVERS[key]
    ca = casadi()
    kind = law_kind(law)
    n = 3 + 2 * _DIM + (_DIM if kind.projects else 0)
    x = ca.SX.sym("x", n)
    p = ca.SX.sym("p", len(_P))
    a, eps_n, b_d, sig, kap, w_b, m, pp, rs, ws = (p[i] for i in range(len(_P)))
    rho, eu, du = x[0], x[1], x[2]
    r = rs * rho
    eps = eps_n * eu
    d = b_d * du
    wt = ws * x[3:3 + _DIM]
    w = ws * x[3 + _DIM:3 + 2 * _DIM]
    wh = w - wt
    ld = -a * r * r + r * (eps + d)
    g = [ca.dot(x[3 + _DIM:3 + 2 * _DIM], x[3 + _DIM:3 + 2 * _DIM]),  # (||W|| / ws)^2
         ca.dot(x[3:3 + _DIM], x[3:3 + _DIM])]                          # (||W~|| / ws)^2
    term = kind.lyapunov_term(r, ca.dot(wt, wh), sigma=sig, kappa=kap)  # r >= 0 here
    if term is not None:
        ld = ld + term
    elif kind.projects:
        phi = x[3 + 2 * _DIM:]
        g.append(ca.dot(wh, wh) / (ws * ws))       # (||W^|| / ws)^2
        g.append(ca.dot(phi, phi))                 # ||phi||^2
        g.append(ca.dot(wh, phi) * rho / ws)       # sign of W^^T phi r
        if active:
            ld = ld + ca.dot(wt, wh) * ca.dot(wh, phi) * r / (m * m)
    scale = a * rs * rs
    nlp = {"x": x, "p": p, "f": -ld / scale, "g": ca.vertcat(*g)}
    name = f"lyapunov_cert_{law}" + ("_active" if active else "")
    solver = ca.nlpsol(name, "ipopt", nlp, ipopt_options())
    _SOLVERS[key] = solver
    return solver


@short_repr("law", "r_radius", "w_radius", "max_derivative", "passed")
@dataclass(frozen=True)
class Certificate:
    """Result of :func:`lyapunov_certificate`.

    Attributes
    ----------
    law : str
        Weight law.
    r_radius, w_radius : float
        The claimed ultimate set (rad/s, N m) that was excluded.
    r_box, w_box : float
        The box searched (rad/s, N m).
    max_derivative : float
        Largest ``L'`` found outside the claimed set, in N m rad/s (W).  Must be <= 0.
    argmax : dict
        Where: ``r`` (rad/s), ``w_tilde_norm`` (N m), ``w_hat_norm`` (N m), ``eps``,
        ``d`` (N m), ``piece`` (``"|r| >= r_radius"`` or ``"||W~|| >= w_radius"``).
    tolerance : float
        ``max_derivative <= tolerance`` passes; ``1e-6 a r_radius^2``.
    passed : bool
    n_solves, n_success : int
        IPOPT runs and how many converged.
    """

    law: str
    r_radius: float
    w_radius: float
    r_box: float
    w_box: float
    max_derivative: float
    argmax: dict[str, Any] = field(default_factory=dict)
    tolerance: float = 0.0
    passed: bool = False
    n_solves: int = 0
    n_success: int = 0

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return asdict(self)


def lyapunov_certificate(
    bounds: UltimateBounds | None = None,
    *,
    loop: LoopDescription | None = None,
    law: str | None = None,
    kv: float | None = None,
    lam: float | None = None,
    eps_bound: float | None = None,
    disturbance_bound: float | None = None,
    damping: float | None = None,
    sigma: float | None = None,
    kappa: float | None = None,
    w_bound: float | None = None,
    w_max: float | None = None,
    phi_norm_sq: float | None = None,
    r_radius: float | None = None,
    w_radius: float | None = None,
    box_factor: float = 10.0,
    n_starts: int = 12,
    seed: int = 0,
) -> Certificate:
    """Maximise ``L'`` over the box minus the claimed ultimate set.

    Parameters
    ----------
    bounds : UltimateBounds, optional
        The claim to certify; built with :func:`ultimate_bounds` from the loop when omitted.
        The loop (or the keywords ``law``, ``kv``, ...) is needed either way for the law's
        parameters; with ``bounds`` given, ``law`` and ``a``, ``b`` come from it.
    loop : LoopDescription, optional
        The loop, instead of the keywords from ``law`` to ``phi_norm_sq``.
    law, kv, lam, eps_bound, disturbance_bound, damping, sigma, kappa, w_bound, w_max
        As in :func:`ultimate_bounds`.
    phi_norm_sq : float, optional
        ``||phi||^2`` (projection law only; the others do not depend on it; default 1).
    r_radius, w_radius : float, optional
        Override the claimed radii (for instance to show that a smaller claim fails).
    box_factor : float
        The box is ``box_factor`` times the claimed radii (and ``W_B``, ``M``).
    n_starts : int
        Seeded random starts per piece, besides the analytic worst-case candidates.
    seed : int
        Seed of the starts.

    Returns
    -------
    Certificate
    """
    owner = "lyapunov_certificate"
    if loop is None and bounds is None and (kv is None or lam is None or eps_bound is None):
        raise param_error(owner, "bounds", "an UltimateBounds or kv, lam and eps_bound", None)
    if loop is None and bounds is not None and law is None:
        law = bounds.law
    loop = as_loop(owner, loop, law=law, kv=kv, lam=lam, eps_bound=eps_bound,
                   disturbance_bound=disturbance_bound, damping=damping, sigma=sigma,
                   kappa=kappa, w_bound=w_bound, w_max=w_max, phi_norm_sq=phi_norm_sq)
    if bounds is None:
        bounds = ultimate_bounds(loop)
    kind = law_kind(bounds.law, owner)
    law = kind.name
    if n_starts < 1:
        raise param_error(owner, "n_starts", "an int >= 1", n_starts)
    a = bounds.effective_gain
    b = bounds.disturbance_total
    b_d = loop.disturbance_bound
    eps_n = loop.eps_bound if loop.eps_bound is not None else max(0.0, b - b_d)
    rr = float(bounds.r_radius if r_radius is None else r_radius)
    wr = float(bounds.w_radius if w_radius is None else w_radius)
    sig = loop.sigma or 0.0
    kap = loop.kappa or 0.0
    w_max = loop.w_max
    wb = float(loop.w_bound if loop.w_bound is not None else (w_max if kind.projects else 0.0)
               or 0.0)
    m = float(w_max) if (kind.projects and w_max is not None) else math.inf
    phi_norm_sq = loop.phi_norm_sq or 1.0
    uses_w = kind.uses_weight_bound
    ws = max(wb, wr if math.isfinite(wr) else 0.0, m if math.isfinite(m) else 0.0, 1e-12)
    rs = rr if rr > 0 else 1.0
    r_box = box_factor * rr
    w_box = box_factor * ws
    pvec = np.array([a, eps_n, b_d, sig, kap, wb, m if math.isfinite(m) else 1.0,
                     float(phi_norm_sq), rs, ws])
    rng = np.random.default_rng(seed)
    nx = 3 + 2 * _DIM + (_DIM if kind.projects else 0)
    inf = np.inf
    best_val, best_arg = -inf, {}
    n_solves = n_ok = 0

    pieces = [("|r| >= r_radius", rr / rs)]
    # projection bounds W~ by invariance of the ball, not through L': only sigma and e-mod
    # claim L' < 0 for large ||W~||
    if kind.bounds_weights and math.isfinite(wr):
        pieces.append(("||W~|| >= w_radius", 0.0))
    actives = [False, True] if kind.projects else [False]
    for piece, r_lo in pieces:
        for active in actives:
            solver = _solver(law, active)
            lbx = np.full(nx, -inf)
            ubx = np.full(nx, inf)
            lbx[0], ubx[0] = r_lo, box_factor
            lbx[1:3], ubx[1:3] = -1.0, 1.0
            wt2_lo = (wr / ws) ** 2 if piece.startswith("||W~||") else 0.0
            lbg = [0.0, wt2_lo]
            ubg = [(wb / ws) ** 2, (w_box / ws) ** 2]
            if kind.projects:
                lbg += [0.0 if not active else (m / ws) ** 2, 0.0, 0.0 if active else -inf]
                ubg += [(m / ws) ** 2, float(phi_norm_sq), inf]
            starts = []
            # analytic candidates: the edge of the claimed set, worst eps and d, W~ along W
            for rho0 in (max(r_lo, 1e-3), 0.5 * (r_lo + box_factor) if r_lo > 0 else 0.5,
                         max(r_lo, 1e-3) * 1.01):
                x0 = np.zeros(nx)
                x0[0], x0[1], x0[2] = rho0, 1.0, 1.0
                wdir = np.zeros(_DIM)
                wdir[0] = 1.0
                x0[3 + _DIM:3 + 2 * _DIM] = (wb / ws) * wdir
                wt_norm = max(math.sqrt(wt2_lo), 0.5 * wb / ws)
                x0[3:3 + _DIM] = wt_norm * wdir
                if kind.projects:
                    x0[3 + 2 * _DIM:] = math.sqrt(phi_norm_sq) * wdir
                starts.append(x0)
            for _ in range(n_starts):
                x0 = np.zeros(nx)
                x0[0] = rng.uniform(r_lo, box_factor) if r_lo > 0 else rng.uniform(0, box_factor)
                x0[1:3] = rng.uniform(-1, 1, 2)
                wv = rng.normal(size=_DIM)
                x0[3 + _DIM:3 + 2 * _DIM] = (wb / ws) * rng.uniform() * wv / np.linalg.norm(wv)
                tv = rng.normal(size=_DIM)
                lo_t = math.sqrt(wt2_lo)
                x0[3:3 + _DIM] = rng.uniform(lo_t, max(lo_t, w_box / ws)) * tv / np.linalg.norm(tv)
                if kind.projects:
                    pv = rng.normal(size=_DIM)
                    x0[3 + 2 * _DIM:] = math.sqrt(phi_norm_sq) * pv / np.linalg.norm(pv)
                starts.append(x0)
            res, ns, nok = solve_multistart(solver, starts, p=pvec, lbx=lbx, ubx=ubx,
                                            lbg=np.array(lbg), ubg=np.array(ubg))
            n_solves += ns
            n_ok += nok
            if res is None:
                continue
            val = -float(res["f"]) * a * rs * rs
            if val > best_val:
                xs = res["x"]
                wt = ws * xs[3:3 + _DIM]
                wi = ws * xs[3 + _DIM:3 + 2 * _DIM]
                best_val = val
                best_arg = {
                    "piece": piece + (" (projection active)" if active else ""),
                    "r": float(rs * xs[0]),
                    "eps": float(eps_n * xs[1]),
                    "d": float(b_d * xs[2]),
                    "w_tilde_norm": float(np.linalg.norm(wt)),
                    "w_hat_norm": float(np.linalg.norm(wi - wt)),
                    "w_ideal_norm": float(np.linalg.norm(wi)),
                }
    tol = 1e-6 * a * rs * rs
    if not uses_w:
        w_box_out = math.nan
    else:
        w_box_out = w_box
    return Certificate(
        law=law, r_radius=rr, w_radius=wr, r_box=r_box, w_box=w_box_out,
        max_derivative=float(best_val), argmax=best_arg, tolerance=tol,
        passed=bool(n_ok > 0 and best_val <= tol), n_solves=n_solves, n_success=n_ok,
    )
