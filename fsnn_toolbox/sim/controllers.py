"""Controllers of the wheel: PD on the filtered error, partial inverse dynamics, PD + FSNN,
a regressor adaptive controller, exact friction compensation, open loop and a spring.

With ``e = q_d - q``, ``r = e' + lam e``:

* ``pd``: ``tau = K_v r``;
* ``inverse_dynamics``: ``tau = J_hat (q_d'' + lam e') + B_hat (q_d' + lam e) + K_v r``;
* ``pd_fsnn``: the same plus ``W^T phi(x)`` with ``W' = F phi(x) r`` (eq. 28, robust
  modifications in :class:`~fsnn_toolbox.sim.laws.WeightLaw`);
* ``regressor``: ``tau = Y theta + K_v r``, ``theta' = Gamma Y^T r``,
  ``Y = [q_d'' + lam e', q_d' + lam e, sign(q_d')]``, ``theta = [J, B, Fc]`` (Slotine-Li);
* ``exact``: the true ``J, B`` and the true friction at the measured velocity;
* ``open_loop``: ``tau = 0`` (drive the wheel with the disturbance);
* ``spring``: ``tau = kp e + kd e'`` (a spring-damper to the reference);
* ``cascade``: the drive's own loop, ``tau = gain kv (kp e - q')`` — a P position loop
  (``kp``, 1/s) around a P velocity loop (``kv``, e.g. V/(m/s)) and an amplifier
  (``gain``, e.g. N/V), the structure of the EMPS drive; no feed-forward;
* ``cascade_fsnn``: the same plus ``W^T phi(x)``, the weights adapted by the same laws
  as ``pd_fsnn`` on ``r = e' + kp e`` (the velocity loop's error with the reference
  velocity fed forward);
* ``pid``: ``tau = kp e + kd e' + ki xi``, ``xi = int e dt`` (the integrator state, logged
  as the column ``integral``).

A ``cascade`` or ``cascade_fsnn`` with ``ki > 0`` has a PI velocity loop:
``tau = gain (kv ev + ki int ev dt)``, ``ev = kp e - q'`` (the integral of ``ev`` logged as
``integral``); without ``ki`` (or ``ki = 0``) it is the P velocity loop above, bit for bit.

Anti-windup (integral controllers): ``integral_limit`` (N m) clamps the integral term,
``|ki xi| <= integral_limit`` (``gain ki xi`` for the cascade); ``conditional_integration``
holds the integrator while the torque is at ``plant.torque_limit`` and the integrator's
input would drive it further.  Both can be combined; neither is on by default.

An FSNN controller can start from a fitted model file (``initial_model``: its basis and
weights) and can run ``frozen`` (adaptation off: a fixed feed-forward).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError, param_error
from ..model.basis import DEFAULT_PERIOD_FRACTION, FourierBasis

__all__ = ["Controller", "ControllerKind", "CONTROLLER_KINDS", "CONTROLLER_KIND_SPECS", "FSNN_INPUTS",
           "FSNN_KINDS", "INTEGRAL_KINDS", "register_controller"]


@dataclass(frozen=True)
class ControllerKind:
    """A registered controller kind: its kernel code and the facts the simulator, the
    r-loop figures, the exporter and the report ask about it (one place, not name lists).

    Attributes
    ----------
    name : str
        As in scenario files (``controller.kind``).
    code : int
        The kernel's ``ckind`` (:data:`fsnn_toolbox.sim.layout.CK_NAMES` names them).
    fsnn : bool
        Has an FSNN (``W^T phi(x)``, adapted unless frozen).
    regressor : bool
        Adapts the parameter vector ``theta`` of a regressor (``Gamma`` gains).
    integral : {"never", "always", "ki"}
        Integral action: never, always (``pid``), or with ``ki > 0`` (the cascades).
    r_loop : bool
        ``tau = ... + K_v r`` with the partial inverse dynamics' mismatch defined
        (:func:`fsnn_toolbox.sim.rloop.model_mismatch`).
    exportable : bool
        :func:`fsnn_toolbox.export.export_controller_c` writes its law as C.
    velocity_gain : callable
        ``(controller, J) -> k``: the a-priori velocity-feedback gain inside ``tau``
        (N m s/rad; the ``k`` of the exact plant step, the sub-step counts and the sampled
        loop factor).  The kernel's ``control_law`` returns the same ``k`` at each instant
        (for ``regressor`` from the current ``theta_J``; the a-priori value takes the larger
        of ``theta0[0]`` and ``J``, where the estimate converges to).
    stiffness : callable
        ``controller -> K``: the position stiffness of the linearised loop (N m/rad).
    """

    name: str
    code: int
    velocity_gain: Callable[[Controller, float], float]
    stiffness: Callable[[Controller], float]
    fsnn: bool = False
    regressor: bool = False
    integral: str = "never"
    r_loop: bool = False
    exportable: bool = False

    @property
    def adapts(self) -> bool:
        """The kind adapts weights or parameters online (FSNN or regressor; a controller of
        it may still be frozen: :attr:`Controller.is_adaptive`)."""
        return self.fsnn or self.regressor


#: controller kind name -> its :class:`ControllerKind`
CONTROLLER_KIND_SPECS: dict[str, ControllerKind] = {}
#: controller kind -> kernel code
CONTROLLER_KINDS: dict[str, int] = {}


def register_controller(kind: ControllerKind) -> ControllerKind:
    """Register a controller kind (its code must be one the kernel's ``control_law``
    implements: :data:`fsnn_toolbox.sim.layout.CK_NAMES`).

    Parameters
    ----------
    kind : ControllerKind

    Returns
    -------
    ControllerKind
    """
    if kind.name in CONTROLLER_KIND_SPECS or kind.code in CONTROLLER_KINDS.values():
        raise TypeError(f"controller kind {kind.name!r} (code {kind.code}) is taken")
    if kind.integral not in ("never", "always", "ki"):
        raise TypeError(f"controller kind {kind.name!r}: integral must be never, always or ki")
    CONTROLLER_KIND_SPECS[kind.name] = kind
    CONTROLLER_KINDS[kind.name] = kind.code
    return kind


def _kv(c: Controller, J: float) -> float:
    return c.kv


def _id_gain(c: Controller, J: float) -> float:
    jh = J if c.inertia_estimate is None else c.inertia_estimate
    return c.kv + jh * c.lam


def _kv_lam(c: Controller) -> float:
    return c.kv * c.lam


for _k in (
    # open loop: tau = 0; the a-priori gain keeps kv (a conservative sub-step count; the
    # kernel's k is 0)
    ControllerKind("open_loop", 0, _kv, lambda c: 0.0),
    ControllerKind("pd", 1, _kv, _kv_lam, r_loop=True, exportable=True),
    ControllerKind("inverse_dynamics", 2, _id_gain, _kv_lam, r_loop=True, exportable=True),
    ControllerKind("pd_fsnn", 3, _id_gain, _kv_lam, fsnn=True, r_loop=True, exportable=True),
    ControllerKind("regressor", 4, lambda c, J: c.kv + max(c.theta0[0], J) * c.lam, _kv_lam,
                   regressor=True),
    ControllerKind("exact", 5, lambda c, J: c.kv + J * c.lam, _kv_lam, r_loop=True),
    ControllerKind("spring", 6, lambda c, J: c.kd, lambda c: c.kp),
    ControllerKind("cascade", 7, lambda c, J: c.gain * c.kv, lambda c: c.gain * c.kv * c.kp,
                   integral="ki"),
    ControllerKind("cascade_fsnn", 8, lambda c, J: c.gain * c.kv, lambda c: c.gain * c.kv * c.kp,
                   fsnn=True, integral="ki"),
    ControllerKind("pid", 9, lambda c, J: c.kd, lambda c: c.kp, integral="always"),
):
    register_controller(_k)

#: controller kinds that can have integral action (``pid`` always; the cascades with ``ki``)
INTEGRAL_KINDS = (tuple(n for n, k in CONTROLLER_KIND_SPECS.items() if k.integral == "always")
                  + tuple(n for n, k in CONTROLLER_KIND_SPECS.items() if k.integral == "ki"))
#: controller kinds with an FSNN
FSNN_KINDS = tuple(n for n, k in CONTROLLER_KIND_SPECS.items() if k.fsnn)
#: FSNN input signal -> kernel code
FSNN_INPUTS: dict[str, int] = {
    "q": 0, "q_dot": 1, "q_d": 2, "q_d_dot": 3, "q_d_ddot": 4, "e": 5, "e_dot": 6, "r": 7,
}


@dataclass(frozen=True)
class Controller:
    """A controller specification.

    Parameters
    ----------
    kind : str
        One of :data:`CONTROLLER_KINDS`.
    kv : float
        ``K_v``, N m s/rad (the paper: 2); for ``cascade``, the velocity loop's gain
        (drive units, e.g. V/(m/s)).
    lam : float
        ``lambda``, 1/s (the paper: ``K_p / K_v = 15``); unused by ``cascade``, whose
        ``r`` uses ``kp``.
    inertia_estimate, damping_estimate : float, optional
        ``J_hat`` (kg m^2), ``B_hat`` (N m s/rad) of the partial inverse dynamics;
        ``None``: the plant's true values.
    kp, kd : float
        Gains of ``spring`` and ``pid`` (N m/rad, N m s/rad); ``kp`` is also the position
        loop's gain of ``cascade`` (1/s).
    ki : float
        Integral gain: of ``pid`` (N m/(rad s)), or of the cascade's PI velocity loop (drive
        units per (m/s) s, e.g. V/m); 0: no integral action.
    integral_limit : float, optional
        Anti-windup clamp on the integral term's torque, N m (``|ki xi| <= integral_limit``;
        ``gain ki xi`` for the cascade); None: no clamp.
    conditional_integration : bool
        Anti-windup: hold the integrator while the torque is saturated at
        ``plant.torque_limit`` and its input has the sign of the torque.
    gain : float
        Amplifier gain of ``cascade`` (N/V or N m/V): the torque or force per unit of the
        velocity loop's output.
    inputs : tuple of str
        FSNN inputs, from :data:`FSNN_INPUTS`.
    n_harmonics : int or tuple of int
        ``N`` per input.
    form : {"product", "tensor"}
        Basis form (the paper: product).
    domains : tuple of (lo, hi), optional
        Input domains; by default from the reference's range (``q, q_dot, q_d, q_d_dot,
        q_d_ddot``) widened by 10 %; required for ``e, e_dot, r``.
    base_frequency : tuple of float, optional
        ``w0`` per input, rad per input unit; default ``2 pi 0.9 / width``.
    jump : tuple of str
        Inputs that get a jump neuron (off in the paper's runs).
    jump_kind : {"sign", "stribeck"}
        Jump neuron shape.
    stribeck_velocity : tuple of float
        Of the Stribeck-shaped jump neurons.
    theta0 : tuple of 3 floats
        Initial ``[J, B, Fc]`` estimate of ``regressor``.
    initial_model : str, optional
        Path of a fitted model file whose FSNN part (basis and weights) the online network
        starts from (the scenario loader fills the basis from it; see
        :func:`fsnn_toolbox.sim.scenario_from_dict`).
    initial_weights : tuple of float, optional
        The starting weights (from ``initial_model``); default zeros.
    frozen : bool
        No adaptation: the FSNN is a fixed feed-forward with its initial weights.
    """

    kind: str = "pd"
    kv: float = 2.0
    lam: float = 15.0
    inertia_estimate: float | None = None
    damping_estimate: float | None = None
    kp: float = 0.0
    kd: float = 0.0
    inputs: tuple[str, ...] = ()
    n_harmonics: int | tuple[int, ...] = 2
    form: str = "product"
    domains: tuple[tuple[float, float], ...] | None = None
    base_frequency: tuple[float, ...] | None = None
    jump: tuple[str, ...] = ()
    jump_kind: str = "sign"
    stribeck_velocity: tuple[float, ...] = ()
    theta0: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0))
    gain: float = 1.0
    initial_model: str | None = None
    initial_weights: tuple[float, ...] | None = field(default=None, repr=False)
    frozen: bool = False
    ki: float = 0.0
    integral_limit: float | None = None
    conditional_integration: bool = False

    def __post_init__(self) -> None:
        o = "Controller"
        if self.kind not in CONTROLLER_KINDS:
            raise param_error(o, "kind", f"one of {list(CONTROLLER_KINDS)}", self.kind)
        for name in ("kv", "lam", "kp", "kd", "gain", "ki"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise param_error(o, name, "a float in [0, inf)", v)
        for name in ("inertia_estimate", "damping_estimate"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise param_error(o, name, "a float in [0, inf) or None (the plant's value)", v)
        if self.ki > 0 and self.kind not in INTEGRAL_KINDS:
            raise param_error(o, "ki", f"used only with {list(INTEGRAL_KINDS)}", self.kind)
        if self.integral_limit is not None and not (
                isinstance(self.integral_limit, (int, float)) and self.integral_limit > 0):
            raise param_error(o, "integral_limit", "a float in (0, inf] (N m) or None", self.integral_limit)
        if (self.integral_limit is not None or self.conditional_integration) and not self.has_integral:
            raise param_error(o, "integral_limit" if self.integral_limit is not None else
                              "conditional_integration",
                              "used only with integral action (kind 'pid', or a cascade with ki > 0)",
                              self.kind)
        object.__setattr__(self, "inputs", tuple(self.inputs))
        for name in self.inputs:
            if name not in FSNN_INPUTS:
                raise param_error(o, "inputs", f"names from {list(FSNN_INPUTS)}", name)
        if self.kind in FSNN_KINDS and not self.inputs:
            raise param_error(o, "inputs", f"at least one FSNN input for kind {self.kind!r}", self.inputs)
        if (self.frozen or self.initial_model is not None) and self.kind not in FSNN_KINDS:
            raise param_error(o, "frozen" if self.frozen else "initial_model",
                              f"used only with an FSNN controller {list(FSNN_KINDS)}", self.kind)
        if self.initial_weights is not None:
            object.__setattr__(self, "initial_weights", tuple(float(x) for x in self.initial_weights))
            if not all(math.isfinite(x) for x in self.initial_weights):
                raise param_error(o, "initial_weights", "finite numbers", "non-finite values")
        if len(set(self.inputs)) != len(self.inputs):
            raise param_error(o, "inputs", "distinct names", self.inputs)
        for j in self.jump:
            if j not in self.inputs:
                raise param_error(o, "jump", f"names from inputs {list(self.inputs)}", j)
        th = tuple(float(x) for x in self.theta0)
        if len(th) != 3:
            raise param_error(o, "theta0", "3 floats [J, B, Fc]", self.theta0)
        object.__setattr__(self, "theta0", th)

    @property
    def spec(self) -> ControllerKind:
        """The registered kind (:class:`ControllerKind`)."""
        return CONTROLLER_KIND_SPECS[self.kind]

    @property
    def is_adaptive(self) -> bool:
        """True for the FSNN controllers (unless frozen) and ``regressor``."""
        return self.spec.adapts and not (self.spec.fsnn and self.frozen)

    @property
    def has_integral(self) -> bool:
        """True for ``pid`` and for a cascade with a PI velocity loop (``ki > 0``)."""
        i = self.spec.integral
        return i == "always" or (i == "ki" and self.ki > 0)

    @property
    def has_fsnn(self) -> bool:
        """True for ``pd_fsnn`` and ``cascade_fsnn``."""
        return self.spec.fsnn

    def velocity_gain(self, inertia: float) -> float:
        """The a-priori velocity-feedback gain ``k`` inside ``tau``, N m s/rad (see
        :attr:`ControllerKind.velocity_gain`).

        Parameters
        ----------
        inertia : float
            The plant's ``J``, kg m^2 (where an estimate is None).

        Returns
        -------
        float
        """
        return float(self.spec.velocity_gain(self, inertia))

    def stiffness(self) -> float:
        """The position stiffness of the linearised loop, N m/rad (``K_v lam``; ``kp`` for
        ``spring`` and ``pid``; ``gain kv kp`` for the cascades; 0 in open loop)."""
        return float(self.spec.stiffness(self))

    def build_basis(self, reference_bounds: Sequence[tuple[float, float]]) -> FourierBasis | None:
        """The FSNN basis (``None`` unless an FSNN controller).

        Parameters
        ----------
        reference_bounds : 3 (lo, hi) pairs
            Ranges of ``q_d, q_d', q_d''`` (from :meth:`Signal.bounds`).
        """
        if self.kind not in FSNN_KINDS:
            return None
        m = len(self.inputs)
        if self.domains is not None:
            dom = tuple((float(a), float(b)) for a, b in self.domains)
            if len(dom) != m:
                raise ConfigError(f"controller.domains must have {m} [lo, hi] pairs (one per input), "
                                  f"got {len(dom)}")
        else:
            src = {"q": 0, "q_d": 0, "q_dot": 1, "q_d_dot": 1, "q_d_ddot": 2}
            dl = []
            for name in self.inputs:
                if name not in src:
                    raise ConfigError(f"controller.domains is required for the FSNN input {name!r} "
                                      f"(domains default only for {sorted(src)})")
                lo, hi = reference_bounds[src[name]]
                half = 0.5 * (hi - lo)
                mid = 0.5 * (hi + lo)
                if not (half > 0 and math.isfinite(half)):
                    raise ConfigError(f"controller.domains: the reference gives input {name!r} no "
                                      f"finite range; give controller.domains")
                dl.append((mid - 1.1 * half, mid + 1.1 * half))
            dom = tuple(dl)
        if self.base_frequency is None:
            wf = tuple(2 * math.pi * DEFAULT_PERIOD_FRACTION / (b - a) for a, b in dom)
        else:
            wf = tuple(float(w) for w in (self.base_frequency if isinstance(self.base_frequency, (list, tuple))
                                          else [self.base_frequency] * m))
        nh = self.n_harmonics if isinstance(self.n_harmonics, tuple) else (
            tuple(self.n_harmonics) if isinstance(self.n_harmonics, list) else (int(self.n_harmonics),) * m)
        try:
            return FourierBasis(tuple(int(n) for n in nh), dom, wf, self.form, self.inputs,
                                tuple(self.inputs.index(j) for j in self.jump), self.jump_kind,
                                tuple(self.stribeck_velocity))
        except ValueError as exc:
            raise ConfigError(f"controller: {exc}") from None

    def kernel_params(self, inertia: float, damping: float) -> tuple[int, np.ndarray, np.ndarray]:
        """Kernel arguments ``(kind code, cp = [kv, lam, J_hat, B_hat, kp, kd], xsel)``;
        with integral action ``cp`` has three more entries ``[ki, xi_max, conditional]``
        (``xi_max <= 0``: no clamp).

        Parameters
        ----------
        inertia, damping : float
            The plant's ``J`` (kg m^2) and ``B`` (N m s/rad), used where the estimates are None.
        """
        jh = inertia if self.inertia_estimate is None else self.inertia_estimate
        bh = damping if self.damping_estimate is None else self.damping_estimate
        if self.kind == "pd":
            jh = bh = 0.0
        if self.kind in ("cascade", "cascade_fsnn"):
            cp = np.array([self.gain * self.kv, self.kp, 0.0, 0.0, self.kp, self.kv])
        elif self.kind == "pid":
            cp = np.array([0.0, 0.0, 0.0, 0.0, self.kp, self.kd])
        else:
            cp = np.array([self.kv, self.lam, jh, bh, self.kp, self.kd])
        if self.has_integral:
            ki = self.ki * (self.gain if self.kind != "pid" else 1.0)
            lim = self.integral_limit
            xi_max = lim / ki if (lim is not None and ki > 0 and math.isfinite(lim)) else 0.0
            cp = np.concatenate([cp, [ki, xi_max, 1.0 if self.conditional_integration else 0.0]])
        xsel = np.array([FSNN_INPUTS[n] for n in self.inputs], dtype=np.int64)
        return CONTROLLER_KINDS[self.kind], cp, xsel

    def to_dict(self) -> dict[str, Any]:
        """Scenario-table form (unset options omitted)."""
        d: dict[str, Any] = {"kind": self.kind, "kv": self.kv, "lam": self.lam}
        for k in ("inertia_estimate", "damping_estimate"):
            if getattr(self, k) is not None:
                d[k] = getattr(self, k)
        if self.kind == "spring":
            d.update(kp=self.kp, kd=self.kd)
        if self.kind in ("cascade", "cascade_fsnn"):
            d = {"kind": self.kind, "kp": self.kp, "kv": self.kv, "gain": self.gain}
        if self.kind == "pid":
            d = {"kind": "pid", "kp": self.kp, "kd": self.kd, "ki": self.ki}
        if self.has_integral:
            d["ki"] = self.ki
            if self.integral_limit is not None:
                d["integral_limit"] = self.integral_limit
            if self.conditional_integration:
                d["conditional_integration"] = True
        if self.initial_model is not None:
            d["initial_model"] = self.initial_model
        elif self.initial_weights is not None:
            d["initial_weights"] = list(self.initial_weights)
        if self.frozen:
            d["frozen"] = True
        if self.kind in FSNN_KINDS:
            d["inputs"] = list(self.inputs)
            d["n_harmonics"] = list(self.n_harmonics) if isinstance(self.n_harmonics, tuple) else self.n_harmonics
            d["form"] = self.form
            if self.domains is not None:
                d["domains"] = [list(x) for x in self.domains]
            if self.base_frequency is not None:
                d["base_frequency"] = list(self.base_frequency)
            if self.jump:
                d.update(jump=list(self.jump), jump_kind=self.jump_kind)
                if self.stribeck_velocity:
                    d["stribeck_velocity"] = list(self.stribeck_velocity)
        if self.kind == "regressor":
            d["theta0"] = list(self.theta0)
        return d
