"""Scenarios: one closed-loop study (plant, friction, reference, controller, law, time
base, logging) as a dataclass and as a TOML file.

A scenario file has the tables ``[plant] [friction] [reference] [disturbance]
[controller] [law] [time] [initial] [metrics]`` and the top-level keys ``name`` and
``description``.  Unknown keys are errors (:class:`~fsnn_toolbox.errors.ConfigError`
naming the key and listing the allowed ones).  The paper's scenarios ship in
``fsnn_toolbox/sim/scenarios/``.
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from .._config import Dialect, validate, validate_table
from .._inputs import CONFIG_MAX_BYTES, regular_input
from .._names import check_name, name_from_stem
from .._parse import loads_toml
from ..errors import ConfigError
from .controllers import Controller
from .convergence import CONVERGENCE_KEYS
from .friction import FrictionModel, friction_from_dict
from .laws import WeightLaw
from .plant import Plant
from .schema import TIME_MODES, WINDOW_KEYS, ScenarioFile
from .signals import Signal

__all__ = ["TimeBase", "Scenario", "load_scenario", "scenario_from_dict", "builtin_scenarios",
           "TIME_MODES"]



@dataclass(frozen=True)
class TimeBase:
    """Time grid of a run.

    Parameters
    ----------
    duration : float
        Simulated time, s.
    step : float
        Integration step ``h``, s (continuous: the controller and the adaptation are
        evaluated every step).
    mode : {"continuous", "sampled", "rk4"}
        ``continuous``: exact plant step per ``h`` with the controller's velocity
        feedback inside it; ``sampled``: period ``sample_period``, zero-order hold;
        ``rk4``: classical RK4 of the whole loop (smooth friction only).
    sample_period : float, optional
        ``T`` of the sampled controller (a multiple of ``step``).
    log_interval : float
        Logging interval, s (a multiple of ``step``; also of ``sample_period``).
    substeps : int, optional
        Sub-steps per ``step``: of the plant (Stribeck, tanh, LuGre) in continuous and
        sampled mode, of the whole loop in ``rk4`` mode.  Default automatic: from the
        loop's fastest eigenvalue (friction slope, velocity feedback, adaptation; see
        :func:`~fsnn_toolbox.sim.simulator.rk4_eigenvalue`).  A given count that leaves an
        RK4 (sub-)step unstable (``h_sub |lambda| > 2.6``) is refused, naming a stable one.
    """

    duration: float = 10.0
    step: float = 1e-4
    mode: str = "continuous"
    sample_period: float | None = None
    log_interval: float = 0.01
    substeps: int | None = None

    def __post_init__(self) -> None:
        def bad(key: str, expected: str, got: object) -> ConfigError:
            return ConfigError(f"time.{key} must be {expected}, got {got!r}")

        if self.mode not in TIME_MODES:
            raise bad("mode", f"one of {list(TIME_MODES)}", self.mode)
        for key in ("duration", "step", "log_interval"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise bad(key, "a number > 0 (s)", v)
        if self.mode == "sampled":
            if self.sample_period is None:
                raise ConfigError("time.sample_period is required when time.mode = 'sampled'")
            if not self.sample_period > 0:
                raise bad("sample_period", "a number > 0 (s)", self.sample_period)
            self._multiple("sample_period", self.sample_period, self.step)
        elif self.sample_period is not None:
            raise ConfigError(f"time.sample_period is only used with mode 'sampled' (mode is {self.mode!r})")
        self._multiple("log_interval", self.log_interval, self.step)
        self._multiple("duration", self.duration, self.log_interval)
        if self.substeps is not None and not (isinstance(self.substeps, int) and 1 <= self.substeps <= 100000):
            raise bad("substeps", "an int in [1, 100000]", self.substeps)
        if self.n_steps > 2_000_000_000:
            raise ConfigError(f"time: {self.n_steps} steps is too many (duration / step)")

    @staticmethod
    def _multiple(key: str, value: float, unit: float) -> None:
        n = value / unit
        if not n <= 1e15:  # also inf and nan: round() would overflow
            raise ConfigError(f"time.{key} = {value!r} is more than 1e15 times {unit!r} s")
        if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 1:
            raise ConfigError(f"time.{key} = {value!r} must be a whole multiple of {unit!r} s")

    @property
    def n_steps(self) -> int:
        """Integration steps."""
        return int(round(self.duration / self.step))

    @property
    def log_every(self) -> int:
        """Steps per logged row."""
        return int(round(self.log_interval / self.step))

    @property
    def steps_per_sample(self) -> int:
        """Steps per controller sample (1 unless sampled)."""
        return 1 if self.sample_period is None else int(round(self.sample_period / self.step))

    def to_dict(self) -> dict[str, Any]:
        """Scenario-table form."""
        return {k: v for k, v in self.__dict__.items() if v is not None}


@dataclass(frozen=True)
class Scenario:
    """One closed-loop study.

    Parameters
    ----------
    plant : Plant
    reference : Signal
        ``q_d(t)``, rad.
    controller : Controller
    law : WeightLaw
    time : TimeBase
    disturbance : Signal
        Torque ``d(t)`` added at the plant input, N m.
    initial : dict
        ``{"q": rad, "q_dot": rad/s, "z": LuGre bristle state}``.
    metrics : dict
        ``{"first_window": s, "last_window": s}`` for the RMS metrics, and optionally the
        weights-convergence criterion's ``reference_period`` (s), ``weights_tol``,
        ``error_tol``, ``min_periods`` (:mod:`~fsnn_toolbox.sim.convergence`).
    name, description : str
    replay : ReplaySpec, optional
        Measured columns of the log the run is compared with (``[replay]``,
        :mod:`~fsnn_toolbox.sim.replay`).
    """

    plant: Plant
    reference: Signal = field(default_factory=Signal)
    controller: Controller = field(default_factory=Controller)
    law: WeightLaw = field(default_factory=WeightLaw)
    time: TimeBase = field(default_factory=TimeBase)
    disturbance: Signal = field(default_factory=Signal)
    initial: dict[str, float] = field(default_factory=lambda: {"q": 0.0, "q_dot": 0.0, "z": 0.0})
    metrics: dict[str, float] = field(default_factory=lambda: {"first_window": 5.0, "last_window": 5.0})
    name: str = "scenario"
    description: str = ""
    replay: Any = None

    def to_dict(self) -> dict[str, Any]:
        """The scenario-file form (round-trips through :func:`scenario_from_dict`)."""
        fr = self.plant.friction
        return {
            "name": self.name,
            "description": self.description,
            "plant": self.plant.to_dict(),
            **({} if self.plant.model is not None else
               {"friction": {"model": "none"} if fr is None else fr.to_dict()}),
            "reference": self.reference.to_dict(),
            "disturbance": self.disturbance.to_dict(),
            "controller": self.controller.to_dict(),
            "law": self.law.to_dict(),
            "time": self.time.to_dict(),
            "initial": dict(self.initial),
            "metrics": dict(self.metrics),
            **({} if self.replay is None else {"replay": self.replay.to_dict()}),
        }

    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A copy with keys replaced (validated as a scenario file would be).

        Only the tables that the overrides touch are validated and rebuilt (and the checks
        that involve them run again); the other parts are shared with this scenario, so a
        sweep run does not re-read the model or log files the scenario names.

        Parameters
        ----------
        overrides : dict
            Dotted keys to values, e.g. ``{"controller.kv": 3, "friction.fc": 5}``; a
            table name replaces the whole table (``{"friction": {"model": "none"}}``).

        Returns
        -------
        Scenario
        """
        parts = self.to_dict()
        changed: dict[str, Any] = {}
        for key, value in overrides.items():
            path = key.split(".")
            if len(path) == 1:
                changed[key] = value
                continue
            if path[0] not in changed:
                if path[0] not in parts or not isinstance(parts[path[0]], dict):
                    raise self._no_table(key, path[0])
                # a table's own keys are replaced, deeper ones edited in place: copy as deep
                changed[path[0]] = (dict(parts[path[0]]) if len(path) == 2
                                    else copy.deepcopy(parts[path[0]]))
            node = changed[path[0]]
            if not isinstance(node, dict):
                raise self._no_table(key, path[0])
            for p in path[1:-1]:
                if p not in node or not isinstance(node[p], dict):
                    raise self._no_table(key, p)
                node = node[p]
            node[path[-1]] = value
        return _build({**parts, **changed}, f"{self.name} (overridden)", self, frozenset(changed))

    def _no_table(self, key: str, p: str) -> ConfigError:
        tables = sorted(k for k, v in self.to_dict().items() if isinstance(v, dict))
        return ConfigError(f"override {key!r}: no table {p!r} (tables: {tables})")


#: the controller keys that decide its FSNN basis (and the initial weights checked against it)
_BASIS_KEYS = ("kind", "inputs", "domains", "base_frequency", "n_harmonics", "form", "jump", "jump_kind",
               "stribeck_velocity", "initial_weights")


#: controller keys a kind does not use (given, they are refused rather than ignored)
_IDLE_KEYS = {
    "cascade": ("kd", "lam", "inertia_estimate", "damping_estimate"),
    "cascade_fsnn": ("kd", "inertia_estimate", "damping_estimate"),
    "pid": ("kv", "lam", "gain"),
}


def _same_basis(a: Controller, b: Controller) -> bool:
    return all(getattr(a, k) == getattr(b, k) for k in _BASIS_KEYS)


def _given(doc: Any, table: str) -> dict[str, Any]:
    t = getattr(doc, table)
    return {} if t is None else t.given()


def scenario_from_dict(d: dict[str, Any], source: str = "scenario") -> Scenario:
    """Build a :class:`Scenario` from its dict (scenario-file) form.

    Parameters
    ----------
    d : dict
        The parsed TOML document.
    source : str
        Its name in messages (the file path).

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        On an unknown key or a bad value, naming ``source`` and the key.
    """
    return _build(d, source, None, frozenset())


def _build(d: dict[str, Any], src: str, old: Scenario | None, changed: frozenset[str]) -> Scenario:
    """The scenario of document ``d``; with ``old``, the parts whose tables are not in
    ``changed`` are taken from ``old`` instead of being validated and built again."""
    if not isinstance(d, dict):
        raise ConfigError(f"{src}: a scenario must be a table")

    def new(*tables: str) -> bool:
        return old is None or any(t in changed for t in tables)

    if old is None:
        doc = validate(ScenarioFile, d, Dialect(src))
    else:  # only the tables that changed (and the plant, which takes the friction)
        unknown = sorted(set(changed) - set(ScenarioFile.model_fields))
        if unknown:
            raise ConfigError(Dialect(src).unknown("", unknown, list(ScenarioFile.model_fields)))
        tables = {*changed, "plant"} if "friction" in changed else changed
        doc = SimpleNamespace(**{
            k: validate_table(ScenarioFile, k, d[k], Dialect(src)) if k in tables and k in d else None
            for k in ScenarioFile.model_fields if k not in ("name", "description")})
    base = Path(src).parent if src.endswith(".toml") else None
    if new("plant", "friction"):
        pt = _given(doc, "plant")
        if "inertia" not in pt and "model" not in pt:
            raise ConfigError(f"{src}: plant.inertia is required (kg m^2), or plant.model (a fitted model file)")
        try:
            friction: FrictionModel | None = friction_from_dict(d.get("friction", {"model": "none"}), "friction")
        except ConfigError as exc:
            raise ConfigError(f"{src}: {exc}") from None
    try:
        if not new("plant", "friction"):
            plant = old.plant  # type: ignore[union-attr]
        elif "model" in pt:
            from .modelplant import plant_from_model

            mp = Path(pt["model"])
            if not mp.is_absolute() and base is not None:
                mp = base / mp
            given = {k: v for k, v in pt.items() if k != "model"}
            plant = plant_from_model(mp, given, friction if "friction" in d else None, "friction" in d)
        else:
            plant = Plant(inertia=pt["inertia"], damping=pt.get("damping", 0.0), friction=friction,
                          normal_force=pt.get("normal_force", 1.0), torque_limit=pt.get("torque_limit", math.inf))
        ref = (Signal.from_dict(d.get("reference", {"kind": "none"}), "reference", base) if new("reference")
               else old.reference)  # type: ignore[union-attr]
        dist = (Signal.from_dict(d.get("disturbance", {"kind": "none"}), "disturbance", base)
                if new("disturbance") else old.disturbance)  # type: ignore[union-attr]
    except ConfigError as exc:
        raise ConfigError(f"{src}: {exc}") from None
    except ValueError as exc:
        raise ConfigError(f"{src}: plant: {exc}") from None
    ckw = _given(doc, "controller")
    if new("controller") and "initial_model" in ckw:
        from .warmstart import controller_from_model

        if "initial_weights" in ckw:
            raise ConfigError(f"{src}: controller.initial_model and controller.initial_weights exclude each other")
        mp = Path(ckw["initial_model"])
        if not mp.is_absolute() and base is not None:
            mp = base / mp
        ckw = controller_from_model(mp, ckw, src)
    initial = ({"q": 0.0, "q_dot": 0.0, "z": 0.0, **_given(doc, "initial")} if new("initial")
               else old.initial)  # type: ignore[union-attr]
    if new("metrics"):
        mt = _given(doc, "metrics")
        metrics = {k: mt.get(k, 5.0) for k in WINDOW_KEYS}
        for k in CONVERGENCE_KEYS:  # the convergence criterion's tolerances (sim/convergence.py)
            if k in mt:
                if not (mt[k] is not None and math.isfinite(mt[k]) and mt[k] > 0):
                    raise ConfigError(f"{src}: metrics.{k} must be a number > 0, got {d['metrics'][k]!r}")
                metrics[k] = mt[k]
    else:
        metrics = old.metrics  # type: ignore[union-attr]
    # the name becomes an output file name (DIR/<name>.csv): one safe path component
    name = (check_name(d["name"], "name", src) if "name" in d
            else name_from_stem(Path(src).stem, "scenario") if src.endswith(".toml") else "scenario")
    desc = d.get("description", "")
    if not isinstance(desc, str):
        raise ConfigError(f"{src}: name and description must be strings")
    if new("controller"):
        idle = [k for k in _IDLE_KEYS.get(str(ckw.get("kind", "")), ()) if k in _given(doc, "controller")]
        if idle:
            raise ConfigError(f"{src}: controller.{idle[0]} does nothing for kind {ckw.get('kind')!r} "
                              "(remove it)")
    try:
        controller = Controller(**ckw) if new("controller") else old.controller  # type: ignore[union-attr]
        law = WeightLaw(**_given(doc, "law")) if new("law") else old.law  # type: ignore[union-attr]
        time = TimeBase(**_given(doc, "time")) if new("time") else old.time  # type: ignore[union-attr]
    except ConfigError as exc:
        raise ConfigError(f"{src}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{src}: {exc}") from None
    if new("reference", "disturbance", "time"):
        for where, sig in (("reference", ref), ("disturbance", dist)):
            if sig.data is not None and time.duration > sig.duration * (1 + 1e-9) + 1e-12:
                lo, hi = sig.data.source_span
                raise ConfigError(f"{src}: the run (time.duration = {time.duration:g} s) is longer than "
                                  f"{where}.file {sig.params['file']} ({sig.params['time']} from {lo:g} to "
                                  f"{hi:g} s: {sig.duration:g} s)")
    for k in WINDOW_KEYS if new("metrics") else ():  # the windows (the convergence keys are checked above)
        v = metrics[k]
        if v is None or not v > 0:
            raise ConfigError(f"{src}: metrics.{k} must be a window length > 0 s, got {v!r}")
        # a window given in the file that is longer than the run would silently be the whole
        # run (defaults, and windows carried through overrides, are clipped as before)
        if k in mt and src.endswith(".toml") and v > time.duration * (1 + 1e-9):
            raise ConfigError(f"{src}: metrics.{k} = {v:g} s is longer than the run "
                              f"(time.duration = {time.duration:g} s)")
    replay = None if old is None else old.replay
    if new("replay", "reference", "disturbance"):
        replay = None
        if "replay" in d:
            from .replay import ReplaySpec

            try:
                replay = ReplaySpec.from_dict(d["replay"], ref.params if ref.kind == "log" else {}, base,
                                              disturbance_kind=dist.kind)
            except ConfigError as exc:
                raise ConfigError(f"{src}: {exc}") from None
    sc = Scenario(plant, ref, controller, law, time, dist, initial, metrics, name, desc, replay)
    if controller.has_fsnn and (old is None or "reference" in changed
                                or not _same_basis(controller, old.controller)):
        try:
            basis = controller.build_basis(ref.bounds())
        except (ConfigError, ValueError) as exc:
            raise ConfigError(f"{src}: {exc}") from None
        assert basis is not None
        iw = controller.initial_weights
        if iw is not None and len(iw) != basis.n_neurons:
            raise ConfigError(f"{src}: controller.initial_weights has {len(iw)} values but the basis has "
                              f"{basis.n_neurons} neurons")
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file (or the name of a built-in one, e.g. ``"paper_n2"``).

    Parameters
    ----------
    path : str or Path
        The file, or the name of a shipped scenario (:func:`builtin_scenarios`).

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        On a TOML syntax error or a bad key/value (names the file and the key).
    """
    p = Path(path)
    if not p.exists() and not str(path).endswith(".toml"):
        builtin = builtin_scenarios()
        if str(path) in builtin:
            p = builtin[str(path)]
    try:
        text = regular_input(p, max_bytes=CONFIG_MAX_BYTES).read_text(encoding="utf-8")  # a stream: read once, capped
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file") from None
    try:
        data = loads_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None
    return scenario_from_dict(data, source=str(p))


def builtin_scenarios() -> dict[str, Path]:
    """Name -> path of the scenario files shipped with the toolbox."""
    root = resources.files("fsnn_toolbox.sim").joinpath("scenarios")
    out: dict[str, Path] = {}
    for entry in root.iterdir():
        if entry.name.endswith(".toml"):
            out[entry.name[:-5]] = Path(str(entry))
    return dict(sorted(out.items()))
