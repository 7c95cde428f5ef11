"""Per-joint friction features: the linear IDIM baseline and the FSNN of the joint velocity.

Both are linear in their weights, so they join the rigid-body regressor in one least
squares.  Below ``stick_velocity`` the joint is taken as standing still: the velocity input
is set to zero there, so the jump neuron (``sign``) and the Coulomb term give no force (the
friction of a joint at rest is set-valued; see the stick band of :mod:`fsnn_toolbox.data`),
and the derivative filter's noise at rest (about 2e-4 rad/s on the UR10e logs) does not flip
a Coulomb step of 10 N m from sample to sample.

* ``linear``: ``b v + F_c sign(v) + c`` (viscous, Coulomb, offset) per joint — the classic
  IDIM friction of the UR10e authors.
* ``fsnn``: the FSNN basis of :class:`fsnn_toolbox.model.FourierBasis` on the joint velocity
  (bias, cos/sin harmonics, the jump neuron) plus a viscous term ``b v`` (it gives the model
  a slope beyond the fitted velocity range, where the Fourier part is held at its edge value),
  optionally plus ``cos/sin(k q)`` of the joint angle (cogging, gear ripple).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..model.basis import FourierBasis

__all__ = ["JointFriction"]


class _CurveBasis:
    """An FSNN basis with the viscous column appended (the first neuron stays the bias)."""

    def __init__(self, basis: FourierBasis, viscous: bool) -> None:
        self.basis = basis
        self.viscous = viscous
        self.n_inputs = 1
        self.input_names = basis.input_names
        self.domain = basis.domain
        self.n_neurons = basis.n_neurons + int(viscous)

    def evaluate(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        P = self.basis.evaluate(X)
        if not self.viscous:
            return P
        x = np.asarray(X, dtype=np.float64).reshape(-1, 1)
        return np.concatenate([P, x], axis=1)


@dataclass(frozen=True)
class JointFriction:
    """The friction features of one joint.

    Parameters
    ----------
    kind : {"fsnn", "linear"}
    stick_velocity : float
        rad/s; below it the velocity input is zero.
    basis : FourierBasis, optional
        Velocity basis (``fsnn`` only).
    position_harmonics : int
        Harmonics of the joint angle (0: none).
    viscous : bool
        A viscous column ``b v`` beside the FSNN basis.  The fit always includes it, with
        or without a friction shape: shape constraints act on the whole velocity curve,
        FSNN neurons and viscous column together (:meth:`curve_basis`).  ``False`` is read
        from model files that have no viscous column.
    """

    kind: str
    stick_velocity: float
    basis: FourierBasis | None = None
    position_harmonics: int = 0
    viscous: bool = True

    @classmethod
    def build(cls, kind: str, v: NDArray[np.float64], *, n_harmonics: int = 3, jump: str = "sign",
              stribeck_velocity: float = 0.05, stick_velocity: float = 0.01,
              position_harmonics: int = 0, name: str = "v", viscous: bool = True) -> JointFriction:
        """Friction features for a joint whose fit velocities are ``v``."""
        if kind == "linear":
            return cls("linear", float(stick_velocity))
        vv = np.where(np.abs(v) < stick_velocity, 0.0, v)
        kw: dict[str, Any] = {}
        if jump != "none":
            kw = {"jump": [0], "jump_kind": jump}
            if jump == "stribeck":
                kw["stribeck_velocity"] = [stribeck_velocity]
        # a joint that never left its stick band in the fit runs has no velocity range: a unit
        # domain keeps its columns (all but the bias zero there, so its weights stay at the ridge's 0)
        dom = None if np.ptp(vv) > 0 else [(-1.0, 1.0)]
        basis = FourierBasis.from_data(vv[:, None], n_harmonics, input_names=[name], domain=dom, **kw)
        return cls("fsnn", float(stick_velocity), basis, int(position_harmonics), bool(viscous))

    def _dead(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.where(np.abs(v) < self.stick_velocity, 0.0, v)

    @property
    def n_features(self) -> int:
        """Number of weights."""
        if self.kind == "linear":
            return 3
        assert self.basis is not None
        return self.basis.n_neurons + int(self.viscous) + 2 * self.position_harmonics

    def names(self) -> list[str]:
        """Feature names."""
        if self.kind == "linear":
            return ["viscous", "coulomb", "offset"]
        assert self.basis is not None
        pos = [f"{f}({k} q)" for k in range(1, self.position_harmonics + 1) for f in ("cos", "sin")]
        return [*self.basis.feature_names(), *(["viscous"] if self.viscous else []), *pos]

    def features(self, v: NDArray[np.float64], q: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Feature matrix, shape ``(n, n_features)``, for velocity ``v`` (rad/s) and angle ``q``."""
        vv = self._dead(np.asarray(v, dtype=np.float64))
        if self.kind == "linear":
            return np.column_stack([vv, np.sign(vv), np.ones_like(vv)])
        assert self.basis is not None
        cols = [self.basis.evaluate(vv[:, None])]
        if self.viscous:
            cols.append(vv[:, None])
        if self.position_harmonics:
            qq = np.asarray(q, dtype=np.float64)
            k = np.arange(1, self.position_harmonics + 1)
            ang = qq[:, None] * k[None, :]
            cols.append(np.stack([np.cos(ang), np.sin(ang)], axis=2).reshape(qq.size, -1))
        return np.concatenate(cols, axis=1)

    def curve_basis(self) -> _CurveBasis:
        """The velocity part of the features as a one-input "basis" (the FSNN neurons, then the
        viscous column): what :func:`fsnn_toolbox.model.shape.shape_constraints` needs to
        constrain the whole velocity curve, viscous term included."""
        assert self.basis is not None
        return _CurveBasis(self.basis, self.viscous)

    def curve(self, w: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Friction torque (N m) at velocities ``v`` with weights ``w`` (position terms left out)."""
        n_pos = 2 * self.position_harmonics
        X = self.features(v, np.zeros_like(v))
        return X[:, :X.shape[1] - n_pos] @ np.asarray(w)[:X.shape[1] - n_pos]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"kind": self.kind, "stick_velocity": self.stick_velocity,
                "basis": None if self.basis is None else self.basis.to_dict(),
                "position_harmonics": self.position_harmonics, "viscous": self.viscous}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> JointFriction:
        """Inverse of :meth:`to_dict`."""
        b = d.get("basis")
        sv = float(d["stick_velocity"])
        if not (math.isfinite(sv) and sv >= 0):
            raise ValueError("stick_velocity must be >= 0")
        return cls(str(d["kind"]), sv, None if b is None else FourierBasis.from_dict(b),
                   int(d.get("position_harmonics", 0)), bool(d.get("viscous", True)))
