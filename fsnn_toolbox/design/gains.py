"""Gain design: ``K_v``, ``lam`` and the adaptation gain ``F`` by CasADi under all constraints.

Decision variables ``(log K_v, log lam, log F)``.  Constraints (each optional but the first):

* tracking spec: ``r_radius(K_v + B) / lam <= e_max`` (the law's radius, :mod:`.bounds`);
* torque limit: ``tau_ff + (K_v + B + 2 J lam) max(r_radius, r_0) <= U`` where
  ``tau_ff = J max|q_d''| + B max|q_d'| + max|F|`` is the feed-forward and compensation
  torque and ``(K_v + B + 2 J lam) r`` bounds ``|J lam e' + B lam e + K_v r|`` when
  ``|e| <= r / lam`` and ``|e'| <= 2 r``;
* stick band: ``F_s / ((K_v + B) lam) <= band`` (the position error the PD torque needs to
  break away from static friction ``F_s`` before the network has learnt it);
* sampled PD loop at period ``T``: Jury conditions on the 2 x 2 loop scaled by
  ``rho_pd`` (spectral radius <= ``rho_pd``);
* sampled adaptation: Jury conditions on the 3 x 3 loop of :mod:`.sampled` at
  ``F / adaptation_fraction``, so that ``F`` is at most that fraction of the stability limit;
* box bounds on ``K_v``, ``lam`` and ``F``.

The objective is lexicographic: first the smallest ``K_v`` (least noise amplification and
transient torque), then, with ``K_v`` held, the largest ``F`` (fastest learning).  The result
says which constraints are active (normalised slack <= 1e-6).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .._repr import short_repr
from ..errors import param_error
from ..model.lr import DEFAULT_LEARNING_RATE_FRACTION
from ._casadi import casadi, ipopt_options
from .bounds import ultimate_bounds
from .loop import LoopDescription, as_loop, checked
from .sampled import _plant_zoh, _sampled_bound

__all__ = ["GainDesign", "design_gains"]


@short_repr("feasible", "status", "kv", "lam", "adaptation_gain")
@dataclass(frozen=True)
class GainDesign:
    """Result of :func:`design_gains`.

    Attributes
    ----------
    feasible : bool
        Whether IPOPT found gains meeting every constraint.
    status : str
        IPOPT's return status of the last solve.
    kv : float
        ``K_v`` in N m s/rad.
    lam : float
        ``lambda`` in 1/s.
    kp : float
        ``K_p = K_v lam`` in N m/rad.
    adaptation_gain : float
        ``F`` in N m (NaN when no sample time is given: continuous adaptation has no
        stability limit on ``F``).
    learning_rate : float
        ``eta = F T`` in N m s (NaN without ``T``).
    adaptation_gain_max : float
        Stability limit of ``F`` at the designed ``K_v``, ``lam`` (from
        :func:`sampled_adaptation_bound`).
    active : list of str
        Names of the active constraints and bounds.
    constraints : list of dict
        ``name``, ``value``, ``limit``, ``slack`` (normalised, >= 0 when met), ``active``.
    """

    feasible: bool
    status: str
    kv: float
    lam: float
    kp: float
    adaptation_gain: float
    learning_rate: float
    adaptation_gain_max: float
    active: list[str] = field(default_factory=list)
    constraints: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return asdict(self)


def _jury3(ca: Any, A: Any, rho: float) -> list[Any]:
    """Jury conditions (each must be > 0) for the 3x3 ``A`` to have spectral radius < rho."""
    A = A / rho
    tr = A[0, 0] + A[1, 1] + A[2, 2]
    m2 = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0] + A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]
          + A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
    det = ca.det(A)
    a2, a1, a0 = -tr, m2, -det
    p1 = 1 + a2 + a1 + a0
    pm1 = -1 + a2 - a1 + a0
    return [p1, -pm1, 1 - a0, 1 + a0, 1 - a0 * a0 - (a0 * a2 - a1), 1 - a0 * a0 + (a0 * a2 - a1)]


def _jury2(ca: Any, A: Any, rho: float) -> list[Any]:
    A = A / rho
    tr = A[0, 0] + A[1, 1]
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    return [1 - tr + det, 1 + tr + det, 1 - det]


def design_gains(
    loop: LoopDescription | None = None,
    *,
    inertia: float | None = None,
    eps_bound: float | None = None,
    e_max: float,
    damping: float | None = None,
    disturbance_bound: float | None = None,
    law: str | None = None,
    sigma: float | None = None,
    kappa: float | None = None,
    w_bound: float | None = None,
    w_max: float | None = None,
    torque_limit: float | None = None,
    reference_velocity_max: float = 0.0,
    reference_accel_max: float = 0.0,
    friction_max: float = 0.0,
    initial_filtered_error: float = 0.0,
    static_friction: float | None = None,
    stick_band: float | None = None,
    sample_time: float | None = None,
    phi_norm_sq: float | None = None,
    adaptation_fraction: float = DEFAULT_LEARNING_RATE_FRACTION,
    rho_pd: float = 0.999,
    kv_bounds: tuple[float, float] = (1e-4, 1e4),
    lam_bounds: tuple[float, float] = (1e-2, 1e3),
    adaptation_gain_bounds: tuple[float, float] = (1e-8, 1e8),
) -> GainDesign:
    """Pick ``K_v``, ``lam`` and ``F`` meeting every constraint (see the module docstring).

    Parameters
    ----------
    loop : LoopDescription, optional
        The loop (plant, law, ``eps_N``, ``b_d``, ``T``, ``||phi||^2``; its gains are not
        used), instead of the keyword arguments ``inertia`` to ``w_max``, ``sample_time``
        and ``phi_norm_sq``.
    inertia : float
        ``J`` in kg m^2.
    eps_bound, disturbance_bound : float
        ``eps_N`` and ``b_d`` in N m (``b_d`` default 0).
    e_max : float
        Tracking spec on ``|e|`` in rad.
    damping : float
        ``B`` (a lower bound), N m s/rad.
    law, sigma, kappa, w_bound, w_max
        Weight law and its parameters, as in :func:`ultimate_bounds`.
    torque_limit : float, optional
        ``U`` in N m.
    reference_velocity_max, reference_accel_max : float
        ``max |q_d'|`` (rad/s) and ``max |q_d''|`` (rad/s^2) for the torque bound.
    friction_max : float
        ``max |F(v)|`` (N m) compensated by the network, for the torque bound.
    initial_filtered_error : float
        ``|r(0)|`` in rad/s, for the torque bound of the transient.
    static_friction : float, optional
        ``F_s`` in N m for the stick-band constraint.
    stick_band : float, optional
        Allowed stick band in rad (default ``e_max``).
    sample_time : float, optional
        ``T`` in s; enables the sampled-loop constraints and the design of ``F``.
    phi_norm_sq : float, optional
        ``||phi||^2`` of the network (needed with ``sample_time``).
    adaptation_fraction : float
        ``F`` is kept at most this fraction of its stability limit (0.25, as the paper's
        learning rate at 25 % of the maximum).
    rho_pd : float
        Largest spectral radius allowed for the sampled PD loop.
    kv_bounds, lam_bounds, adaptation_gain_bounds : (float, float)
        Box bounds (N m s/rad, 1/s, N m).

    Returns
    -------
    GainDesign
    """
    owner = "design_gains"
    loop = as_loop(owner, loop, inertia=inertia, eps_bound=eps_bound, damping=damping,
                   disturbance_bound=disturbance_bound, law=law, sigma=sigma, kappa=kappa,
                   w_bound=w_bound, w_max=w_max, sample_time=sample_time,
                   phi_norm_sq=phi_norm_sq)
    J, B = loop.need("inertia", owner), loop.damping
    e_max = checked(owner, "e_max", e_max)
    if loop.sample_time is not None and loop.phi_norm_sq is None:
        raise param_error(owner, "phi_norm_sq", "a float > 0 when sample_time is given", None)
    if not 0 < adaptation_fraction <= 1:
        raise param_error(owner, "adaptation_fraction", "a float in (0, 1]", adaptation_fraction)
    # the law's own parameters are checked as the bounds check them (at unit gains)
    ultimate_bounds(loop.replace(kv=1.0, lam=1.0, owner=owner))
    kind = loop.kind
    sample_time, phi_norm_sq = loop.sample_time, loop.phi_norm_sq
    ca = casadi()
    b = loop.need("eps_bound", owner) + loop.disturbance_bound
    x = ca.SX.sym("x", 3)
    kv, lam, F = ca.exp(x[0]), ca.exp(x[1]), ca.exp(x[2])
    a = kv + B
    r_rad = kind.r_radius(a, b, sigma=loop.sigma or 0.0, kappa=loop.kappa or 0.0,
                          w_bound=loop.w_bound or 0.0, sqrt=ca.sqrt)
    names: list[str] = []
    gexpr: list[Any] = []     # each g >= 0 when met, normalised
    values: list[tuple[Any, float]] = []  # (value expr, limit) for the report

    def add(name: str, value: Any, limit: float) -> None:
        names.append(name)
        gexpr.append((limit - value) / max(abs(limit), 1e-300))
        values.append((value, limit))

    add("tracking_spec", r_rad / lam, float(e_max))
    if torque_limit is not None:
        tau_ff = J * reference_accel_max + B * reference_velocity_max + friction_max
        c = a + 2 * J * lam
        add("torque_limit", tau_ff + c * r_rad, float(torque_limit))
        if initial_filtered_error > 0:
            add("torque_limit_transient", tau_ff + c * float(initial_filtered_error),
                float(torque_limit))
    if static_friction is not None:
        band = float(e_max if stick_band is None else stick_band)
        add("stick_band", float(static_friction) / (a * lam), band)
    jury_names: list[str] = []
    jury: list[Any] = []
    if sample_time is not None:
        T = float(sample_time)
        P = float(phi_norm_sq)  # type: ignore[arg-type]
        Ad, Bd = _plant_zoh(J, B, T)
        K = ca.horzcat(a * lam, kv + J * lam)
        A2 = ca.DM(Ad) + ca.mtimes(ca.DM(Bd), K)
        for i, gj in enumerate(_jury2(ca, A2, rho_pd)):
            jury_names.append(f"sampled_pd_jury_{i + 1}")
            jury.append(gj)
        eta = F / adaptation_fraction * T
        A3 = ca.vertcat(ca.horzcat(A2, ca.DM(Bd)), ca.horzcat(eta * P * lam, eta * P, 1))
        for i, gj in enumerate(_jury3(ca, A3, 1.0)):
            jury_names.append(f"sampled_adaptation_jury_{i + 1}")
            jury.append(gj)
    g_all = ca.vertcat(*(gexpr + jury))
    n_g = len(gexpr) + len(jury)
    lbg = np.concatenate([np.zeros(len(gexpr)), np.full(len(jury), 1e-9)])
    ubg = np.full(n_g, np.inf)
    lbx = np.log([kv_bounds[0], lam_bounds[0], adaptation_gain_bounds[0]])
    ubx = np.log([kv_bounds[1], lam_bounds[1], adaptation_gain_bounds[1]])
    opts = ipopt_options()
    s1 = ca.nlpsol("fsnn_gain_design_kv", "ipopt", {"x": x, "f": x[0], "g": g_all}, opts)
    # stage 2: hold K_v (<= its optimum) and maximise F
    kv_cap = ca.SX.sym("kv_cap")
    s2 = ca.nlpsol("fsnn_gain_design_f", "ipopt",
                   {"x": x, "p": kv_cap, "f": -x[2], "g": ca.vertcat(g_all, kv_cap - x[0])},
                   opts)
    report = ca.Function("fsnn_gain_design_report", [x],
                         [ca.vertcat(*[v for v, _ in values])] if values else [ca.DM.zeros(0)])
    best: dict[str, Any] | None = None
    status = ""
    lam_starts = np.geomspace(max(lam_bounds[0], 1e-2), lam_bounds[1], 7)
    for lam0 in lam_starts:
        kv0 = min(max(b / (lam0 * e_max) - B, kv_bounds[0] * 2), kv_bounds[1] / 2)
        f0 = math.sqrt(adaptation_gain_bounds[0] * adaptation_gain_bounds[1]) if sample_time \
            is None else max(adaptation_gain_bounds[0] * 10, 1e-6 * (kv0 + B) / (
                float(phi_norm_sq) * float(sample_time)))  # type: ignore[arg-type]
        x0 = np.log([kv0, lam0, f0])
        sol = s1(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        status = s1.stats()["return_status"]
        if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            continue
        f = float(sol["f"].full().ravel()[0])
        if best is None or f < best["f"] - 1e-12:
            best = {"f": f, "x": np.asarray(sol["x"].full()).ravel()}
    if best is None:
        return GainDesign(False, status, math.nan, math.nan, math.nan, math.nan, math.nan,
                          math.nan, [], [{"name": n, "value": math.nan, "limit": lim,
                                          "slack": math.nan, "active": False}
                                         for n, (_, lim) in zip(names, values)])
    xs = best["x"]
    if sample_time is not None:
        sol = s2(x0=xs, p=xs[0] + 1e-9, lbx=lbx, ubx=ubx,
                 lbg=np.concatenate([lbg, [0.0]]), ubg=np.concatenate([ubg, [np.inf]]))
        st2 = s2.stats()["return_status"]
        if st2 in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            xs = np.asarray(sol["x"].full()).ravel()
            status = st2
    kv_v, lam_v, f_v = (float(v) for v in np.exp(xs))
    vals = np.asarray(report(xs).full()).ravel() if values else np.zeros(0)
    gvals = np.asarray(ca.Function("fsnn_gain_design_g", [x], [g_all])(xs).full()).ravel()
    tol = 1e-6
    rows: list[dict[str, Any]] = []
    active: list[str] = []
    for i, (n, (_, lim)) in enumerate(zip(names, values)):
        act = bool(abs(gvals[i]) <= tol)
        rows.append({"name": n, "value": float(vals[i]), "limit": lim,
                     "slack": float(gvals[i]), "active": act})
        if act:
            active.append(n)
    for j, n in enumerate(jury_names):
        gv = float(gvals[len(names) + j])
        act = bool(gv <= 1e-6)
        rows.append({"name": n, "value": gv, "limit": 0.0, "slack": gv, "active": act})
        if act:
            active.append(n.rsplit("_jury", 1)[0])
    for n, v, lo, hi in (("kv", xs[0], lbx[0], ubx[0]), ("lam", xs[1], lbx[1], ubx[1]),
                         ("adaptation_gain", xs[2], lbx[2], ubx[2])):
        if n == "adaptation_gain" and sample_time is None:
            continue
        if abs(v - lo) <= 1e-6:
            active.append(f"{n}_min")
        if abs(v - hi) <= 1e-6:
            active.append(f"{n}_max")
    active = list(dict.fromkeys(active))
    feasible = bool(np.all(gvals[: len(names)] >= -1e-7) and np.all(gvals[len(names):] > 0))
    if sample_time is not None:
        sb = _sampled_bound(loop.replace(kv=kv_v, lam=lam_v), float(phi_norm_sq))  # type: ignore[arg-type]
        f_max = sb.adaptation_gain_max
        f_out, eta = f_v, f_v * float(sample_time)
    else:
        f_max = f_out = eta = math.nan
    return GainDesign(feasible=feasible, status=status, kv=kv_v, lam=lam_v, kp=kv_v * lam_v,
                      adaptation_gain=f_out, learning_rate=eta, adaptation_gain_max=f_max,
                      active=active, constraints=rows)
