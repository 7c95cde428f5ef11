"""``check_gains``: every design check of a PD + FSNN controller in one result, ``GainCheck``.

This is what ``fsnn check-gains`` prints.  It combines the ultimate bounds of the weight
law (:mod:`.bounds`), the CasADi Lyapunov certificate (:mod:`.certificate`), the
python-control error loop (:mod:`.errorloop`) and, with a sample time, the sampled loop
(:mod:`.sampled`), and turns the specs into named pass/fail checks.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._repr import short_repr
from .bounds import UltimateBounds, kv_min, ultimate_bounds
from .certificate import Certificate, lyapunov_certificate
from .eps import EpsBound
from .errorloop import ErrorLoop, error_loop
from .loop import LoopDescription, as_loop, checked
from .sampled import SampledBound, _sampled_bound

__all__ = ["Check", "GainCheck", "check_gains"]


@short_repr("name", "passed", "value", "limit", "unit")
@dataclass(frozen=True)
class Check:
    """One named pass/fail check.

    Attributes
    ----------
    name : str
        ``tracking_spec``, ``lyapunov_certificate``, ``error_loop_stable``,
        ``dead_zone_width``, ``projection_radius``, ``sampled_pd_stable``,
        ``sampled_adaptation``, ``torque_limit`` or ``stick_band``.
    passed : bool
    value : float
        The computed quantity (unit in ``unit``).
    limit : float
        What it is compared against.
    unit : str
    detail : str
        One sentence: what was compared, and the direction (``<=`` or ``>=``).
    """

    name: str
    passed: bool
    value: float
    limit: float
    unit: str = ""
    detail: str = ""

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return {"name": self.name, "passed": self.passed, "value": self.value,
                "limit": self.limit, "unit": self.unit, "detail": self.detail}


@short_repr("law", "kv", "lam", "passed", summary="summary")
@dataclass(frozen=True)
class GainCheck:
    """The result of :func:`check_gains`.

    Attributes
    ----------
    inertia, damping, kv, lam : float
        ``J`` (kg m^2), ``B`` (N m s/rad), ``K_v`` (N m s/rad), ``lambda`` (1/s).
    law : str
        Weight law.
    eps : EpsBound
        The reconstruction-error bound used and its source.
    disturbance_bound : float
        ``b_d`` in N m.
    e_max : float
        Tracking spec in rad (NaN when not given).
    bounds : UltimateBounds
        Radii of the law (``r_bound = bounds.r_radius`` etc.).
    kv_min : float
        Smallest ``K_v`` meeting ``e_max`` (NaN without ``e_max``), N m s/rad.
    e_bound_l1, edot_bound_l1 : float
        ``||h||_1 (eps_N + b_d)`` from the error loop's impulse responses (rad, rad/s): the
        bounds once ``W~^T phi`` has converged; equal to ``e_bound`` for ``e`` (positive
        response) and below ``2 r_bound`` for ``e'``.
    loop : ErrorLoop
        Poles, damping ratios, step info (python-control).
    certificate : Certificate or None
        The CasADi Lyapunov certificate (None when skipped).
    sampled : SampledBound or None
        The sampled loop at ``sample_time`` (None in continuous time).
    torque_peak : float
        Bound on ``|tau|`` in N m (NaN without ``torque_limit``).
    adaptation_gain : float
        ``F`` in N m as given (NaN when not given).
    sample_time : float
        ``T`` in s as given (NaN in continuous time).
    checks : list of Check
    passed : bool
        Every check passed.
    """

    inertia: float
    damping: float
    kv: float
    lam: float
    law: str
    eps: EpsBound
    disturbance_bound: float
    e_max: float
    bounds: UltimateBounds
    kv_min: float
    e_bound_l1: float
    edot_bound_l1: float
    loop: ErrorLoop
    certificate: Certificate | None
    sampled: SampledBound | None
    torque_peak: float
    adaptation_gain: float = math.nan
    sample_time: float = math.nan
    checks: list[Check] = field(default_factory=list)
    passed: bool = False

    @property
    def r_bound(self) -> float:
        """Ultimate bound on ``|r|`` in rad/s."""
        return self.bounds.r_radius

    @property
    def e_bound(self) -> float:
        """Ultimate bound on ``|e|`` in rad."""
        return self.bounds.e_bound

    @property
    def edot_bound(self) -> float:
        """Ultimate bound on ``|e'|`` in rad/s (``2 r_bound``)."""
        return self.bounds.edot_bound

    @property
    def failed(self) -> list[str]:
        """Names of the checks that failed."""
        return [c.name for c in self.checks if not c.passed]

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``fsnn check-gains --json``."""
        loop = self.loop.to_dict()
        cert = self.certificate
        return {
            "passed": self.passed,
            "law": self.law,
            "r_bound": self.r_bound,
            "e_bound": self.e_bound,
            "edot_bound": self.edot_bound,
            "w_tilde_bound": self.bounds.w_radius,
            "kv_min": self.kv_min,
            "e_bound_l1": self.e_bound_l1,
            "edot_bound_l1": self.edot_bound_l1,
            "eps_bound": self.eps.eps_bound,
            "eps_source": self.eps.source,
            "poles": loop["poles"],
            "damping_ratios": loop["damping_ratios"],
            "natural_frequencies": loop["natural_frequencies"],
            "zeta_second_order": loop["zeta_second_order"],
            "critically_damped": loop["critically_damped"],
            "damping_verdict": loop["verdict"],
            "lyapunov_max_derivative": cert.max_derivative if cert else None,
            "lyapunov_argmax": cert.argmax if cert else None,
            "checks": [c.to_dict() for c in self.checks],
            "inputs": {"inertia": self.inertia, "damping": self.damping, "kv": self.kv,
                       "lam": self.lam, "kp": self.kv * self.lam,
                       "disturbance_bound": self.disturbance_bound, "e_max": self.e_max,
                       "adaptation_gain": self.adaptation_gain,
                       "sample_time": self.sample_time},
            "bounds": self.bounds.to_dict(),
            "eps": self.eps.to_dict(),
            "error_loop": loop,
            "certificate": cert.to_dict() if cert else None,
            "sampled": self.sampled.to_dict() if self.sampled else None,
            "torque_peak": self.torque_peak,
        }

    def to_frame(self) -> Any:
        """The checks as a :class:`pandas.DataFrame` (name, passed, value, limit, unit, detail)."""
        import pandas as pd

        return pd.DataFrame([c.to_dict() for c in self.checks],
                            columns=["name", "passed", "value", "limit", "unit", "detail"])

    def summary(self) -> str:
        """Human-readable report (what ``fsnn check-gains`` prints without ``--json``)."""
        b = self.bounds
        lines = [
            f"PD + FSNN design check ({self.law} law): "
            + ("PASSED" if self.passed else f"FAILED ({', '.join(self.failed)})"),
            f"  plant J = {self.inertia:.6g} kg m^2, B = {self.damping:.6g} N m s/rad; gains "
            f"K_v = {self.kv:.6g} N m s/rad, lambda = {self.lam:.6g} 1/s "
            f"(K_p = {self.kv * self.lam:.6g} N m/rad)",
            f"  eps_N = {self.eps.eps_bound:.6g} N m ({self.eps.source})"
            + (f", b_d = {self.disturbance_bound:.6g} N m" if self.disturbance_bound else ""),
            f"  ultimate bounds ({b.guarantee}): |r| <= {b.r_radius:.6g} rad/s, "
            f"|e| <= {b.e_bound:.6g} rad, |e'| <= {b.edot_bound:.6g} rad/s"
            + (f", ||W~|| <= {b.w_radius:.6g} N m" if math.isfinite(b.w_radius) else ""),
            f"  error-loop L1 bounds: |e| <= {self.e_bound_l1:.6g} rad, "
            f"|e'| <= {self.edot_bound_l1:.6g} rad/s",
        ]
        if math.isfinite(self.kv_min):
            lines.append(f"  K_v needed for |e| <= {self.e_max:.6g} rad: {self.kv_min:.6g} N m s/rad")
        lines.append("  poles " + ", ".join(f"{p.real:.6g}" for p in self.loop.poles)
                     + " 1/s; " + self.loop.verdict)
        if self.certificate is not None:
            c = self.certificate
            lines.append(f"  Lyapunov certificate: max L' = {c.max_derivative:.3g} W outside the "
                         f"claimed set ({'<= 0, holds' if c.passed else '> 0, FAILS'}) at "
                         f"r = {c.argmax.get('r', math.nan):.6g} rad/s")
        if self.sampled is not None:
            s = self.sampled
            lines.append(
                f"  sampled at T = {s.sample_time:.6g} s: PD spectral radius "
                f"{s.pd_spectral_radius:.6g}"
                + (f"; F_max = {s.adaptation_gain_max:.6g} N m (eta_max = F_max T = "
                   f"{s.learning_rate_max:.6g}) next to 2/||phi||^2 = {s.delta_rule_bound:.6g}"
                   if s.pd_stable and math.isfinite(s.phi_norm_sq) else
                   ("; the sampled PD loop is unstable: no adaptation gain helps"
                    if not s.pd_stable else "")))
        lines.append("  checks:")
        for ch in self.checks:
            lines.append(f"    [{'pass' if ch.passed else 'FAIL'}] {ch.name}: {ch.value:.6g} "
                         f"{ch.unit} vs {ch.limit:.6g} — {ch.detail}")
        return "\n".join(lines)


def check_gains(
    loop: LoopDescription | None = None,
    *,
    inertia: float | None = None,
    kv: float | None = None,
    lam: float | None = None,
    eps_bound: float | EpsBound | None = None,
    damping: float | None = None,
    disturbance_bound: float | None = None,
    e_max: float | None = None,
    law: str | None = None,
    sigma: float | None = None,
    kappa: float | None = None,
    w_bound: float | None = None,
    w_max: float | None = None,
    dead_zone: float | None = None,
    adaptation_gain: float | None = None,
    sample_time: float | None = None,
    phi_norm_sq: float | None = None,
    torque_limit: float | None = None,
    reference_velocity_max: float = 0.0,
    reference_accel_max: float = 0.0,
    friction_max: float = 0.0,
    initial_filtered_error: float = 0.0,
    static_friction: float | None = None,
    certificate: bool = True,
    seed: int = 0,
) -> GainCheck:
    """Run every design check of a PD + FSNN controller.

    Parameters
    ----------
    loop : LoopDescription, optional
        The loop (plant, gains, law, ``eps_N``, ``b_d``, ``F``, ``T``, ``||phi||^2``),
        instead of the keyword arguments from ``inertia`` to ``phi_norm_sq`` (an
        :class:`EpsBound` may still be given as ``eps_bound``; its ``eps_bound`` must be
        the loop's).
    inertia : float
        ``J`` in kg m^2.
    kv : float
        ``K_v`` in N m s/rad.
    lam : float
        ``lambda`` in 1/s (``K_p = K_v lam``).
    eps_bound : float or EpsBound
        ``eps_N`` in N m, or an :class:`EpsBound` (from :func:`eps_from_model`,
        :func:`eps_sup`), whose ``w_bound`` and ``phi_norm_sq`` are used when not given.
    damping : float, optional
        ``B`` (a lower bound), N m s/rad (default 0).
    disturbance_bound : float, optional
        ``b_d`` in N m (default 0).
    e_max : float, optional
        Tracking spec on ``|e|`` in rad: adds the ``tracking_spec`` check and ``kv_min``.
    law : {"gradient", "sigma", "emod", "projection", "deadzone"}, optional
        Weight law (default gradient).
    sigma, kappa, w_bound, w_max, dead_zone
        The law's parameters (see :func:`ultimate_bounds`).  For projection ``w_max`` is the
        radius ``M``; ``w_bound`` (``W_B``) defaults to it, and a ``W_B > M`` fails the
        ``projection_radius`` check.
    adaptation_gain : float, optional
        ``F`` in N m; with ``sample_time`` adds the ``sampled_adaptation`` check.
    sample_time : float, optional
        ``T`` in s: adds ``sampled_pd_stable``.
    phi_norm_sq : float, optional
        ``||phi||^2`` of the network (for the sampled bound and the projection certificate).
    torque_limit : float, optional
        ``U`` in N m: adds ``torque_limit`` (see :mod:`.gains` for the torque bound).
    reference_velocity_max, reference_accel_max, friction_max, initial_filtered_error : float
        Inputs of the torque bound (rad/s, rad/s^2, N m, rad/s).
    static_friction : float, optional
        ``F_s`` in N m: with ``e_max`` adds ``stick_band`` (``F_s / ((K_v + B) lam) <= e_max``).
    certificate : bool
        Run the CasADi certificate (about 0.1-1 s).
    seed : int
        Seed of the certificate's starts.

    Returns
    -------
    GainCheck

    Examples
    --------
    >>> gc = check_gains(inertia=0.003164, kv=2, lam=15, eps_bound=1, e_max=0.01,
    ...                  certificate=False)
    >>> round(gc.r_bound, 4), round(gc.e_bound, 4), round(gc.kv_min, 2), gc.passed
    (0.5, 0.0333, 6.67, False)
    """
    owner = "check_gains"
    eps = eps_bound if isinstance(eps_bound, EpsBound) else None
    eps_value = eps_bound if eps is None else None
    if eps is not None and loop is None:
        # the bound's own W_B and ||phi||^2 (from a model) stand in for ones not given
        eps_value = eps.eps_bound
        if w_bound is None and math.isfinite(eps.w_bound):
            w_bound = eps.w_bound
        if phi_norm_sq is None and "phi_norm_sq" in eps.details:
            phi_norm_sq = float(eps.details["phi_norm_sq"])
    loop = as_loop(owner, loop, inertia=inertia, kv=kv, lam=lam, eps_bound=eps_value,
                   damping=damping, disturbance_bound=disturbance_bound, law=law, sigma=sigma,
                   kappa=kappa, w_bound=w_bound, w_max=w_max, dead_zone=dead_zone,
                   adaptation_gain=adaptation_gain, sample_time=sample_time,
                   phi_norm_sq=phi_norm_sq or None)
    J, kv_, lam_ = loop.need("inertia", owner), loop.need("kv", owner), loop.need("lam", owner)
    B, bd, eps_n = loop.damping, loop.disturbance_bound, loop.need("eps_bound", owner)
    T, F, P0 = loop.sample_time, loop.adaptation_gain, loop.phi_norm_sq
    if eps is None:
        eps = EpsBound(eps_bound=eps_n, source="given")
    e_max = checked(owner, "e_max", e_max, allow_none=True)
    U = checked(owner, "torque_limit", torque_limit, allow_none=True)
    kind = loop.kind
    checks: list[Check] = []
    law_loop = loop
    if kind.projects:   # W_B defaults to the projection radius M; W_B > M fails a check
        M = loop.need("w_max", owner)
        wb = M if loop.w_bound is None else loop.w_bound
        checks.append(Check("projection_radius", wb <= M, wb, M, "N m",
                            "W_B = ||W|| of the ideal weights <= projection radius M"))
        law_loop = loop.replace(w_bound=min(wb, M))
    bounds = ultimate_bounds(law_loop)
    kvm = math.nan
    if e_max is not None:
        kvm = kv_min(e_max, law_loop)
        checks.append(Check("tracking_spec", bounds.e_bound <= e_max, bounds.e_bound, e_max,
                            "rad", f"ultimate |e| bound r_bound / lambda <= e_max "
                            f"(needs K_v >= {kvm:.6g})"))
    if kind.has_dead_zone:
        checks.append(Check("dead_zone_width", bounds.dead_zone_used >= bounds.dead_zone_width
                            * (1 - 1e-12), bounds.dead_zone_used, bounds.dead_zone_width,
                            "rad/s", "dead-zone width >= (eps_N + b_d) / (K_v + B)"))
    eloop = error_loop(loop)
    checks.append(Check("error_loop_stable", bool(np.max(eloop.poles.real) < 0),
                        float(np.max(eloop.poles.real)), 0.0, "1/s",
                        "slowest pole of the (e, r) loop < 0"))
    cert = None
    if certificate:
        cert = lyapunov_certificate(bounds, loop=law_loop, seed=seed)
        checks.append(Check("lyapunov_certificate", cert.passed, cert.max_derivative,
                            cert.tolerance, "W", "max L' outside the claimed ultimate set "
                            "<= 0 (CasADi multistart)"))
    sampled = None
    if T is not None:
        P = float(P0) if P0 else math.nan
        sampled = _sampled_bound(loop, P if math.isfinite(P) else 1.0)
        if not math.isfinite(P):
            # without ||phi||^2 only the PD part is meaningful
            sampled = dataclasses.replace(sampled, phi_norm_sq=math.nan,
                                          adaptation_gain_max=math.nan,
                                          learning_rate_max=math.nan, delta_rule_bound=math.nan,
                                          ratio_to_delta_rule=math.nan)
        checks.append(Check("sampled_pd_stable", sampled.pd_stable, sampled.pd_spectral_radius,
                            1.0, "", "spectral radius of the sampled PD loop < 1 "
                            f"((K_v + J lambda) T / J = {sampled.pd_condition:.4g})"))
        if F is not None and math.isfinite(P):
            checks.append(Check("sampled_adaptation", F < sampled.adaptation_gain_max, F,
                                sampled.adaptation_gain_max, "N m",
                                "adaptation gain F < F_max of the linearised sampled loop"))
    tau_peak = math.nan
    if U is not None:
        tau_ff = J * float(reference_accel_max) + B * float(reference_velocity_max) + float(
            friction_max)
        tau_peak = tau_ff + (kv_ + B + 2 * J * lam_) * max(bounds.r_radius,
                                                          float(initial_filtered_error))
        checks.append(Check("torque_limit", tau_peak <= U, tau_peak, U, "N m",
                            "J|q_d''| + B|q_d'| + max|F| + (K_v + B + 2 J lambda) max(r_bound, "
                            "|r(0)|) <= U"))
    if static_friction is not None and e_max is not None:
        band = float(static_friction) / ((kv_ + B) * lam_)
        checks.append(Check("stick_band", band <= e_max, band, e_max, "rad",
                            "F_s / ((K_v + B) lambda) <= e_max"))
    passed = all(c.passed for c in checks)
    return GainCheck(
        inertia=J, damping=B, kv=kv_, lam=lam_, law=kind.name, eps=eps, disturbance_bound=bd,
        e_max=e_max if e_max is not None else math.nan, bounds=bounds, kv_min=kvm,
        e_bound_l1=eloop.l1_closed_form["e"] * (eps_n + bd),
        edot_bound_l1=eloop.l1_closed_form["edot"] * (eps_n + bd),
        loop=eloop, certificate=cert, sampled=sampled, torque_peak=tau_peak,
        adaptation_gain=F if F is not None else math.nan,
        sample_time=T if T is not None else math.nan, checks=checks, passed=passed,
    )
