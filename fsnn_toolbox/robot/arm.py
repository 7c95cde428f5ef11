"""The arm's rigid-body model from its URDF (Pinocchio): regressor, payload, forward dynamics.

Joint torque is linear in the standard inertial parameters of the links,
``tau = Y(q, q', q'') pi`` (Pinocchio's ``computeJointTorqueRegressor``), 10 per link in
Pinocchio's order ``m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz`` (inertia
about the joint frame's origin, in that frame).  Pinocchio is the ``robot`` extra.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, MissingExtraError

__all__ = ["Arm", "pinocchio", "INSTALL_HINT", "PARAM_NAMES"]

INSTALL_HINT = "pip install 'fsnn_toolbox[robot]'"

#: frame names taken as the flange when the spec names none (ROS-Industrial, common URDFs)
FLANGE_NAMES = ("tool0", "flange", "ee_link", "tool", "end_effector")

#: Pinocchio's order of a link's 10 standard parameters
PARAM_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def pinocchio() -> Any:
    """The ``pinocchio`` module, or a :class:`MissingExtraError` naming the install command."""
    try:
        import pinocchio as pin
    except ImportError:
        raise MissingExtraError(f"robot identification needs Pinocchio: {INSTALL_HINT}") from None
    return pin


class Arm:
    """A serial arm built from a URDF.

    Parameters
    ----------
    urdf_text : str
        The URDF's XML.
    label : str
        The file, as named in messages.
    joints : sequence of str, optional
        Joint names in log order; by default the URDF's order of its moving joints.
    flange : str, optional
        The frame a payload is attached to; by default the first of :data:`FLANGE_NAMES`
        the URDF has (or none: then a payload is an error).

    Raises
    ------
    ConfigError
        The URDF does not parse, has a joint that is not one-degree-of-freedom, or does not
        have a named joint or the flange frame.
    """

    def __init__(self, urdf_text: str, label: str = "robot.urdf", *, joints: Sequence[str] = (),
                 flange: str | None = None) -> None:
        pin = pinocchio()
        self.urdf_text = urdf_text
        self.label = label
        from .._inputs import quiet_native_stderr

        try:
            # the URDF parser (C++) prints its own errors on fd 2: the one line is ours
            with quiet_native_stderr() as native:
                model = pin.buildModelFromXML(urdf_text)
        except (ValueError, RuntimeError, TypeError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            said = next((ln.strip() for ln in native.text().splitlines() if ln.strip()), "")
            raise ConfigError(f"{label}: the URDF does not parse: {first}"
                              + (f" ({said})" if said else "")) from None
        if model.njoints < 2:
            raise ConfigError(f"{label}: the URDF has no moving joint")
        if model.nq != model.nv or model.nv != model.njoints - 1:
            bad = [model.names[i] for i in range(1, model.njoints) if model.joints[i].nq != 1
                   or model.joints[i].nv != 1]
            raise ConfigError(f"{label}: joint(s) {bad} are not one-degree-of-freedom joints "
                              "(revolute or prismatic); continuous and floating joints are not supported")
        names = [model.names[i] for i in range(1, model.njoints)]
        if joints:
            missing = [j for j in joints if j not in names]
            if missing:
                raise ConfigError(f"{label}: no joint {missing[0]!r} in the URDF (joints: {names})")
            if len(set(joints)) != len(joints) or len(joints) != len(names):
                raise ConfigError(f"{label}: robot.joints must name each of the URDF's {len(names)} "
                                  f"moving joints once, got {list(joints)}")
            self.order = np.array([names.index(j) for j in joints], dtype=np.int64)
        else:
            self.order = np.arange(len(names), dtype=np.int64)
        if flange is None:
            flange = next((f for f in FLANGE_NAMES if model.existFrame(f)), None)
        self.flange = flange
        self._flange_id: int | None = None
        if flange is not None:
            if not model.existFrame(flange):
                frames = [f.name for f in model.frames][-6:]
                raise ConfigError(f"{label}: no frame {flange!r} for the payload (robot.flange) in the "
                                  f"URDF (its last frames: {frames})")
            self._flange_id = int(model.getFrameId(flange))
        self.model = model
        self.data = model.createData()
        self.joint_names = tuple(names[i] for i in self.order)
        self.link_names = tuple(names)  # one body per moving joint, named by its joint

    @classmethod
    def from_urdf(cls, path: str | os.PathLike[str], **kw: Any) -> Arm:
        """Build from a URDF file (see the class for ``joints`` and ``flange``)."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ConfigError(f"{p}: the URDF is not UTF-8 text") from None
        return cls(text, str(p), **kw)

    @property
    def n_joints(self) -> int:
        """Number of moving joints."""
        return len(self.joint_names)

    @property
    def param_names(self) -> list[str]:
        """Names of the ``10 n`` standard parameters, ``<joint>.<m|mx|...>``."""
        return [f"{j}.{p}" for j in self.link_names for p in PARAM_NAMES]

    def _urdf_order(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.empty_like(x)
        out[:, self.order] = x
        return out

    def regressor(self, q: NDArray[np.float64], v: NDArray[np.float64],
                  a: NDArray[np.float64]) -> NDArray[np.float64]:
        """Joint-torque regressor per sample.

        Parameters
        ----------
        q, v, a : ndarray, shape (n, n_joints)
            Position (rad), velocity (rad/s), acceleration (rad/s^2), in log joint order.

        Returns
        -------
        ndarray, shape (n, n_joints, 10 n_joints)
            Rows in log joint order, columns in :attr:`param_names` order.
        """
        pin = pinocchio()
        qq, vv, aa = (self._urdf_order(np.asarray(x, dtype=np.float64)) for x in (q, v, a))
        n, nj = qq.shape
        Y = np.empty((n, nj, 10 * nj))
        f = pin.computeJointTorqueRegressor
        m, d = self.model, self.data
        for k in range(n):
            Y[k] = f(m, d, qq[k], vv[k], aa[k])
        return Y[:, self.order, :]

    def payload_params(self, mass: float, com: Sequence[float] = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
        """The standard parameters (length ``10 n``) of a point mass at the flange.

        Parameters
        ----------
        mass : float
            kg.
        com : sequence of 3 float
            Its position in the flange frame, m.

        Returns
        -------
        ndarray, shape (10 n,)
            Zero except the block of the joint the flange hangs on.

        Raises
        ------
        ConfigError
            A payload on an arm without a flange frame.
        """
        pin = pinocchio()
        out = np.zeros(10 * len(self.link_names))
        if mass == 0:
            return out
        if self._flange_id is None:
            raise ConfigError(f"{self.label}: a payload needs the flange frame it hangs on: the URDF has none "
                              f"of {list(FLANGE_NAMES)}; name it with robot.flange")
        fr = self.model.frames[self._flange_id]
        inertia = pin.Inertia(float(mass), np.asarray(com, dtype=np.float64), np.zeros((3, 3)))
        j = int(fr.parentJoint) - 1
        out[10 * j:10 * j + 10] = fr.placement.act(inertia).toDynamicParameters()
        return out

    def payload_moment_columns(self) -> NDArray[np.float64]:
        """``(10 n, 3)``: the standard parameters added per unit of the payload's first moment
        ``m c`` (kg m, flange frame) — the columns of an identified payload centre.

        The spatial-inertia transform is linear in the 10 parameters, so each column is the
        difference of two transformed inertias that differ in one first moment.
        """
        pin = pinocchio()
        out = np.zeros((10 * len(self.link_names), 3))
        if self._flange_id is None:
            return out
        fr = self.model.frames[self._flange_id]
        j = int(fr.parentJoint) - 1
        ref = np.array([1.0, 0, 0, 0, 1.0, 0, 1.0, 0, 0, 1.0])
        base = fr.placement.act(pin.Inertia.FromDynamicParameters(ref)).toDynamicParameters()
        for k in range(3):
            e = ref.copy()
            e[1 + k] = 1.0
            out[10 * j:10 * j + 10, k] = fr.placement.act(pin.Inertia.FromDynamicParameters(e)).toDynamicParameters() - base
        return out

    def forward_dynamics(self, pi: NDArray[np.float64], armature: NDArray[np.float64], q: NDArray[np.float64],
                         v: NDArray[np.float64], tau: NDArray[np.float64]) -> NDArray[np.float64]:
        """Joint acceleration by Pinocchio's ``aba`` for standard parameters ``pi``.

        Parameters
        ----------
        pi : ndarray, shape (10 n,)
            Standard parameters (must be physically consistent for ``aba``).
        armature : ndarray, shape (n,)
            Rotor inertia per joint (log order), kg m^2.
        q, v, tau : ndarray, shape (n,)
            Log joint order.

        Returns
        -------
        ndarray, shape (n,)
        """
        pin = pinocchio()
        model = self._model_with(pi, armature)
        data = model.createData()
        inv = np.empty_like(self.order)
        inv[self.order] = np.arange(self.order.size)
        qq, vv, tt = (np.asarray(x, dtype=np.float64)[inv] for x in (q, v, tau))
        return np.asarray(pin.aba(model, data, qq, vv, tt))[self.order]

    def _model_with(self, pi: NDArray[np.float64], armature: NDArray[np.float64]) -> Any:
        pin = pinocchio()
        model = self.model.copy()
        for j in range(len(self.link_names)):
            model.inertias[j + 1] = pin.Inertia.FromDynamicParameters(np.asarray(pi[10 * j:10 * j + 10]))
        arm = np.zeros(model.nv)
        arm[self.order] = armature
        model.armature = arm
        return model

    def nominal_params(self) -> NDArray[np.float64]:
        """The URDF's standard parameters (length ``10 n``)."""
        return np.concatenate([np.asarray(self.model.inertias[j + 1].toDynamicParameters())
                               for j in range(len(self.link_names))])
