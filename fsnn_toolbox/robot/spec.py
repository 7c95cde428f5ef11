"""The robot spec (TOML): the arm, its drives, the log layout and the runs to fit on.

::

    [robot]
    name = "ur10e"
    urdf = "ur10e.urdf"                 # relative to the spec
    drive_gains = [10.0, 10.6956, 8.4566, 9.0029, 9.48, 10.1232]   # N m per A, URDF joint order
    flange = "tool0"                    # the frame a payload hangs on (default: tool0, flange, ...)
    [log]
    format = "csv"
    header = false
    time = 1                            # 1-based column numbers (or names with header = true)
    position = [2, 3, 4, 5, 6, 7]
    velocity = [8, 9, 10, 11, 12, 13]   # read and checked; v and a come from the position filter
    current = [14, 15, 16, 17, 18, 19]  # or torque = [...]
    resample = true                     # or a step in s; jittered stamps -> uniform grid
    [friction]                          # per joint: FSNN of the joint velocity + jump neuron, and
                                        # the linear viscous + Coulomb + offset baseline (both fitted)
    n_harmonics = [2, 3, 5, 8]          # candidates: chosen by cross-validation on the runs
    presliding = [0, 3e-4, 1e-3, 3e-3, [3e-4, 3e-3]]  # Dahl pre-sliding distances, rad (0: none;
                                        # a list: Maxwell-slip elements); CV candidates
    load = [false, true]                # a load-dependent Coulomb term; CV candidates
    [[run]]
    file = "ur-20_02_12-40sec_12harm.csv"
    [[run]]
    file = "ur-20_01_31-load.csv"
    payload_mass = 2.805                # kg at the flange

The schema is :class:`RobotFile` (pydantic, :mod:`fsnn_toolbox._config`); what needs the
URDF (joint count, flange frame) is checked when the arm is built.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field

from .._config import Dialect, OneOf, Table, validate
from .._inputs import CONFIG_MAX_BYTES, regular_input
from .._parse import loads_toml
from ..errors import ConfigError

__all__ = ["RobotSpec", "LogLayout", "RunSpec", "FrictionSpec", "RobotFile", "load_robot_spec",
           "robot_spec_from_dict", "JUMP_KINDS"]

JUMP_KINDS = ("sign", "stribeck", "none")

Column = int | str


class RobotTable(Table):
    name: Annotated[str, Field(description="a name")] = "robot"
    urdf: Annotated[str, Field(description="a URDF file (relative to the spec)")]
    joints: Annotated[list[str] | None, Field(description="a list of joint names of the URDF")] = None
    drive_gains: Annotated[list[float] | None, Field(description="a list of torque per current, N m/A")] = None
    flange: Annotated[str | None, Field(description="a frame name of the URDF")] = None
    armature: Annotated[bool, Field(description="true or false")] = True


class LogTable(Table):
    format: Annotated[str, OneOf(("csv",)), Field(description="'csv'")] = "csv"
    header: Annotated[bool, Field(description="true or false")] = False
    delimiter: Annotated[str, Field(description="one character", min_length=1, max_length=1)] = ","
    time: Annotated[Column, Field(description="a column (1-based number, or name with a header)")]
    position: Annotated[list[Column], Field(description="a list of columns, one per joint")]
    velocity: Annotated[list[Column] | None, Field(description="a list of columns, one per joint")] = None
    current: Annotated[list[Column] | None, Field(description="a list of columns, one per joint")] = None
    torque: Annotated[list[Column] | None, Field(description="a list of columns, one per joint")] = None
    resample: Annotated[bool | float, Field(description="true, false or a step in s")] = True
    cutoff: Annotated[float | None, Field(description="a low-pass cut-off in Hz", gt=0)] = None
    edge: Annotated[int | None, Field(description="an int >= 0 (samples dropped at each end)", ge=0)] = None


class FrictionTable(Table):
    n_harmonics: Annotated[int | list[int], Field(description="an int in [1, 30] or a list of candidates")] = \
        [2, 3, 5, 8]
    ridge: Annotated[float | list[float], Field(description="a number >= 0 or a list of candidates")] = \
        [1e-8, 1e-6, 1e-4]
    jump: Annotated[str, OneOf(JUMP_KINDS), Field(description=f"one of {list(JUMP_KINDS)}")] = "sign"
    stribeck_velocity: Annotated[float, Field(description="a velocity > 0, rad/s", gt=0)] = 0.05
    stick_velocity: Annotated[float, Field(description="a velocity >= 0, rad/s", ge=0)] = 0.01
    position_harmonics: Annotated[int, Field(description="an int in [0, 30]", ge=0, le=30)] = 0
    presliding: Annotated[float | list[float | list[float]], Field(
        description="a pre-sliding distance >= 0 in rad (0: no pre-sliding state) or a list of candidates, "
                    "each a distance or a list of distances (Maxwell-slip elements)")] = \
        [0.0, 3e-4, 1e-3, 3e-3, [3e-4, 3e-3]]
    load: Annotated[bool | list[bool], Field(
        description="true or false (a load-dependent Coulomb term), or a list of candidates")] = [False, True]
    folds: Annotated[int, Field(description="an int in [2, 20]", ge=2, le=20)] = 4
    shape: Annotated[str | None, Field(description="a shape spec such as 'physical,bias' "
                                       "(fsnn_toolbox.model.shape.ShapeSpec.parse)")] = None


class FitTable(Table):
    physical: Annotated[bool, Field(description="true or false")] = False
    payload: Annotated[str, OneOf(("known", "identify")), Field(description="'known' or 'identify'")] = "known"
    filter_torque: Annotated[bool, Field(description="true or false")] = True


class RunTable(Table):
    file: Annotated[str, Field(description="a log file (relative to the spec)")]
    label: Annotated[str | None, Field(description="a label")] = None
    payload_mass: Annotated[float, Field(description="a mass >= 0, kg", ge=0)] = 0.0
    payload_com: Annotated[list[float] | None, Field(description="3 numbers, m (flange frame)")] = None


class RobotFile(Table):
    """The schema of a robot spec file (``fsnn schema robot``): the tables of the module docstring.

    Unknown keys are refused; ``[friction]`` and ``[fit]`` are optional (their defaults), and
    ``[[run]]`` must list at least one log.
    """

    robot: RobotTable
    log: LogTable
    friction: FrictionTable | None = None
    fit: FitTable | None = None
    run: Annotated[list[RunTable], Field(description="a non-empty array of [[run]] tables", min_length=1)]


@dataclass(frozen=True)
class LogLayout:
    """Where each signal is in a robot log (0-based column indices or names).

    Attributes
    ----------
    header : bool
        Whether the first line names the columns.
    delimiter : str
    time, position, velocity, current, torque
        Columns; ``velocity`` may be empty; exactly one of ``current`` (A, times the drive
        gains) or ``torque`` (N m) is given.
    resample : float or bool
        ``True``: the median step; a float: that step in s; ``False``: keep the stamps.
    cutoff : float or None
        Low-pass cut-off of the derivative filter in Hz (default ``fs / 10``).
    edge : int or None
        Samples dropped at each end (default :func:`fsnn_toolbox.data.default_edge`).
    """

    header: bool
    delimiter: str
    time: Column
    position: tuple[Column, ...]
    velocity: tuple[Column, ...] = ()
    current: tuple[Column, ...] = ()
    torque: tuple[Column, ...] = ()
    resample: float | bool = True
    cutoff: float | None = None
    edge: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (as stored in a robot model file)."""
        return {"header": self.header, "delimiter": self.delimiter, "time": self.time,
                "position": list(self.position), "velocity": list(self.velocity),
                "current": list(self.current), "torque": list(self.torque),
                "resample": self.resample, "cutoff": self.cutoff, "edge": self.edge}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LogLayout:
        """Inverse of :meth:`to_dict`."""
        return cls(header=bool(d["header"]), delimiter=str(d["delimiter"]), time=d["time"],
                   position=tuple(d["position"]), velocity=tuple(d.get("velocity", ())),
                   current=tuple(d.get("current", ())), torque=tuple(d.get("torque", ())),
                   resample=d.get("resample", True), cutoff=d.get("cutoff"), edge=d.get("edge"))


@dataclass(frozen=True)
class RunSpec:
    """One logged run: the file and the payload at the flange (kg, centre of mass in m)."""

    path: Path
    label: str
    payload_mass: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class FrictionSpec:
    """Per-joint friction options (see the module docstring); list candidates are CV'd.

    Both friction models, the FSNN and the linear baseline, are always fitted with them.
    """

    n_harmonics: tuple[int, ...] = (2, 3, 5, 8)
    ridge: tuple[float, ...] = (1e-8, 1e-6, 1e-4)
    jump: str = "sign"
    stribeck_velocity: float = 0.05
    stick_velocity: float = 0.01
    position_harmonics: int = 0
    folds: int = 4
    shape: str | None = None
    presliding: tuple[tuple[float, ...], ...] = ((), (3e-4,), (1e-3,), (3e-3,), (3e-4, 3e-3))
    load: tuple[bool, ...] = (False, True)


@dataclass(frozen=True)
class RobotSpec:
    """A validated robot spec.

    Attributes
    ----------
    name : str
    urdf : Path
    joints : tuple of str
        Joint names in log order (empty: the URDF's order of its moving joints).
    drive_gains : tuple of float
        N m per A per joint (needed with ``current`` columns).
    flange : str or None
        The URDF frame a payload hangs on.
    armature : bool
        Identify a rotor inertia per joint.
    layout : LogLayout
    friction : FrictionSpec
    physical : bool
        Physically consistent rigid-body parameters (constrained least squares).
    filter_torque : bool
        Fit on the torque low-passed by the same zero-phase filter as the position.
    payload : {"known", "identify"}
        ``known``: each run's payload is the point mass at ``payload_com``; ``identify``: its
        first moment ``m c`` is identified too (3 weights per distinct payload mass).
    runs : tuple of RunSpec
    source : str
        The spec file.
    """

    name: str
    urdf: Path
    joints: tuple[str, ...]
    drive_gains: tuple[float, ...]
    flange: str | None
    armature: bool
    layout: LogLayout
    friction: FrictionSpec
    physical: bool
    filter_torque: bool
    runs: tuple[RunSpec, ...]
    source: str = field(default="robot.toml")
    payload: str = "known"


def _columns(src: str, key: str, cols: Any, header: bool) -> Any:
    """1-based column numbers -> 0-based; names kept (they need a header)."""
    def one(c: Any) -> Any:
        if isinstance(c, bool):
            raise ConfigError(f"{src}: log.{key} must be a column number or name, got {c!r}")
        if isinstance(c, int):
            if c < 1:
                raise ConfigError(f"{src}: log.{key}: column numbers are 1-based, got {c}")
            return c - 1
        if not header:
            raise ConfigError(f"{src}: log.{key}: column name {c!r} needs header = true "
                              "(a headerless log takes column numbers)")
        return c
    if isinstance(cols, list):
        return tuple(one(c) for c in cols)
    return one(cols)


def robot_spec_from_dict(d: dict[str, Any], source: str | os.PathLike[str] = "robot.toml") -> RobotSpec:
    """Validate a parsed robot spec (relative paths resolved against ``source``'s folder).

    Parameters
    ----------
    d : dict
        The parsed TOML.
    source : path-like
        The spec file (named in messages; its folder resolves relative paths).

    Returns
    -------
    RobotSpec

    Raises
    ------
    ConfigError
        Naming the file and the key.
    """
    src = str(source)
    base = Path(source).parent
    if not isinstance(d, dict):
        raise ConfigError(f"{src}: [top level] must be a table")
    doc = validate(RobotFile, d, Dialect(src))
    r, lg = doc.robot, doc.log
    urdf = (base / r.urdf) if not Path(r.urdf).is_absolute() else Path(r.urdf)
    if not urdf.is_file():
        raise ConfigError(f"{src}: robot.urdf {r.urdf!r}: no such file ({urdf})")
    n = len(lg.position)
    if n < 1:
        raise ConfigError(f"{src}: log.position must list one column per joint")
    for key in ("velocity", "current", "torque"):
        v = getattr(lg, key)
        if v is not None and len(v) != n:
            raise ConfigError(f"{src}: log.{key} has {len(v)} columns, log.position {n} "
                              "(one per joint)")
    if (lg.current is None) == (lg.torque is None):
        raise ConfigError(f"{src}: [log] needs exactly one of current (with robot.drive_gains) or torque")
    if lg.current is not None:
        if r.drive_gains is None:
            raise ConfigError(f"{src}: log.current needs robot.drive_gains (N m per A, one per joint)")
        if len(r.drive_gains) != n:
            raise ConfigError(f"{src}: robot.drive_gains has {len(r.drive_gains)} values, the log "
                              f"{n} joints")
        if not all(math.isfinite(g) and g != 0 for g in r.drive_gains):
            raise ConfigError(f"{src}: robot.drive_gains must be finite and non-zero, got {r.drive_gains}")
    if r.joints is not None and len(r.joints) != n:
        raise ConfigError(f"{src}: robot.joints names {len(r.joints)} joints, log.position {n}")
    rs = lg.resample
    if not isinstance(rs, bool) and not (math.isfinite(rs) and rs > 0):
        raise ConfigError(f"{src}: log.resample must be true, false or a step > 0 in s, got {rs!r}")
    layout = LogLayout(
        header=lg.header, delimiter=lg.delimiter, time=_columns(src, "time", lg.time, lg.header),
        position=_columns(src, "position", lg.position, lg.header),
        velocity=_columns(src, "velocity", lg.velocity or [], lg.header),
        current=_columns(src, "current", lg.current or [], lg.header),
        torque=_columns(src, "torque", lg.torque or [], lg.header),
        resample=rs, cutoff=lg.cutoff, edge=lg.edge)
    fr = doc.friction or FrictionTable.model_validate({})
    nh = tuple(fr.n_harmonics) if isinstance(fr.n_harmonics, list) else (fr.n_harmonics,)
    if not nh or not all(1 <= h <= 30 for h in nh):
        raise ConfigError(f"{src}: friction.n_harmonics must be an int in [1, 30] or a non-empty list "
                          f"of them, got {fr.n_harmonics!r}")
    rg = tuple(float(x) for x in fr.ridge) if isinstance(fr.ridge, list) else (float(fr.ridge),)
    if not rg or not all(math.isfinite(x) and x >= 0 for x in rg):
        raise ConfigError(f"{src}: friction.ridge must be a number >= 0 or a non-empty list of them, "
                          f"got {fr.ridge!r}")
    ps = presliding_candidates(fr.presliding)
    if ps is None:
        raise ConfigError(f"{src}: friction.presliding must be a distance in [0, 1] rad or a non-empty list "
                          f"of candidates (each a distance or a list of distances), got {fr.presliding!r}")
    ld = tuple(bool(x) for x in fr.load) if isinstance(fr.load, list) else (bool(fr.load),)
    if not ld:
        raise ConfigError(f"{src}: friction.load must be true, false or a non-empty list of them")
    if fr.shape is not None:
        from ..model.shape import ShapeSpec

        try:
            ShapeSpec.parse(fr.shape)
        except ValueError as exc:
            raise ConfigError(f"{src}: friction.shape {fr.shape!r}: {exc}") from None
    friction = FrictionSpec(n_harmonics=nh, ridge=rg, jump=fr.jump,
                            stribeck_velocity=fr.stribeck_velocity, stick_velocity=fr.stick_velocity,
                            position_harmonics=fr.position_harmonics, folds=fr.folds, shape=fr.shape,
                            presliding=ps, load=ld)
    ft = doc.fit or FitTable.model_validate({})
    runs = []
    for i, rt in enumerate(doc.run):
        p = base / rt.file if not Path(rt.file).is_absolute() else Path(rt.file)
        if not p.is_file():
            raise ConfigError(f"{src}: run.{i}.file {rt.file!r}: no such file ({p})")
        com = (0.0, 0.0, 0.0)
        if rt.payload_com is not None:
            if len(rt.payload_com) != 3:
                raise ConfigError(f"{src}: run.{i}.payload_com must be 3 numbers (m, flange frame)")
            com = (float(rt.payload_com[0]), float(rt.payload_com[1]), float(rt.payload_com[2]))
        runs.append(RunSpec(path=p, label=rt.label or p.name, payload_mass=float(rt.payload_mass),
                            payload_com=com))
    return RobotSpec(name=r.name, urdf=urdf, joints=tuple(r.joints or ()),
                     drive_gains=tuple(float(g) for g in (r.drive_gains or ())), flange=r.flange,
                     armature=r.armature, layout=layout, friction=friction, physical=ft.physical,
                     filter_torque=ft.filter_torque, runs=tuple(runs), source=src,
                     payload=ft.payload)


def presliding_candidates(raw: Any) -> tuple[tuple[float, ...], ...] | None:
    """Pre-sliding candidates from a spec value: each a tuple of distances (0 dropped: a
    candidate ``0`` is no pre-sliding state); None when a distance is not in [0, 1] rad.

    Examples
    --------
    >>> presliding_candidates([0, 1e-3, [3e-4, 3e-3]])
    ((), (0.001,), (0.0003, 0.003))
    """
    cands = raw if isinstance(raw, list | tuple) else [raw]
    out = []
    for c in cands:
        xs = [float(x) for x in (c if isinstance(c, list | tuple) else [c])]
        if not all(math.isfinite(x) and 0 <= x <= 1 for x in xs):
            return None
        out.append(tuple(sorted(x for x in xs if x > 0)))
    return tuple(out) if out else None


def read_text_input(p: Path, what: str, error: type[Exception]) -> str:
    """The UTF-8 text of a small input file (a spec or a model file), capped in size.

    Parameters
    ----------
    p : Path
    what : str
        What the file is, for the message (``"robot spec"``, ``"model file"``).
    error : type of Exception
        Raised, with one line naming the file, when it is missing or not UTF-8 text.

    Returns
    -------
    str
    """
    try:
        return regular_input(p, max_bytes=CONFIG_MAX_BYTES).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{p}: no such {what}") from None
    except UnicodeDecodeError:
        raise error(f"{p}: not a UTF-8 text file") from None


def load_robot_spec(path: str | os.PathLike[str]) -> RobotSpec:
    """Read a robot spec TOML file.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    RobotSpec

    Raises
    ------
    ConfigError
        A missing file, a TOML syntax error or a bad key (naming the file and key).
    """
    p = Path(path)
    text = read_text_input(p, "robot spec", ConfigError)
    try:
        d = loads_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None
    return robot_spec_from_dict(d, source=p)
