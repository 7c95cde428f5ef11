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
  optionally plus ``cos/sin(k q)`` of the joint angle (cogging, gear ripple), and optionally
  a pre-sliding memory state (below).

Pre-sliding memory (``presliding = (x0, ...)`` rad, ``fsnn`` only): the Dahl model of friction
(P. R. Dahl, "A solid friction model", Aerospace Corp. TOR-0158, 1968; the rate-independent
limit of LuGre), ``ds/dq = (1 - s sgn(dq)) / x0`` with ``s`` in [-1, 1], integrated exactly
sample by sample along the logged joint angle, ``s_k = sgn(dq) + (s_{k-1} - sgn(dq))
exp(-|dq| / x0)``.  The feature ``s`` gets its own weight ``F_d`` (N m).  While the joint slides
``s`` is ``sgn(v)`` after a displacement of a few ``x0`` (a second Coulomb step, reached
smoothly: motion onset and reversal); at rest ``s`` keeps its last value, so the joint holds
the friction it had when it stopped — which the stick band cannot (it sets the velocity
terms to zero there).  A run starts at ``s = 0`` (the state before the log is not known).
Several distances make a generalized Maxwell-slip model (F. Al-Bender, V. Lampaert, J. Swevers,
"The generalized Maxwell-slip model", IEEE TAC 50(11), 2005): parallel Dahl elements, each
with its own state and weight, so the friction changes sign over more than one displacement
scale.  The steady sliding curve (:meth:`JointFriction.curve`, what the shape constraints and
the C compensator see) takes every ``s = sgn(v)``.

Load-dependent friction (``load = True``, ``fsnn`` only): one more column ``|tau_load| s``
(``s`` the mean of the pre-sliding states, ``sgn(v)`` without one), a Coulomb friction that grows with the
torque the joint transmits (the gear teeth's normal force; M. Hamon, M. Gautier, P. Garrec,
"Dynamic identification of robots with a dry friction model depending on load and velocity",
IROS 2010).  ``tau_load`` is the joint's rigid-body torque by the URDF's *nominal* inertias
(and the run's payload) at the logged motion, so the feature is fixed before any fit and the
solve stays one linear least squares.  It is left out of the steady curve (the curve at no load).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..model.basis import FourierBasis

__all__ = ["JointFriction", "presliding_state"]


class _CurveBasis:
    """An FSNN basis with the viscous column (and the pre-sliding state's steady value
    ``sgn(v)``) appended (the first neuron stays the bias)."""

    def __init__(self, basis: FourierBasis, viscous: bool, n_presliding: int = 0) -> None:
        self.basis = basis
        self.viscous = viscous
        self.n_presliding = n_presliding
        self.n_inputs = 1
        self.input_names = basis.input_names
        self.domain = basis.domain
        self.n_neurons = basis.n_neurons + int(viscous) + n_presliding

    def evaluate(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        P = self.basis.evaluate(X)
        x = np.asarray(X, dtype=np.float64).reshape(-1, 1)
        cols = [P, *([x] if self.viscous else []), *([np.sign(x)] * self.n_presliding)]
        return np.concatenate(cols, axis=1) if len(cols) > 1 else P


def presliding_state(q: NDArray[np.float64], x0: float, s0: float = 0.0) -> NDArray[np.float64]:
    """The Dahl pre-sliding state along a joint-angle series (see the module docstring).

    Parameters
    ----------
    q : ndarray, shape (n,)
        Joint angle in time order, rad.
    x0 : float
        Pre-sliding distance, rad (> 0).
    s0 : float
        State before the first sample.

    Returns
    -------
    ndarray, shape (n,)
        ``s`` in [-1, 1]; ``s[0] = s0`` moved by nothing (no displacement before it).

    Examples
    --------
    >>> s = presliding_state(np.array([0.0, 0.001, 0.01, 0.01, 0.009]), 0.001)
    >>> np.round(s, 3).tolist()
    [0.0, 0.632, 1.0, 1.0, -0.264]
    """
    qq = np.asarray(q, dtype=np.float64)
    dq = np.diff(qq, prepend=qq[:1])
    sg = np.sign(dq)
    e = np.exp(-np.abs(dq) / x0)
    s = np.empty_like(qq)
    c = float(s0)
    for k in range(qq.size):  # a first-order recursion: n steps of scalar work
        c = sg[k] + (c - sg[k]) * e[k] if dq[k] != 0 else c
        s[k] = c
    return s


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
    presliding : tuple of float
        Pre-sliding distances ``x0`` (rad), one Dahl element each (``fsnn`` only); empty: none.
    load : bool
        A load-dependent Coulomb column (``fsnn`` only; see the module docstring).
    """

    kind: str
    stick_velocity: float
    basis: FourierBasis | None = None
    position_harmonics: int = 0
    viscous: bool = True
    presliding: tuple[float, ...] = ()
    load: bool = False

    @classmethod
    def build(cls, kind: str, v: NDArray[np.float64], *, n_harmonics: int = 3, jump: str = "sign",
              stribeck_velocity: float = 0.05, stick_velocity: float = 0.01,
              position_harmonics: int = 0, name: str = "v", viscous: bool = True,
              presliding: Sequence[float] = (), load: bool = False) -> JointFriction:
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
        return cls("fsnn", float(stick_velocity), basis, int(position_harmonics), bool(viscous),
                   tuple(float(x) for x in presliding), bool(load))

    def _dead(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.where(np.abs(v) < self.stick_velocity, 0.0, v)

    @property
    def n_features(self) -> int:
        """Number of weights."""
        if self.kind == "linear":
            return 3
        assert self.basis is not None
        return (self.basis.n_neurons + int(self.viscous) + len(self.presliding) + int(self.load)
                + 2 * self.position_harmonics)

    def names(self) -> list[str]:
        """Feature names."""
        if self.kind == "linear":
            return ["viscous", "coulomb", "offset"]
        assert self.basis is not None
        pos = [f"{f}({k} q)" for k in range(1, self.position_harmonics + 1) for f in ("cos", "sin")]
        pre = [f"presliding(x0={x:g})" for x in self.presliding]
        ld = ["load*presliding" if self.presliding else "load*sign"] if self.load else []
        return [*self.basis.feature_names(), *(["viscous"] if self.viscous else []), *pre, *ld, *pos]

    def features(self, v: NDArray[np.float64], q: NDArray[np.float64] | None = None,
                 state: NDArray[np.float64] | None = None,
                 load_torque: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Feature matrix, shape ``(n, n_features)``, for velocity ``v`` (rad/s) and angle ``q``.

        With pre-sliding states, ``q`` is a time series (each state integrates along it from
        0) unless ``state``, shape ``(n, len(presliding))``, gives them (a simulation's).
        With ``load``, ``load_torque`` (N m, per sample) is the joint's nominal rigid-body torque."""
        vv = self._dead(np.asarray(v, dtype=np.float64))
        if self.kind == "linear":
            return np.column_stack([vv, np.sign(vv), np.ones_like(vv)])
        assert self.basis is not None
        cols = [self.basis.evaluate(vv[:, None])]
        if self.viscous:
            cols.append(vv[:, None])
        if self.presliding:
            S = (np.column_stack([presliding_state(np.asarray(q, dtype=np.float64), x) for x in self.presliding])
                 if state is None else np.asarray(state, dtype=np.float64).reshape(vv.size, len(self.presliding)))
            cols.append(S)
        if self.load:
            if load_torque is None:
                raise ValueError("a load-dependent friction needs the joint's load torque")
            sl = cols[-1].mean(axis=1) if self.presliding else np.sign(vv)
            cols.append((np.abs(np.asarray(load_torque, dtype=np.float64)) * sl).reshape(-1, 1))
        if self.position_harmonics:
            qq = np.asarray(q, dtype=np.float64)
            k = np.arange(1, self.position_harmonics + 1)
            ang = qq[:, None] * k[None, :]
            cols.append(np.stack([np.cos(ang), np.sin(ang)], axis=2).reshape(qq.size, -1))
        return np.concatenate(cols, axis=1)

    def advance(self, s: NDArray[np.float64], dq: float) -> NDArray[np.float64]:
        """The pre-sliding states (one per element) after a displacement ``dq`` (rad) from
        ``s`` (the recursion of :func:`presliding_state`)."""
        s = np.asarray(s, dtype=np.float64)
        if not self.presliding or dq == 0:
            return s
        sg = math.copysign(1.0, dq)
        return np.asarray(sg + (s - sg) * np.exp(-abs(dq) / np.asarray(self.presliding)))

    def initial_state(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The pre-sliding states after the joint-angle series ``q`` (from 0), shape ``(len(presliding),)``."""
        return np.array([presliding_state(np.asarray(q, dtype=np.float64), x)[-1] for x in self.presliding])

    def curve_basis(self) -> _CurveBasis:
        """The velocity part of the features as a one-input "basis" (the FSNN neurons, then the
        viscous column): what :func:`fsnn_toolbox.model.shape.shape_constraints` needs to
        constrain the whole velocity curve, viscous term included."""
        assert self.basis is not None
        return _CurveBasis(self.basis, self.viscous, len(self.presliding))

    def curve(self, w: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Steady sliding friction torque (N m) at velocities ``v`` with weights ``w``
        (position terms left out; a pre-sliding state at its sliding value ``sgn(v)``)."""
        vv = np.asarray(v, dtype=np.float64)
        X = self.features(vv) if self.kind == "linear" else self.curve_basis().evaluate(self._dead(vv)[:, None])
        return X @ np.asarray(w)[:X.shape[1]]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"kind": self.kind, "stick_velocity": self.stick_velocity,
                "basis": None if self.basis is None else self.basis.to_dict(),
                "position_harmonics": self.position_harmonics, "viscous": self.viscous,
                "presliding": list(self.presliding), "load": self.load}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> JointFriction:
        """Inverse of :meth:`to_dict`."""
        b = d.get("basis")
        sv = float(d["stick_velocity"])
        if not (math.isfinite(sv) and sv >= 0):
            raise ValueError("stick_velocity must be >= 0")
        raw = d.get("presliding", ())
        x0 = tuple(float(x) for x in (raw if isinstance(raw, list | tuple) else [raw]) if float(x) != 0)
        if not all(math.isfinite(x) and x > 0 for x in x0):
            raise ValueError("presliding distances must be > 0")
        return cls(str(d["kind"]), sv, None if b is None else FourierBasis.from_dict(b),
                   int(d.get("position_harmonics", 0)), bool(d.get("viscous", True)), x0, bool(d.get("load", False)))
