"""Robot stage: rigid-body dynamics from a URDF (Pinocchio), per-joint FSNN friction, IDIM.

Joint torque = rigid-body regressor x base parameters + rotor inertia x acceleration +
per-joint friction (FSNN of the joint velocity, or the linear viscous + Coulomb + offset
baseline) + the run's payload at the flange, all identified in one weighted least squares
(:func:`fit_robot`) from the runs a robot spec (TOML, :func:`load_robot_spec`) names.
Pinocchio is the ``robot`` extra: ``pip install 'fsnn_toolbox[robot]'``.  Importing this
package imports none of its modules: each name is loaded on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_face

if TYPE_CHECKING:
    from .arm import INSTALL_HINT, Arm
    from .friction import JointFriction
    from .logs import RobotLog, read_robot_log
    from .robotmodel import RobotModel, RobotPrediction, fit_robot, load_robot_model
    from .spec import LogLayout, RobotSpec, load_robot_spec, robot_spec_from_dict

__all__ = ["Arm", "INSTALL_HINT", "JointFriction", "RobotLog", "read_robot_log", "RobotModel",
           "RobotPrediction", "fit_robot", "load_robot_model", "LogLayout", "RobotSpec", "load_robot_spec",
           "robot_spec_from_dict"]

__getattr__, __dir__ = lazy_face(__name__, __file__)
