"""The plant: a rotating wheel with a brake pad, ``J q'' + B q' + F(q') = tau + d``."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import param_error
from .friction import FrictionModel

__all__ = ["Plant"]


@dataclass(frozen=True)
class Plant:
    """Wheel with inertia, viscous damping, friction and an optional torque limit.

    ``J q'' + B q' + N F(q') = sat(tau) + d``.

    Parameters
    ----------
    inertia : float
        ``J``, kg m^2, > 0 (the paper: 0.003164).
    damping : float
        ``B``, N m s/rad, >= 0 (the paper does not give it; its preset uses 0).
    friction : FrictionModel or None
        Friction per unit pad normal force (``None``: frictionless).
    normal_force : float
        Pad normal force ``N`` (dimensionless scale, or N when the friction model is
        given per newton): every force parameter of the friction is multiplied by it.
    torque_limit : float
        Actuator limit ``|tau| <= torque_limit``, N m (``inf``: none).
    model : ForwardModel, optional
        A fitted model as the plant's friction (``[plant] model``): ``F_s(v, q) = c0_s +
        c1_s v + W . phi_s`` with its static band (:mod:`fsnn_toolbox.sim.forward`);
        ``friction`` is then None and ``inertia``/``damping`` are the model's mass and
        damping (or the scenario's overrides).  ``normal_force`` does not scale it.
    model_info : dict, optional
        Where the model came from (file, units, overrides), for the run's metadata.
    """

    inertia: float
    damping: float = 0.0
    friction: FrictionModel | None = None
    normal_force: float = 1.0
    torque_limit: float = math.inf
    model: Any = None
    model_info: Any = None

    def __post_init__(self) -> None:
        if not (isinstance(self.inertia, (int, float)) and math.isfinite(self.inertia) and self.inertia > 0):
            raise param_error("Plant", "inertia", "a float in (0, inf) (kg m^2)", self.inertia)
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise param_error("Plant", "damping", "a float in [0, inf) (N m s/rad)", self.damping)
        if not (math.isfinite(self.normal_force) and self.normal_force >= 0):
            raise param_error("Plant", "normal_force", "a float in [0, inf)", self.normal_force)
        if not (self.torque_limit > 0):
            raise param_error("Plant", "torque_limit", "a float in (0, inf] (N m)", self.torque_limit)
        if self.friction is not None and not isinstance(self.friction, FrictionModel):
            raise param_error("Plant", "friction", "a FrictionModel or None", self.friction)
        if self.model is not None:
            from .forward import ForwardModel

            if not isinstance(self.model, ForwardModel):
                raise param_error("Plant", "model", "a ForwardModel or None", self.model)
            if self.friction is not None:
                raise param_error("Plant", "friction", "None with a model plant (the model is the friction)",
                                  self.friction)

    @property
    def effective_friction(self) -> FrictionModel | None:
        """The friction model with the normal force applied."""
        if self.friction is None:
            return None
        return self.friction.scaled(self.normal_force)

    def friction_torque(self, v: Any) -> np.ndarray:
        """Friction torque with the normal force applied.

        Parameters
        ----------
        v : array_like
            Velocities, rad/s.

        Returns
        -------
        ndarray
            Friction torque, N m.
        """
        f = self.effective_friction
        return np.zeros_like(np.asarray(v, dtype=float)) if f is None else f(v)

    def kernel_params(self) -> tuple[np.ndarray, int, np.ndarray]:
        """``(pp = [J, B, tau_max, v_blowup], friction kind, friction params)``."""
        from .friction import KIND_CODES
        from .friction.stepping import FP_DELTA, FP_VS, FP_VT, KERNEL_PARAM_SIZE

        pp = np.array([self.inertia, self.damping, self.torque_limit, 1e4])
        if self.model is not None:
            from ._kernels import FK_MODEL

            return pp, FK_MODEL, np.zeros(KERNEL_PARAM_SIZE)
        if self.friction is None:
            fp = np.zeros(KERNEL_PARAM_SIZE)
            fp[FP_VS] = 1.0
            fp[FP_DELTA] = 2.0
            fp[FP_VT] = 1.0
            return pp, KIND_CODES["none"], fp
        return pp, self.friction.kind_code, self.friction.kernel_params(self.normal_force)

    def model_args(self) -> tuple[Any, ...] | None:
        """The kernel's ``pm`` tuple of a model plant (None otherwise): the forward model's
        friction arrays, its slopes less the plant damping (the kernel adds ``B`` back),
        and fresh work arrays."""
        if self.model is None:
            return None
        fm = self.model
        a = fm._arrays
        c0 = np.array(fm.level, dtype=float)
        c1 = np.array(fm.slope, dtype=float) - self.damping
        nh = a[6]
        xin = np.zeros(max(a[1].shape[0], 1))
        work = np.zeros(max(int(np.sum(nh)) * 2 + nh.shape[0], 1))
        phi = np.zeros(a[-1].shape[0])
        return (c0, c1, np.zeros(2), *a, xin, work, phi)

    def to_dict(self) -> dict[str, Any]:
        """Scenario-table form (``friction`` separately)."""
        d: dict[str, Any] = {"inertia": self.inertia, "damping": self.damping,
                             "normal_force": self.normal_force}
        if self.model_info is not None:
            # the file, and only the keys the scenario gave beside it (so it round-trips)
            d = {"model": self.model_info["file"], "normal_force": self.normal_force}
            for k in self.model_info.get("overrides", ()):
                if k in ("inertia", "damping"):
                    d[k] = getattr(self, k)
        if math.isfinite(self.torque_limit):
            d["torque_limit"] = self.torque_limit
        return d
