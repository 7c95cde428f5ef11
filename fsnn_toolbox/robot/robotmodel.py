"""An identified arm: fit from a robot spec, predict any run's joint torques, save as JSON.

The model file (``schema_version`` 1, JSON, never pickle) holds the URDF's text, the joint
order, drive gains, the log layout and the derivative filter's settings (so
``fsnn robot compare`` reads other runs of the same robot with no flags), the base
parameters with their standard deviations and grouping, and the two friction models solved
the same way: ``fsnn`` (per-joint FSNN) and ``linear`` (viscous + Coulomb + offset, the
classic IDIM baseline).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._version import __version__
from ..errors import ConfigError, ModelFileError
from .arm import Arm
from .friction import JointFriction
from .idim import (
    BaseParameters,
    FrictionFit,
    RunRegressors,
    base_parameters,
    data_hash,
    design_matrix,
    fit_friction_model,
    relative_error,
)
from .logs import RobotLog, read_robot_log
from .spec import FrictionSpec, LogLayout, RobotSpec, presliding_candidates

__all__ = ["RobotModel", "RobotPrediction", "fit_robot", "load_robot_model", "SCHEMA_VERSION", "MODEL_KINDS"]

SCHEMA_VERSION = 1
MODEL_KINDS = ("fsnn", "linear")


@dataclass
class RobotPrediction:
    """Predicted joint torques of one run, both friction models.

    Attributes
    ----------
    log : RobotLog
    tau : dict of str to ndarray, shape (n, n_joints)
        ``"fsnn"`` and ``"linear"``, N m.
    joint_names : tuple of str
    """

    log: RobotLog
    tau: dict[str, NDArray[np.float64]]
    joint_names: tuple[str, ...]

    def figures(self) -> dict[str, Any]:
        """The prediction's scores against the logged torque, per friction model.

        Returns
        -------
        dict
            Per model (``fsnn``, ``linear``): ``rel_err_percent`` (per joint,
            ``100 ||tau_hat - tau|| / ||tau||``), ``rms`` (per joint, N m) and
            ``mean_rel_err_percent`` (the mean over the joints).
        """
        out: dict[str, Any] = {}
        for k, th in self.tau.items():
            rel = relative_error(th, self.log.tau)
            rms = np.sqrt(np.mean((th - self.log.tau) ** 2, axis=0))
            out[k] = {"rel_err_percent": [float(x) for x in rel], "rms": [float(x) for x in rms],
                      "mean_rel_err_percent": float(np.mean(rel))}
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready scores of the run (what ``fsnn robot compare --json`` prints per log).

        Returns
        -------
        dict
            ``log``, ``joints``, ``n_samples``, ``payload_mass`` (kg), the FSNN's
            ``rel_err_percent``, ``rms`` and ``mean_rel_err_percent`` (see :meth:`figures`),
            and ``baseline``: the same figures of the linear friction model.
        """
        f = self.figures()
        return {"log": self.log.label, "joints": list(self.joint_names), "n_samples": self.log.n_samples,
                "payload_mass": self.log.payload_mass,
                "rel_err_percent": f["fsnn"]["rel_err_percent"], "rms": f["fsnn"]["rms"],
                "mean_rel_err_percent": f["fsnn"]["mean_rel_err_percent"],
                "baseline": {"model": "linear friction IDIM", **f["linear"]}}

    def to_frame(self) -> Any:
        """Time, logged and predicted torque per joint (pandas DataFrame)."""
        import pandas as pd

        cols: dict[str, Any] = {"t_s": self.log.t}
        for j, name in enumerate(self.joint_names):
            cols[f"{name}_tau_Nm"] = self.log.tau[:, j]
            cols[f"{name}_tau_fsnn_Nm"] = self.tau["fsnn"][:, j]
            cols[f"{name}_tau_linear_Nm"] = self.tau["linear"][:, j]
        return pd.DataFrame(cols)


@dataclass
class RobotModel:
    """An identified arm (see the module docstring).

    Attributes
    ----------
    name : str
    arm : Arm
    drive_gains : tuple of float
    layout : LogLayout
    armature : bool
    base : BaseParameters
    fits : dict of str to FrictionFit
        ``"fsnn"`` and ``"linear"``.
    friction_spec : FrictionSpec
    fit_runs : list of dict
        Label, samples, payload and figures of each fit run.
    data_sha256 : str
    """

    name: str
    arm: Arm
    drive_gains: tuple[float, ...]
    layout: LogLayout
    armature: bool
    base: BaseParameters
    fits: dict[str, FrictionFit]
    friction_spec: FrictionSpec
    fit_runs: list[dict[str, Any]] = field(default_factory=list)
    data_sha256: str = ""
    filter_torque: bool = True

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, log order."""
        return self.arm.joint_names

    @property
    def physical(self) -> bool:
        """Whether the fits hold physically consistent standard parameters."""
        return all(f.standard is not None for f in self.fits.values())

    @property
    def n_base(self) -> int:
        """Number of base parameters."""
        return len(self.base.index)

    def base_table(self, kind: str = "fsnn") -> list[dict[str, Any]]:
        """Base parameters with standard deviations (and relative %)."""
        fit = self.fits[kind]
        out = []
        for i, name in enumerate(self.base.names):
            val, sd = float(fit.theta[i]), float(fit.std[i])
            out.append({"name": name, "value": val, "std": sd,
                        "rel_std_percent": 100.0 * sd / abs(val) if val != 0 else None,
                        "definition": self.base.describe(i)})
        return out

    def friction_weights(self, kind: str = "fsnn") -> list[NDArray[np.float64]]:
        """Each joint's friction weights."""
        return self.fits[kind].split(self.n_base)[1]

    def friction_curve(self, joint: int, v: NDArray[np.float64], kind: str = "fsnn") -> NDArray[np.float64]:
        """Friction torque (N m) of ``joint`` at velocities ``v`` (rad/s)."""
        fit = self.fits[kind]
        return fit.friction[joint].curve(self.friction_weights(kind)[joint], np.asarray(v, dtype=np.float64))

    def joint_compensator(self, joint: int | str, kind: str = "fsnn") -> Any:
        """One joint's friction as a fitted :class:`~fsnn_toolbox.model.FSNNRegressor` (inputs: the
        joint velocity, then the velocity again as the viscous term, which the fit always
        includes, shaped or not; a model file without a viscous column gives the velocity
        alone), for the C exporter.

        The regressor is fitted on 2001 points of the model's own steady sliding curve
        (:meth:`friction_curve`: a pre-sliding state at ``sgn(v)``, a load-dependent term at
        zero load) with the same basis, so it reproduces that curve to rounding (checked; a
        mismatch over 1e-9 of the curve's range is an error).  The stick band is not part of it: below ``stick_velocity`` the
        compensator gives the curve's sliding value (a feed-forward should fade out there).

        Parameters
        ----------
        joint : int or str
            Index (log order) or name.
        kind : {"fsnn"}
            Only the FSNN friction exports (the linear one has no basis).

        Returns
        -------
        FSNNRegressor
        """
        from ..errors import ParameterError
        from ..model.fsnn import FSNNRegressor

        names = list(self.joint_names)
        j = names.index(joint) if isinstance(joint, str) and joint in names else joint
        if not isinstance(j, int) or not 0 <= j < len(names):
            raise ParameterError(f"no joint {joint!r} in the model (joints: {names})")
        fr = self.fits[kind].friction[j]
        if fr.basis is None or fr.position_harmonics:
            raise ParameterError(f"joint {names[j]}: only a velocity FSNN friction exports to C")
        b = fr.basis
        lo, hi = b.domain[0]
        v = np.linspace(lo, hi, 2001)
        v = v[np.abs(v) >= fr.stick_velocity]
        y = self.friction_curve(j, v, kind)
        est = FSNNRegressor(b.n_harmonics[0], domain=list(b.domain), base_frequency=list(b.base_frequency),
                            jump=[0] if b.jump else [], jump_kind=b.jump_kind,
                            stribeck_velocity=b.stribeck_velocity[0] if b.stribeck_velocity else None,
                            n_linear=int(fr.viscous),
                            input_names=[f"{names[j]}_v", *([f"{names[j]}_v_viscous"] if fr.viscous else [])])
        X = np.column_stack([v, v]) if fr.viscous else v[:, None]
        est.fit(X, y)
        err = float(np.max(np.abs(est.predict(X) - y)))
        if err > 1e-9 * max(float(np.ptp(y)), 1.0):
            raise ParameterError(f"joint {names[j]}: the compensator differs from the curve by {err:.3g} N m")
        return est

    def read_log(self, path: str | os.PathLike[str], *, payload_mass: float = 0.0,
                 payload_com: Sequence[float] = (0.0, 0.0, 0.0)) -> RobotLog:
        """Read another run of this robot with the stored layout."""
        return read_robot_log(path, self.layout, n_joints=self.arm.n_joints, drive_gains=self.drive_gains,
                              payload_mass=payload_mass, payload_com=payload_com)

    def predict(self, log: RobotLog) -> RobotPrediction:
        """Joint torques of ``log`` by both models (its payload as a load term)."""
        rr = RunRegressors.build(self.arm, log, armature=self.armature)
        tau = {}
        for k, fit in self.fits.items():
            X = design_matrix(rr, self.base, fit.friction, fit.payload_masses)
            tau[k] = X @ fit.theta + rr.payload
        return RobotPrediction(log, tau, self.joint_names)

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """The model file's content."""
        return {
            "schema_version": SCHEMA_VERSION, "kind": "fsnn_toolbox.robot", "toolbox_version": __version__,
            "name": self.name, "joints": list(self.joint_names), "urdf": self.arm.urdf_text,
            "urdf_label": self.arm.label, "flange": self.arm.flange,
            "drive_gains": list(self.drive_gains), "layout": self.layout.to_dict(), "armature": self.armature,
            "filter_torque": self.filter_torque,
            "base": {"index": list(self.base.index), "names": list(self.base.names),
                     "dependent": list(self.base.dependent), "grouping": self.base.grouping.tolist()},
            "friction_spec": {"n_harmonics": list(self.friction_spec.n_harmonics),
                              "ridge": list(self.friction_spec.ridge), "jump": self.friction_spec.jump,
                              "stribeck_velocity": self.friction_spec.stribeck_velocity,
                              "stick_velocity": self.friction_spec.stick_velocity,
                              "position_harmonics": self.friction_spec.position_harmonics,
                              "folds": self.friction_spec.folds, "shape": self.friction_spec.shape,
                              "presliding": [list(c) for c in self.friction_spec.presliding],
                              "load": list(self.friction_spec.load)},
            "models": {k: {"theta": f.theta.tolist(), "std": f.std.tolist(), "n_harmonics": f.n_harmonics,
                           "standard": None if f.standard is None else f.standard.tolist(),
                           "payload_masses": list(f.payload_masses), "presliding": list(f.presliding),
                           "load": f.load,
                           "ridge": f.ridge, "cv": f.cv, "joint_sigma": f.joint_sigma.tolist(),
                           "friction": [fr.to_dict() for fr in f.friction]} for k, f in self.fits.items()},
            "fit_runs": self.fit_runs, "data_sha256": self.data_sha256,
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model file atomically."""
        from .._files import write_text_atomic

        write_text_atomic(path, json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")

    @classmethod
    def from_dict(cls, d: dict[str, Any], label: str = "model") -> RobotModel:
        """Rebuild from :meth:`to_dict` output.

        Raises
        ------
        ModelFileError
            Not a robot model file, an unknown version, or a malformed field.
        """
        if not isinstance(d, dict) or d.get("kind") != "fsnn_toolbox.robot":
            raise ModelFileError(f"{label}: not a robot model file (fsnn robot fit writes one)")
        if d.get("schema_version") != SCHEMA_VERSION:
            raise ModelFileError(f"{label}: robot model schema_version {d.get('schema_version')!r} is not "
                                 f"supported (this toolbox reads {SCHEMA_VERSION})")
        try:
            arm = Arm(d["urdf"], d.get("urdf_label", label), joints=d["joints"], flange=d.get("flange"))
            b = d["base"]
            nb = len(b["index"])
            base = BaseParameters(tuple(int(i) for i in b["index"]), tuple(b["names"]),
                                  np.asarray(b["grouping"], dtype=np.float64).reshape(nb, len(b["dependent"])),
                                  tuple(int(i) for i in b["dependent"]))
            allnames = [*arm.param_names, *(f"{j}.armature" for j in arm.joint_names)]
            object.__setattr__(base, "_all_names", tuple(allnames))
            fs = d["friction_spec"]
            fspec = FrictionSpec(n_harmonics=tuple(fs["n_harmonics"]),
                                 ridge=tuple(fs["ridge"]), jump=fs["jump"],
                                 stribeck_velocity=fs["stribeck_velocity"], stick_velocity=fs["stick_velocity"],
                                 position_harmonics=fs["position_harmonics"], folds=fs["folds"],
                                 shape=fs.get("shape"),
                                 presliding=presliding_candidates(fs.get("presliding", [0.0])) or ((),),
                                 load=tuple(bool(x) for x in fs.get("load", [False])))
            fits = {}
            for k, m in d["models"].items():
                fr = [JointFriction.from_dict(x) for x in m["friction"]]
                theta = np.asarray(m["theta"], dtype=np.float64)
                pm = tuple(float(x) for x in m.get("payload_masses", []))
                if theta.size != nb + sum(f.n_features for f in fr) + 3 * len(pm) or len(fr) != arm.n_joints:
                    raise ModelFileError(f"{label}: models.{k}: {theta.size} weights do not match its "
                                         "base parameters and friction bases")
                std_p = m.get("standard")
                if std_p is not None and len(std_p) != 11 * arm.n_joints:
                    raise ModelFileError(f"{label}: models.{k}.standard must hold {11 * arm.n_joints} numbers")
                fits[k] = FrictionFit(k, fr, theta, np.asarray(m["std"], dtype=np.float64), m["n_harmonics"],
                                      float(m["ridge"]), m.get("cv", []),
                                      np.asarray(m.get("joint_sigma", []), dtype=np.float64),
                                      None if std_p is None else np.asarray(std_p, dtype=np.float64), pm,
                                      (presliding_candidates([m.get("presliding", 0.0)]) or ((),))[0],
                                      bool(m.get("load", False)))
            if set(fits) != set(MODEL_KINDS):
                raise ModelFileError(f"{label}: models must be {list(MODEL_KINDS)}, got {sorted(fits)}")
            return cls(name=str(d["name"]), arm=arm, drive_gains=tuple(float(g) for g in d["drive_gains"]),
                       layout=LogLayout.from_dict(d["layout"]), armature=bool(d["armature"]), base=base,
                       fits=fits, friction_spec=fspec, fit_runs=list(d.get("fit_runs", [])),
                       data_sha256=str(d.get("data_sha256", "")), filter_torque=bool(d.get("filter_torque", True)))
        except ModelFileError:
            raise
        except ConfigError as exc:  # the stored URDF or layout refused by the arm's checks
            raise ModelFileError(f"{label}: {exc}") from None
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ModelFileError(f"{label}: malformed robot model file ({type(exc).__name__}: {exc})") from None


def load_robot_model(path: str | os.PathLike[str]) -> RobotModel:
    """Read a robot model file written by :meth:`RobotModel.save`.

    Raises
    ------
    ModelFileError
        Not JSON, not a robot model, an unknown schema version, or malformed.
    """
    from .spec import read_text_input

    p = Path(path)
    text = read_text_input(p, "model file", ModelFileError)
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{p}: not JSON ({exc})") from None
    return RobotModel.from_dict(d, str(p))


def fit_robot(spec: RobotSpec, *, logs: Sequence[RobotLog] | None = None,
              progress: Callable[[str], None] | None = None) -> RobotModel:
    """Identify an arm from the runs of a robot spec.

    Parameters
    ----------
    spec : RobotSpec
    logs : sequence of RobotLog, optional
        Already-read runs (default: read ``spec.runs``).
    progress : callable, optional
        Called with one line per stage (the CLI prints them on stderr).

    Returns
    -------
    RobotModel
        Both friction models (``fsnn`` and the ``linear`` baseline), each with its
        cross-validated choices.
    """
    arm = Arm.from_urdf(spec.urdf, joints=spec.joints, flange=spec.flange)
    if any(r.payload_mass > 0 for r in spec.runs) and arm.flange is None:
        arm.payload_params(1.0)  # raises the one message: the URDF has no flange frame for the payload
    say = progress or (lambda _m: None)
    if logs is None:
        logs = [read_robot_log(r.path, spec.layout, n_joints=arm.n_joints, drive_gains=spec.drive_gains,
                               payload_mass=r.payload_mass, payload_com=r.payload_com, label=r.label)
                for r in spec.runs]
    runs = [RunRegressors.build(arm, lg, armature=spec.armature) for lg in logs]
    # the first line once the input is read (a bad input stays a one-line error)
    say(f"{len(logs)} run(s), {sum(lg.n_samples for lg in logs)} samples of {arm.n_joints} joints")
    names = [*arm.param_names, *(f"{j}.armature" for j in arm.joint_names)]
    base = base_parameters(np.concatenate([rr.W.reshape(-1, rr.W.shape[2]) for rr in runs]), names)
    fits = {}
    kinds = ("fsnn", "linear")
    payloads = sorted({r.payload_mass for r in logs if r.payload_mass > 0}) if spec.payload == "identify" else []
    for k in kinds:
        fsp = spec.friction
        n_cand = len(fsp.ridge) * (len(fsp.n_harmonics) * len(set(fsp.presliding)) * len(set(fsp.load))
                                   if k == "fsnn" else 1)
        say(f"{k} friction: {n_cand} candidate(s) x {spec.friction.folds} folds"
            + (" (shape-constrained QPs)" if k == "fsnn" and spec.friction.shape else ""))
        fits[k] = fit_friction_model(k, runs, base, spec.friction, arm.joint_names, filtered=spec.filter_torque,
                                     payloads=payloads)
        if spec.physical:
            from .idim import make_physical

            say(f"{k} friction: physically consistent solve (IPOPT)")
            fits[k] = make_physical(fits[k], runs, base, arm.nominal_params(), filtered=spec.filter_torque)
    model = RobotModel(name=spec.name, arm=arm, drive_gains=spec.drive_gains, layout=spec.layout,
                       armature=spec.armature, base=base, fits=fits, friction_spec=spec.friction,
                       data_sha256=data_hash(logs), filter_torque=spec.filter_torque)
    for lg in logs:
        pred = model.predict(lg)
        f = pred.figures()
        model.fit_runs.append({"log": lg.label, "n_samples": lg.n_samples, "payload_mass": lg.payload_mass,
                               "rel_err_percent": f["fsnn"]["rel_err_percent"],
                               "baseline_rel_err_percent": f["linear"]["rel_err_percent"]})
    return model
