"""Lyapunov ultimate bounds of the PD + FSNN loop for each weight law, and the K_v they need.

The filtered error ``r = e' + lam e`` of the plant ``J q'' + B q' + F(q') = tau`` under
``tau = J (q_d'' + lam e') + B (q_d' + lam e) + W^T phi + K_v r`` obeys (paper eq. 32)::

    J r' = -(K_v + B) r + W~^T phi + eps + d,      |eps| <= eps_N,  |d| <= b_d

With ``L = J r^2 / 2 + W~^T F^-1 W~ / 2`` and the weight law ``W^' = F phi r + m`` (``m`` the
robust modification, ``W~ = W - W^``)::

    L' = -(K_v + B) r^2 + r (eps + d) - W~^T F^-1 m

Every radius below is the edge of the set where this ``L'`` can be >= 0, projected on
``|r|`` and ``||W~||`` (Lewis, Jagannathan & Yesildirek 1999; Ioannou & Sun 1996, ch. 8).
``a = K_v + B`` is the effective gain and ``b = eps_N + b_d``.  ``B`` is the plant's
own damping, present in the r-dynamics whatever the controller assumes, so ``B >= 0`` only
helps; pass a lower bound of it (0 is the conservative default).  The derivations are in
``docs/notes_design.md``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .._repr import short_repr
from ..errors import param_error
from ..sim.laws import LAW_NAMES
from .loop import LoopDescription, as_loop, checked

__all__ = ["LAWS", "UltimateBounds", "ultimate_bounds", "kv_min"]

#: weight-law names accepted by the design stage (CLI ``--law``): the sim stage's registry
LAWS = LAW_NAMES


@short_repr("law", "r_radius", "w_radius", "e_bound", "edot_bound", "guarantee")
@dataclass(frozen=True)
class UltimateBounds:
    """Ultimate bounds of one weight law.

    Attributes
    ----------
    law : str
        One of :data:`LAWS`.
    effective_gain : float
        ``a = K_v + B`` in N m s/rad.
    disturbance_total : float
        ``b = eps_N + b_d`` in N m.
    lam : float
        ``lambda`` in 1/s.
    r_radius : float
        ``L' < 0`` whenever ``|r|`` exceeds this (rad/s).  For the gradient law this holds
        only in the mean-square sense unless ``W~`` stays bounded (persistent excitation):
        see ``guarantee``.
    w_radius : float
        ``L' < 0`` whenever ``||W~||`` exceeds this (N m); ``inf`` when the law gives no
        a-priori bound on the weight error (gradient, dead zone).
    e_bound : float
        ``r_radius / lam`` (rad): ``e' + lam e = r`` is a first-order filter of DC gain
        ``1 / lam`` whose impulse response is positive, so this is its exact L-infinity gain.
    edot_bound : float
        ``2 r_radius`` (rad/s): the map ``r -> e' = r - lam e`` has impulse response
        ``delta(t) - lam exp(-lam t)`` of L1 norm 2; a bang-bang ``r`` attains it, so no
        tighter bound follows from ``|r| <= r_radius`` alone.
    dead_zone_width : float
        Width in ``|r|`` (rad/s) the dead-zone law needs: ``b / a``.  Reported for every law
        (it is the gradient-law radius).
    dead_zone_used : float
        The width used by the dead-zone law (given, or the needed one); NaN for other laws.
    lyapunov_peak : float
        ``max L'`` over the set where it can be positive (W, i.e. N m rad/s): how much the
        Lyapunov function can grow inside the ultimate set.
    r_level_set : float
        Rigorous sup bound on ``|r|`` (rad/s) after the trajectory has entered the level set
        of ``L`` that contains the ultimate set, ``sqrt(r_radius^2 + w_radius^2 / (J F))``;
        needs ``inertia`` and ``adaptation_gain``; NaN when not computable or infinite.
    guarantee : str
        ``"mean-square"`` (gradient: ``lim sup (1/T) int r^2 <= (b/a)^2``),
        ``"uniformly ultimately bounded"`` (sigma, e-mod, projection) or
        ``"bounded, r ultimately in the dead zone"`` (dead zone).
    source : str
        Where the formula comes from.
    """

    law: str
    effective_gain: float
    disturbance_total: float
    lam: float
    r_radius: float
    w_radius: float
    e_bound: float
    edot_bound: float
    dead_zone_width: float
    dead_zone_used: float
    lyapunov_peak: float
    r_level_set: float
    guarantee: str
    source: str

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields (infinite values become null in the CLI's JSON)."""
        return asdict(self)


def ultimate_bounds(
    law: str | LoopDescription = "gradient",
    *,
    kv: float | None = None,
    lam: float | None = None,
    eps_bound: float | None = None,
    disturbance_bound: float | None = None,
    damping: float | None = None,
    sigma: float | None = None,
    kappa: float | None = None,
    w_bound: float | None = None,
    w_max: float | None = None,
    dead_zone: float | None = None,
    inertia: float | None = None,
    adaptation_gain: float | None = None,
) -> UltimateBounds:
    """Ultimate bounds on ``r``, ``W~``, ``e`` and ``e'`` for one weight law.

    Parameters
    ----------
    law : {"gradient", "sigma", "emod", "projection", "deadzone"} or LoopDescription
        The whole loop (then no other argument), or the law's name: ``gradient``: ``W^' = F phi r`` (paper eq. 28); ``sigma``: ``- sigma F W^``
        (Ioannou & Kokotovic 1983); ``emod``: ``- kappa F |r| W^`` (Narendra & Annaswamy
        1987); ``projection``: the gradient projected onto ``||W^|| <= w_max``;
        ``deadzone``: no adaptation while ``|r| <= dead_zone``.
    kv : float
        Feedback gain ``K_v`` in N m s/rad, > 0.
    lam : float
        ``lambda`` in 1/s, > 0.
    eps_bound : float
        ``eps_N``, bound on the reconstruction error, N m, >= 0.
    disturbance_bound : float, optional
        ``b_d``, bound on the disturbance torque, N m, >= 0 (default 0).
    damping : float, optional
        Plant damping ``B`` (a lower bound of it), N m s/rad, >= 0 (default 0).
    sigma : float, optional
        sigma-modification gain in 1/s (``sigma`` law), > 0.
    kappa : float, optional
        e-modification gain in s/rad (``emod`` law), > 0.
    w_bound : float, optional
        ``W_B``, bound on the ideal weights' norm ``||W||`` in N m (sigma, e-mod,
        projection).  For projection it defaults to ``w_max``.
    w_max : float, optional
        Projection radius ``M >= W_B`` in N m (``projection`` law).
    dead_zone : float, optional
        Dead-zone width in rad/s (``deadzone`` law); defaults to the needed width ``b / a``.
    inertia : float, optional
        ``J`` in kg m^2, for ``r_level_set``.
    adaptation_gain : float, optional
        Scalar ``F`` in N m (per rad), for ``r_level_set``.

    Returns
    -------
    UltimateBounds

    Examples
    --------
    >>> b = ultimate_bounds(kv=2, lam=15, eps_bound=1)
    >>> round(b.r_radius, 6), round(b.e_bound, 6)
    (0.5, 0.033333)
    """
    owner = "ultimate_bounds"
    loop = as_loop(owner, law if isinstance(law, LoopDescription) else None,
                   law=None if isinstance(law, LoopDescription) else law, kv=kv, lam=lam,
                   eps_bound=eps_bound, disturbance_bound=disturbance_bound, damping=damping,
                   sigma=sigma, kappa=kappa, w_bound=w_bound, w_max=w_max, dead_zone=dead_zone,
                   inertia=inertia, adaptation_gain=adaptation_gain)
    kind = loop.kind
    lam_ = loop.need("lam", owner)
    a = loop.need("kv", owner) + loop.damping
    b = loop.need("eps_bound", owner) + loop.disturbance_bound
    for name in kind.parameters:
        loop.need(name, owner)
    wb = loop.w_bound
    if kind.projects:   # W_B defaults to the projection radius M, and W_B <= M
        m = loop.need("w_max", owner)
        wb = m if wb is None else wb
        if wb > m:
            raise param_error(owner, "w_max", f"a projection radius >= w_bound = {wb!r}", m)
    params = {"sigma": loop.sigma or 0.0, "kappa": loop.kappa or 0.0, "w_bound": wb or 0.0}
    base = b / a
    r_rad = kind.claimed_r_radius(a, b, dead_zone=loop.dead_zone, **params)
    w_rad = kind.w_radius(a, b, w_max=loop.w_max or 0.0, **params)
    level = math.nan
    if loop.inertia is not None and loop.adaptation_gain is not None and math.isfinite(w_rad):
        level = math.sqrt(r_rad * r_rad + w_rad * w_rad / (loop.inertia * loop.adaptation_gain))
    return UltimateBounds(
        law=kind.name,
        effective_gain=a,
        disturbance_total=b,
        lam=lam_,
        r_radius=r_rad,
        w_radius=w_rad,
        e_bound=r_rad / lam_,
        edot_bound=2 * r_rad,
        dead_zone_width=base,
        dead_zone_used=kind.dead_zone_used(base, loop.dead_zone),
        lyapunov_peak=kind.peak(a, b, **params),
        r_level_set=level,
        guarantee=kind.guarantee,
        source=kind.source,
    )


def kv_min(
    e_max: float,
    loop: LoopDescription | None = None,
    *,
    lam: float | None = None,
    eps_bound: float | None = None,
    disturbance_bound: float | None = None,
    damping: float | None = None,
    law: str | None = None,
    sigma: float | None = None,
    kappa: float | None = None,
    w_bound: float | None = None,
) -> float:
    """Smallest ``K_v`` (N m s/rad) whose ultimate bound on ``e`` meets ``e_max``.

    With ``R = lam e_max`` the spec is ``r_radius(K_v + B) <= R``; solved in closed form:

    * gradient, projection, dead zone: ``K_v >= b / R - B``;
    * sigma-mod: ``K_v >= b / R + sigma W_B^2 / (4 R^2) - B``;
    * e-mod: ``K_v >= (b + kappa W_B^2 / 4) / R - B``;

    with ``b = eps_N + b_d``.  Clipped at 0 (when the damping alone meets the spec).

    Parameters
    ----------
    e_max : float
        Tracking spec on ``|e|`` in rad, > 0.
    loop : LoopDescription, optional
        The loop (its ``K_v`` is not used), instead of the keyword arguments.
    lam, eps_bound, disturbance_bound, damping, law, sigma, kappa, w_bound
        As in :func:`ultimate_bounds`.

    Returns
    -------
    float

    Examples
    --------
    >>> round(kv_min(0.01, lam=15, eps_bound=1), 4)
    6.6667
    """
    owner = "kv_min"
    loop = as_loop(owner, loop, lam=lam, eps_bound=eps_bound,
                   disturbance_bound=disturbance_bound, damping=damping, law=law, sigma=sigma,
                   kappa=kappa, w_bound=w_bound)
    kind = loop.kind
    R = checked(owner, "e_max", e_max) * loop.need("lam", owner)
    b = loop.need("eps_bound", owner) + loop.disturbance_bound
    for name in kind.radius_parameters:
        loop.need(name, owner)
    a = kind.gain_for_radius(b, R, sigma=loop.sigma or 0.0, kappa=loop.kappa or 0.0,
                             w_bound=loop.w_bound or 0.0)
    return max(0.0, a - loop.damping)
