"""Design checks of the drive's cascade controller ``tau = gain kv (kp (q_d - q) - q')``.

With the plant ``J q'' + B q' + F(q') = tau + d`` and ``K = gain kv`` (the velocity loop's
gain in N s/m or N m s/rad) the tracking error ``e = q_d - q`` obeys the linear
second-order loop

    J e'' + (K + B) e' + K kp e = w,      w = J q_d'' + (K + B) q_d' + F(q') - W^T phi - d

driven by the *torque error* ``w``: what the cascade, which has no feed-forward, leaves
uncompensated — the reference's inertial and velocity terms, the friction, and the
disturbance, less what an FSNN on top (``cascade_fsnn``) supplies.  So, unlike the PD +
inverse dynamics loop, the cascade can be under-damped, and its error obeys the rigorous
BIBO bound ``sup |e| <= ||g||_1 sup |w|`` with ``g`` the impulse response from ``w`` to
``e`` (its L1 norm is at least the DC gain ``1 / (K kp)``).  At rest the axis stays stuck
while ``|K kp e| <= F_s``: the stick band ``F_s / (K kp)``.  Sampled with period ``T``
(zero-order hold, as the kernel's sampled mode), the loop is stable when the spectral
radius of its exact discretisation (friction left out) is below 1.

python-control (poles, damping, impulse response) is imported inside the function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .check import Check
from .loop import checked

__all__ = ["CascadeCheck", "check_cascade"]


@dataclass(frozen=True)
class CascadeCheck:
    """The cascade's error loop, its bounds and the named checks.

    Attributes
    ----------
    velocity_gain : float
        ``K = gain kv`` (force or torque per unit velocity).
    poles : list of complex
        Of ``J s^2 + (K + B) s + K kp``, 1/s.
    damping_ratio : float
        ``zeta`` of that polynomial (``>= 1``: no oscillation).
    natural_frequency : float
        ``omega_n = sqrt(K kp / J)``, rad/s.
    l1_gain : float
        ``||g||_1`` from the torque error ``w`` to ``e`` (position unit per force unit).
    dc_gain : float
        ``1 / (K kp)``.
    w_bound : float
        ``sup |w|`` used for ``e_bound``: ``eps_bound + disturbance_bound`` plus, unless
        ``feedforward_learned``, ``J a_max + (K + B) v_max``.
    e_bound : float
        ``l1_gain * w_bound``.
    stick_band : float or None
        ``F_s / (K kp)`` when ``static_friction`` was given.
    sampled_radius : float or None
        Spectral radius of the sampled loop when ``sample_time`` was given.
    checks : list of Check
    units : dict
        ``{"position": ..., "force": ...}`` as given.
    """

    velocity_gain: float
    poles: list[complex]
    damping_ratio: float
    natural_frequency: float
    l1_gain: float
    dc_gain: float
    w_bound: float
    e_bound: float
    stick_band: float | None
    sampled_radius: float | None
    checks: list[Check] = field(default_factory=list)
    units: dict[str, str] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """Every check passed."""
        return all(c.passed for c in self.checks)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (poles as ``[re, im]`` pairs)."""
        return {
            "controller": "cascade", "velocity_gain": self.velocity_gain,
            "poles": [[p.real, p.imag] for p in self.poles], "damping_ratio": self.damping_ratio,
            "natural_frequency": self.natural_frequency, "l1_gain": self.l1_gain,
            "dc_gain": self.dc_gain, "w_bound": self.w_bound, "e_bound": self.e_bound,
            "stick_band": self.stick_band, "sampled_radius": self.sampled_radius,
            "passed": self.passed, "checks": [c.to_dict() for c in self.checks], "units": dict(self.units),
        }

    def summary(self) -> str:
        """Human-readable lines."""
        u = self.units
        pu, fu = u.get("position", "rad"), u.get("force", "N m")
        lines = [
            f"cascade: K = gain kv = {self.velocity_gain:.6g} {fu} s/{pu}, poles "
            + ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in self.poles)
            + f", zeta = {self.damping_ratio:.3g}, omega_n = {self.natural_frequency:.4g} rad/s",
            f"torque error -> e: L1 gain {self.l1_gain:.4g} {pu}/{fu} (DC {self.dc_gain:.4g}); "
            f"sup|w| {self.w_bound:.4g} {fu} -> |e| <= {self.e_bound:.4g} {pu}",
        ]
        if self.stick_band is not None:
            lines.append(f"stick band F_s / (K kp) = {self.stick_band:.4g} {pu}")
        if self.sampled_radius is not None:
            lines.append(f"sampled loop spectral radius {self.sampled_radius:.6g}")
        for c in self.checks:
            lines.append(f"  [{'PASS' if c.passed else 'FAIL'}] {c.name}: {c.detail}")
        return "\n".join(lines)


def _num(name: str, v: Any, *, strict: bool = True, allow_none: bool = False) -> Any:
    return checked("check_cascade", name, v, strict=strict, allow_none=allow_none)


def check_cascade(
    *,
    inertia: float,
    kp: float,
    kv: float,
    gain: float = 1.0,
    damping: float = 0.0,
    eps_bound: float = 0.0,
    disturbance_bound: float = 0.0,
    reference_velocity_max: float = 0.0,
    reference_accel_max: float = 0.0,
    feedforward_learned: bool = False,
    e_max: float | None = None,
    static_friction: float | None = None,
    sample_time: float | None = None,
    units: dict[str, str] | None = None,
) -> CascadeCheck:
    """Design-check a cascade (P position, P velocity, amplifier) on a given mass/inertia.

    Parameters
    ----------
    inertia : float
        ``J`` (kg or kg m^2).
    kp : float
        Position-loop gain, 1/s.
    kv : float
        Velocity-loop gain (drive units per unit velocity).
    gain : float
        Amplifier gain (force or torque per drive unit); ``K = gain kv``.
    damping : float
        ``B`` (a lower bound; 0 is conservative).
    eps_bound : float
        ``sup |F - W^T phi|``: the friction the FSNN leaves (or the friction itself
        without an FSNN), force units.
    disturbance_bound : float
        ``sup |d|``.
    reference_velocity_max, reference_accel_max : float
        ``sup |q_d'|``, ``sup |q_d''|``.
    feedforward_learned : bool
        The FSNN's inputs include the reference, so it also learns the feed-forward
        ``J q_d'' + (K + B) q_d'`` and ``eps_bound`` covers it: those terms are then not
        added to ``sup |w|``.
    e_max : float, optional
        Tracking spec on ``|e|``: checks ``e_bound <= e_max`` (and the stick band).
    static_friction : float, optional
        ``F_s``: the stick band ``F_s / (K kp)`` is reported (and checked with ``e_max``).
    sample_time : float, optional
        Controller period ``T``: checks the sampled loop's spectral radius ``< 1``.
    units : dict, optional
        ``{"position": "m", "force": "N"}`` for the messages (default rotational).

    Returns
    -------
    CascadeCheck
    """
    import control as ct
    from scipy.linalg import expm

    J = _num("inertia", inertia)
    kp_ = _num("kp", kp)
    kv_ = _num("kv", kv)
    g_ = _num("gain", gain)
    B = _num("damping", damping, strict=False)
    assert J is not None and kp_ is not None and kv_ is not None and g_ is not None and B is not None
    eps = _num("eps_bound", eps_bound, strict=False)
    dist = _num("disturbance_bound", disturbance_bound, strict=False)
    vmax = _num("reference_velocity_max", reference_velocity_max, strict=False)
    amax = _num("reference_accel_max", reference_accel_max, strict=False)
    assert eps is not None and dist is not None and vmax is not None and amax is not None
    emax = _num("e_max", e_max, allow_none=True)
    fs = _num("static_friction", static_friction, strict=False, allow_none=True)
    T = _num("sample_time", sample_time, allow_none=True)
    un = {"position": "rad", "force": "N m", **(units or {})}
    pu, fu = un["position"], un["force"]

    K = g_ * kv_
    c1, c0 = K + B, K * kp_
    wn = math.sqrt(c0 / J)
    zeta = c1 / (2.0 * math.sqrt(J * c0))
    sys = ct.tf([1.0], [J, c1, c0])
    poles = [complex(p) for p in np.sort_complex(np.asarray(ct.poles(sys), dtype=complex))]
    # ||g||_1 by integrating |g| over 40 time constants of the slowest pole, fine enough to
    # resolve the fastest one and the oscillation
    slow = min(-p.real for p in poles)
    fast = max(abs(p) for p in poles)
    t_end = 40.0 / slow
    n = int(min(max(20000, 200 * t_end * fast), 2_000_000))
    t = np.linspace(0.0, t_end, n)
    resp = ct.impulse_response(sys, T=t)
    y = np.asarray(resp.outputs, dtype=float).ravel()
    l1 = float(np.trapezoid(np.abs(y), t))
    dc = 1.0 / c0
    l1 = max(l1, dc)  # the integral cannot be below the DC gain (guards the quadrature)
    w_bound = eps + dist + (0.0 if feedforward_learned else J * amax + c1 * vmax)
    e_bound = l1 * w_bound
    checks = [Check("error_loop_stable", all(p.real < 0 for p in poles), max(p.real for p in poles), 0.0, "1/s",
                    f"the poles of J s^2 + (K + B) s + K kp have real parts < 0 (slowest {-slow:.4g} 1/s)")]
    if emax is not None:
        checks.append(Check("tracking_spec", e_bound <= emax, e_bound, emax, pu,
                            f"|e| <= ||g||_1 sup|w| = {e_bound:.4g} {pu} <= e_max {emax:.4g} {pu}"))
    band = None
    if fs is not None:
        band = fs / c0
        if emax is not None:
            checks.append(Check("stick_band", band <= emax, band, emax, pu,
                                f"F_s / (K kp) = {band:.4g} {pu} <= e_max {emax:.4g} {pu}"))
    radius = None
    if T is not None:
        A = np.array([[0.0, 1.0], [0.0, -B / J]])
        Bm = np.array([[0.0], [1.0 / J]])
        M = expm(np.block([[A, Bm], [np.zeros((1, 3))]]) * T)
        Ad, Bd = M[:2, :2], M[:2, 2:]
        Acl = Ad - Bd @ np.array([[K * kp_, K]])
        radius = float(np.max(np.abs(np.linalg.eigvals(Acl))))
        checks.append(Check("sampled_stable", radius < 1.0, radius, 1.0, "",
                            f"spectral radius of the sampled loop (T = {T:g} s, zero-order hold) "
                            f"{radius:.6g} < 1"))
    return CascadeCheck(K, poles, zeta, wn, l1, dc, w_bound, e_bound, band, radius, checks,
                        {"position": pu, "force": fu})
