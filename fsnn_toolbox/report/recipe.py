"""Study recipes: the TOML file that names a dataset, the fit, the gain checks and the
closed-loop runs of one report.

A recipe has the tables ``[report] [data] [fit] [checks] [closed_loop]`` and an array of
tables ``[[closed_loop.run]]``.  Paths are relative to the recipe file.  Unknown keys and
bad values raise :class:`~fsnn_toolbox.errors.ConfigError` naming the file and the key,
e.g. ``reports/x.toml: [fit].form must be one of 'product', 'tensor'; got 'radial'``.

Example (see ``reports/README.md`` for every key)::

    [report]
    name = "brake_wheel"
    title = "Brake wheel: FSNN friction model and PD + FSNN controller"

    [data]
    path = "../datasets/brake_wheel.csv"
    time = "t_s"
    truth = "friction_true_Nm"

    [fit]
    target = "friction_true_Nm"
    inputs = ["omega_rad_s"]
    n_harmonics = 5

    [checks]
    inertia = 0.003164
    kv = 2.0
    lam = 15.0

    [[closed_loop.run]]
    scenario = "paper_n2"
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._config import Dialect, validate
from .._inputs import CONFIG_MAX_BYTES, regular_input
from .._parse import loads_toml
from ..errors import ConfigError
from ..model.lr import DEFAULT_LEARNING_RATE_FRACTION
from .schema import BASELINE_MODELS, ClosedLoopTable, RecipeFile

__all__ = ["Recipe", "DataSpec", "FitSpec", "ChecksSpec", "RunSpec", "ClosedLoopSpec",
           "VerdictSpec", "load_recipe", "recipe_from_dict", "BASELINE_MODELS"]

_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")


@dataclass(frozen=True)
class DataSpec:
    """``[data]``: the CSV log and how to load it.

    Attributes
    ----------
    path : Path or None
        The log (resolved against the recipe's folder); None when ``scenario`` is given.
    scenario : str or None
        Instead of a log: a scenario (built-in name or path) whose simulated signals are
        the data (``t, q, q_dot, q_d, q_d_dot, e, tau, friction, ...``; time column ``t``).
    scenario_duration : float or None
        Replaces that scenario's duration (s).
    time, position : str or None
        Time column (s) and position column (derive ``velocity``/``acceleration``).
    cutoff : float or None
        Low-pass cut-off of the derivation, Hz.
    edge : int or None
        Samples dropped at each end after derivation.
    decimate : int
        Keep every ``decimate``-th sample.
    units : dict
        Column -> unit text (shown in the report).
    velocity : str or None
        Column used as the velocity axis of friction plots (default: first fit input).
    truth : str or None
        Column of the true friction (synthetic logs), plotted beside the fit.
    """

    path: Path | None
    time: str | None = None
    position: str | None = None
    cutoff: float | None = None
    edge: int | None = None
    decimate: int = 1
    units: dict[str, str] = field(default_factory=dict)
    velocity: str | None = None
    truth: str | None = None
    scenario: str | None = None
    scenario_duration: float | None = None


@dataclass(frozen=True)
class FitSpec:
    """``[fit]``: options of :func:`fsnn_toolbox.model.workflow.fit_log`.

    Attributes
    ----------
    target : str
        Friction (or force/torque) column, N m or N.
    inputs : list of str
        Basis inputs.
    linear : list of str
        Linear regressors beside the FSNN (e.g. ``acceleration``).
    n_harmonics : int or list of int
        ``N`` per input.
    form : {"product", "tensor"}
    method : {"lstsq", "delta"}
        Method of the reported fit.  The delta rule's learning curve is always computed
        with a second fit by ``method="delta"``.
    jump : list of str
        Inputs with a jump neuron.
    jump_kind : {"sign", "stribeck"}
    ridge : float
        Ridge penalty of least squares.
    valid_fraction : float
        Last fraction of the log held back for validation, in [0, 0.9].
    exclude_below : float or None
        Drop samples with ``|first input| < exclude_below``.
    exclude_transitions : float or None
        Drop samples within ``+-exclude_transitions`` s of a stick/slip transition (of the
        first input; needs ``[data].time``).
    stick_velocity : float or None
        Stuck band ``|velocity| < stick_velocity`` of the transitions and of the slipping
        samples that ``fit_quality`` judges (default 2 % of the largest ``|velocity|``).
    stick_band : {"events"} or None
        The two-stage fit (:func:`fsnn_toolbox.model.workflow.fit_log`'s ``stick_band``):
        the inertia on the sliding samples, the friction on every sample but the stuck
        intervals, the static band from the breakaway events.
    min_stuck : float or None
        Shortest stuck interval of an event, s.
    curve_input : str or None
        With ``stick_band``: the column stage 2 fits the friction curve on (a measured
        velocity; :func:`fsnn_toolbox.model.workflow.fit_log`'s ``curve_input``).
    learning_rate_fraction : float
        Delta-rule rate as a fraction of ``eta_max_sample`` (the paper: 0.25).
    delta_epochs : int
        Epochs of the delta-rule fit.
    random_state : int
        Seed of the delta rule's shuffling.
    baselines : list of str
        Parametric friction models fitted to the same ``(velocity, friction)`` pairs.
    shape : ShapeSpec or None
        Shape constraints of the friction curve (:mod:`fsnn_toolbox.model.shape`).
    smoothness : float
        Curvature penalty of least squares.
    select : dict
        Hyperparameter candidates chosen by blocked cross-validation on the estimation part
        (:func:`fsnn_toolbox.ident.select_hyperparameters`; name -> values).
    validation_logs : list of Path
        Other logs the fitted model is scored on (one-step and simulation error).
    """

    target: str
    inputs: list[str]
    linear: list[str] = field(default_factory=list)
    n_harmonics: int | list[int] = 2
    form: str = "product"
    method: str = "lstsq"
    jump: list[str] = field(default_factory=list)
    jump_kind: str = "sign"
    ridge: float = 0.0
    valid_fraction: float = 0.2
    exclude_below: float | None = None
    exclude_transitions: float | None = None
    stick_velocity: float | None = None
    stick_band: str | None = None
    min_stuck: float | None = None
    curve_input: str | None = None
    learning_rate_fraction: float = DEFAULT_LEARNING_RATE_FRACTION
    delta_epochs: int = 20
    random_state: int = 0
    baselines: list[str] = field(default_factory=lambda: ["coulomb", "viscous", "stribeck"])
    shape: Any = None
    smoothness: float = 0.0
    select: dict[str, list[Any]] = field(default_factory=dict)
    validation_logs: list[Path] = field(default_factory=list)


@dataclass(frozen=True)
class ChecksSpec:
    """``[checks]``: arguments of :func:`fsnn_toolbox.design.check_gains`.

    ``eps_bound`` is a number (N m) or ``"fit"`` (``max |residual|`` of the fit on the
    estimation and validation parts, with the fitted weights' norm as ``W_B``).  Every
    other key is passed through under the same name (SI units, see ``check_gains``).
    ``inertia``, ``damping``, ``kv`` and ``lam`` default to the values of the scenario the
    checks describe (``scenario``).

    Attributes
    ----------
    scenario : str or None
        That scenario: ``[checks].scenario``, else the first ``[[closed_loop.run]]``'s.
    notices : tuple of str
        Typed values that disagree with it (warned when the study runs).
    """

    inertia: float
    kv: float
    lam: float
    eps_bound: float | str = "fit"
    options: dict[str, Any] = field(default_factory=dict)
    scenario: str | None = None
    notices: tuple[str, ...] = ()


@dataclass(frozen=True)
class VerdictSpec:
    """``[verdict]``: the limits of the identification and closed-loop checks.

    Attributes
    ----------
    fit_min_percent : float
        ``fit_quality`` passes when the validation FIT on the slipping samples is at least
        this (%).
    whiteness_max_fraction : float
        ``residual_whiteness`` passes when at most this share of the lags
        ``1..whiteness_lags`` of those residuals' autocorrelation lie outside the 95 % band
        (white residuals: about 0.05; with 25 lags, 0.2 rejects white noise with
        probability about 0.001).
    whiteness_lags : int
        Largest lag (samples of the loaded data).
    inertia_tolerance : float
        ``inertia`` passes when ``|J_identified / J_design - 1|`` is at most this (relative).
    improvement_factor : float
        ``improvement_over_pd`` passes when PD alone's RMS error over the last window is at
        least this many times the adaptive run's.
    whiteness_decimation : int or None
        Decimation of the residual tests; default ``fs / cutoff`` of the derivative filter
        (the rate at which the derived signals' samples are about independent; 1 when the
        log's velocity is not derived).
    stick_band_tolerance : float
        ``stick_band`` passes when the model's ``F(0+)`` and ``F(0-)`` are each within this
        relative deviation of the breakaway events' (default 0.1).
    low_speed_velocity : float or None
        ``low_speed_error`` judges the slipping samples with ``|v|`` below this (velocity
        unit; default 5 % of the log's largest ``|v|``).
    low_speed_max : float or None
        Largest RMS friction error there (force unit; default 10 % of the events' mean
        breakaway level, else of the largest ``|target|``).
    simulation_fit_min : float
        ``simulation_fit`` passes when the simulation's FIT is at least this (%).
    replay : Path or None
        A scenario with a ``[replay]`` table and a ``[plant] model``: the log's own loop,
        replayed on the fitted model for ``simulation_fit`` (a closed-loop log); without it,
        the free run from the logged drive.
    """

    fit_min_percent: float = 90.0
    whiteness_max_fraction: float = 0.2
    whiteness_lags: int = 25
    inertia_tolerance: float = 0.05
    improvement_factor: float = 2.0
    whiteness_decimation: int | None = None
    stick_band_tolerance: float = 0.1
    low_speed_velocity: float | None = None
    low_speed_max: float | None = None
    simulation_fit_min: float = 90.0
    replay: Path | None = None


@dataclass(frozen=True)
class RunSpec:
    """One ``[[closed_loop.run]]``: a scenario (built-in name or path) and overrides.

    Attributes
    ----------
    scenario : str
        Built-in scenario name (``paper_n2``) or a path (resolved against the recipe).
    label : str
        Row label in the report (default: the scenario's name).
    overrides : dict
        Dotted keys replaced in the scenario (``{"controller.kind": "regressor"}``).
    """

    scenario: str
    label: str = ""
    overrides: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ClosedLoopSpec:
    """``[closed_loop]``: the runs and the moments of the FSNN-against-velocity plots.

    Attributes
    ----------
    runs : list of RunSpec
    duration : float or None
        Replaces every run's ``time.duration`` (s) when given (quick reports).
    moments : list of float
        Times (s) at which the FSNN is drawn against velocity (clipped to the duration).
    window : float
        The frozen network ``W(t_k)`` is evaluated on the inputs of the last ``window``
        seconds of the run (s; default ``2 pi``, one period of the paper's reference).
    """

    runs: list[RunSpec] = field(default_factory=list)
    duration: float | None = None
    moments: list[float] = field(default_factory=lambda: [0.5, 2.0, 10.0, 25.0, 40.0])
    window: float = 2 * math.pi


@dataclass(frozen=True)
class Recipe:
    """A whole study recipe (see the module docstring).

    Attributes
    ----------
    name : str
        Output file stem (letters, digits, ``_ . -``).
    title, description : str
    seed : int
        Seed of everything random (delta-rule shuffling, certificate starts).
    data : DataSpec
    fit : FitSpec
    checks : ChecksSpec or None
        None for an identification-only recipe (no ``[checks]``, no closed-loop run): the
        verdict then holds the identification checks alone.
    closed_loop : ClosedLoopSpec
    verdict : VerdictSpec
        Limits of the verdict's identification and closed-loop checks.
    robustness_sweep : Path or None
        A finished ``fsnn sweep`` folder whose robustness summary becomes a section.
    hunting_scenario : str or None
        ``[hunting] scenario``: a loop with integral action whose hunting (simulated, with
        the describing-function and switch-model predictions) becomes a section.
    hunting_model : Path or None
        ``[hunting] model``: a fitted model file whose static band feeds those predictions.
    hunting_expect : {"hunting", "no_hunting"} or None
        ``[hunting] expect``: a verdict row checks the simulated loop hunts (or does not).
    hunting_max_amplitude : float or None
        ``[hunting] max_amplitude``: a verdict row checks the simulated hunting's amplitude
        (0 when it does not hunt) is at most this (the unit of ``q``).
    machine_replay, machine_twin : list of (label, Path)
        ``[machine] replay`` / ``twin``: scenario files of the replay of the logged loop and
        of the compensation study on the identified twin (:mod:`~fsnn_toolbox.report.machine`;
        their model keys take the recipe's fitted model).
    source : Path
        The recipe file.
    sha256 : str
        Hash of the recipe file's bytes.
    """

    name: str
    title: str
    description: str
    seed: int
    data: DataSpec
    fit: FitSpec
    checks: ChecksSpec | None
    closed_loop: ClosedLoopSpec
    source: Path
    sha256: str = ""
    robustness_sweep: Path | None = None
    verdict: VerdictSpec = field(default_factory=VerdictSpec)
    hunting_scenario: str | None = None
    hunting_model: Path | None = None
    hunting_expect: str | None = None
    hunting_max_amplitude: float | None = None
    machine_replay: list[tuple[str, Path]] = field(default_factory=list)
    machine_twin: list[tuple[str, Path]] = field(default_factory=list)


# ---------------------------------------------------------------------- the recipe's schema
class _Dialect(Dialect):
    """The recipe's wording: ``SRC: [table].key must be ...; got ...``."""

    def table_name(self, path: tuple[Any, ...]) -> str:
        return ".".join(str(p) for p in path) or "top level"

    def unknown(self, table: str, keys: list[str], allowed: list[str]) -> str:
        return (f"{self.src}: unknown key [{table}].{sorted(keys)[0]}; allowed in [{table}]: "
                + ", ".join(allowed))

    def bad(self, table: str, key: str, expected: str, got: Any) -> str:
        return f"{self.src}: [{table}].{key} must be {expected}; got {got!r}"

    def missing(self, table: str, key: str, is_table: bool) -> str:
        if is_table:
            return f"{self.src}: the [{key}] table is required"
        return f"{self.src}: [{table}].{key} is required"

    def not_table(self, table: str, got: Any) -> str:
        return f"{self.src}: [{table}] must be a table; got {got!r}"


def _resolve(base: Path, value: str) -> Path:
    p = Path(value).expanduser()
    return p if p.is_absolute() else (base / p)


def _names(dia: _Dialect, table: str, key: str, v: list[str], choices: tuple[str, ...]) -> list[str]:
    for x in v:
        if x not in choices:
            raise ConfigError(dia.bad(table, key, "a list of names from " + ", ".join(repr(c) for c in choices), x))
    if len(set(v)) != len(v):
        raise ConfigError(dia.bad(table, key, "a list of distinct names", v))
    return list(v)


#: controller kinds whose K_v and lambda are the paper's r-loop (tau = ... + K_v r)
_R_LOOP_KINDS = ("pd", "inverse_dynamics", "pd_fsnn", "regressor", "exact")


def _checks(doc: RecipeFile, d: dict[str, Any], runs: list[RunSpec], dia: _Dialect,
            base: Path) -> ChecksSpec | None:
    """``[checks]``, its design values defaulted to the scenario it checks; None for an
    identification-only recipe (no ``[checks]`` table and no closed-loop run)."""
    if doc.checks is None and not runs:
        return None
    ck = doc.checks.given() if doc.checks is not None else {}
    name = _scenario_ref(dia, "checks", "scenario", ck["scenario"], base) if "scenario" in ck else (
        runs[0].scenario if runs else None)
    notices: list[str] = []
    if name is not None:
        from ..sim.scenario import load_scenario

        sc = load_scenario(name)
        if "scenario" not in ck and runs[0].overrides:
            sc = sc.with_overrides(runs[0].overrides)
        values = {"inertia": ("plant.inertia", sc.plant.inertia), "damping": ("plant.damping", sc.plant.damping)}
        if sc.controller.kind in _R_LOOP_KINDS:
            values.update(kv=("controller.kv", sc.controller.kv), lam=("controller.lam", sc.controller.lam))
        for key, (where, v) in values.items():
            if key not in ck:
                ck[key] = v
            elif not math.isclose(ck[key], v, rel_tol=1e-9, abs_tol=0.0):
                notices.append(f"[checks].{key} = {ck[key]:g} differs from {where} = {v:g} of the scenario "
                               f"{sc.name!r} the checks describe; the checks use {ck[key]:g}")
    for key in ("inertia", "kv", "lam"):
        if key not in ck:
            raise ConfigError(dia.missing("checks", key, False)
                              + " (or [checks].scenario, or a [[closed_loop.run]], to take it from)")
    return ChecksSpec(inertia=ck.pop("inertia"), kv=ck.pop("kv"), lam=ck.pop("lam"),
                      eps_bound=ck.pop("eps_bound", "fit"), scenario=ck.pop("scenario", name),
                      options=ck, notices=tuple(notices))


def recipe_from_dict(d: dict[str, Any], source: str | os.PathLike[str] = "recipe.toml",
                     sha256: str = "") -> Recipe:
    """Validate a parsed recipe and build a :class:`Recipe`.

    Parameters
    ----------
    d : dict
        The parsed TOML.
    source : path-like
        The recipe file (for messages and to resolve relative paths).
    sha256 : str
        Hash of the file's bytes (kept for the reproducibility section).

    Raises
    ------
    ConfigError
        Naming the file and the key, and what was expected.
    """
    src_path = Path(source)
    src = str(source)
    base = src_path.parent
    dia = _Dialect(src)
    if not isinstance(d, dict):
        raise ConfigError(f"{src}: [top level] must be a table; got {d!r}")
    doc = validate(RecipeFile, d, dia)

    r = doc.report
    name = src_path.stem if r.name is None else r.name
    if not _NAME_RE.match(name):
        raise ConfigError(dia.bad("report", "name", "a file stem of letters, digits, '_', '.', '-' (at most 100)", name))
    seed = 0 if r.seed is None else r.seed

    dv = doc.data
    if (dv.path is None) == (dv.scenario is None):
        raise ConfigError(f"{src}: [data] needs exactly one of path (a CSV log) or scenario "
                          "(simulated data)")
    path: Path | None = None
    scenario = None
    if dv.path is not None:
        path = _resolve(base, dv.path)
        if not path.is_file():
            raise ConfigError(f"{src}: [data].path {dv.path!r}: no such file ({path})")
    else:
        scenario = _scenario_ref(dia, "data", "scenario", dv.scenario, base)
    if scenario is None and dv.duration is not None:
        raise ConfigError(f"{src}: [data].duration is only used with [data].scenario")
    data = DataSpec(
        path=path, time=dv.time if dv.time is not None or scenario is None else "t",
        position=dv.position, cutoff=dv.cutoff, edge=dv.edge,
        decimate=1 if dv.decimate is None else dv.decimate, units=dict(dv.units or {}),
        velocity=dv.velocity, truth=dv.truth, scenario=scenario, scenario_duration=dv.duration,
    )

    fv = doc.fit
    fit_kw = fv.given()
    nh_raw = fit_kw.get("n_harmonics", 2)
    if isinstance(nh_raw, list):
        if not nh_raw or not all(isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= 50
                                 for x in nh_raw):
            raise ConfigError(dia.bad("fit", "n_harmonics", "an integer in [1, 50] or a list of them", nh_raw))
        if len(nh_raw) != len(fv.inputs):
            raise ConfigError(dia.bad("fit", "n_harmonics", f"an integer or a list of {len(fv.inputs)} "
                                      "(one per input)", nh_raw))
    elif not (isinstance(nh_raw, int) and not isinstance(nh_raw, bool) and 1 <= nh_raw <= 50):
        raise ConfigError(dia.bad("fit", "n_harmonics", "an integer in [1, 50]", nh_raw))
    fit_kw["n_harmonics"] = list(nh_raw) if isinstance(nh_raw, list) else nh_raw
    fit_kw["inputs"] = _names(dia, "fit", "inputs", fv.inputs, tuple(fv.inputs))
    fit_kw["linear"] = _names(dia, "fit", "linear", fv.linear or [], tuple(fv.linear or []))
    fit_kw["jump"] = _names(dia, "fit", "jump", fv.jump or [], tuple(fv.inputs))
    fit_kw["baselines"] = _names(dia, "fit", "baselines", ["coulomb", "viscous", "stribeck"]
                                 if fv.baselines is None else fv.baselines, BASELINE_MODELS)
    if fv.shape is not None:
        from ..errors import ParameterError
        from ..model.shape import ShapeSpec

        if len(fv.inputs) != 1:
            raise ConfigError(dia.bad("fit", "shape", "given with one input (the velocity)", fv.shape))
        try:
            fit_kw["shape"] = ShapeSpec.coerce(fv.shape)
        except ParameterError as exc:
            raise ConfigError(f"{src}: [fit].shape: {exc}") from None
    if fv.select is not None:
        from ..errors import ParameterError
        from ..ident.select import parse_select

        try:
            fit_kw["select"] = parse_select([f"{k}={v}" for k, v in fv.select.items()])
        except ParameterError as exc:
            raise ConfigError(f"{src}: [fit].select: {exc}") from None
    if fv.validation_logs is not None:
        vals = []
        for v in fv.validation_logs:
            vp = (base / v) if not Path(v).is_absolute() else Path(v)
            if not vp.is_file():
                raise ConfigError(f"{src}: [fit].validation_logs {v!r}: no such file ({vp})")
            vals.append(vp)
        fit_kw["validation_logs"] = vals
    fit = FitSpec(**fit_kw, random_state=seed)
    if fit.exclude_transitions is not None and data.time is None:
        raise ConfigError(f"{src}: [fit].exclude_transitions needs [data].time (the time column)")
    if fit.stick_band is not None and (fit.exclude_transitions is None or not fit.jump
                                       or fit.method != "lstsq"):
        raise ConfigError(f"{src}: [fit].stick_band = 'events' is the two-stage least-squares fit: "
                          "it needs [fit].exclude_transitions, a [fit].jump input and method 'lstsq'")
    if fit.min_stuck is not None and fit.stick_band is None:
        raise ConfigError(f"{src}: [fit].min_stuck is only used with [fit].stick_band")
    if fit.curve_input is not None and (fit.stick_band is None or len(fit.inputs) != 1):
        raise ConfigError(f"{src}: [fit].curve_input is stage 2's input of the two-stage fit: it needs "
                          "[fit].stick_band and one [fit].inputs")

    cl = doc.closed_loop or ClosedLoopTable.model_validate({})
    runs = []
    for i, rr in enumerate(cl.run or []):
        table = f"closed_loop.run.{i}"
        sc = _scenario_ref(dia, table, "scenario", rr.scenario, base)
        runs.append(RunSpec(scenario=sc, label=rr.label or "", overrides=_flatten(rr.overrides or {})))
    closed = ClosedLoopSpec(runs=runs, duration=cl.duration,
                            moments=sorted(cl.moments or [0.5, 2.0, 10.0, 25.0, 40.0]),
                            window=2 * math.pi if cl.window is None else cl.window)
    checks = _checks(doc, d, runs, dia, base)
    vkw = doc.verdict.given() if doc.verdict else {}
    if "replay" in vkw:
        rp = _resolve(base, vkw["replay"])
        if not rp.is_file():
            raise ConfigError(f"{src}: [verdict].replay {vkw['replay']!r}: no such file ({rp})")
        vkw["replay"] = rp
    verdict = VerdictSpec(**vkw)
    sweep_dir: Path | None = None
    if doc.robustness is not None:
        sweep_dir = _resolve(base, doc.robustness.sweep)
        if not (sweep_dir / "summary.json").is_file():
            raise ConfigError(dia.bad("robustness", "sweep", "the folder of a finished sweep (with summary.json; "
                                      "run fsnn sweep first), relative to the recipe", doc.robustness.sweep))
    hunt_sc: str | None = None
    hunt_model: Path | None = None
    if doc.hunting is not None:
        hunt_sc = _scenario_ref(dia, "hunting", "scenario", doc.hunting.scenario, base)
        if doc.hunting.model is not None:
            hunt_model = _resolve(base, doc.hunting.model)
            if not hunt_model.is_file():
                raise ConfigError(dia.bad("hunting", "model", "a fitted model file, relative to the recipe",
                                          doc.hunting.model))
    machine: dict[str, list[tuple[str, Path]]] = {"replay": [], "twin": []}
    if doc.machine is not None:
        for key in ("replay", "twin"):
            files = getattr(doc.machine, key) or []
            labels = getattr(doc.machine, f"labels_{key}") or []
            if labels and len(labels) != len(files):
                raise ConfigError(dia.bad("machine", f"labels_{key}", f"a list of {len(files)} strings", labels))
            for i, sc in enumerate(files):
                pth = _resolve(base, sc)
                if not pth.is_file():
                    raise ConfigError(f"{src}: [machine].{key} {sc!r}: no such file ({pth})")
                machine[key].append((labels[i] if labels else "", pth))
    return Recipe(name=name, title=r.title or name, description=r.description or "", seed=seed,
                  data=data, fit=fit, checks=checks, closed_loop=closed, source=src_path,
                  sha256=sha256, robustness_sweep=sweep_dir, verdict=verdict,
                  hunting_scenario=hunt_sc, hunting_model=hunt_model,
                  hunting_expect=doc.hunting.expect if doc.hunting is not None else None,
                  hunting_max_amplitude=doc.hunting.max_amplitude if doc.hunting is not None else None,
                  machine_replay=machine["replay"], machine_twin=machine["twin"])


def _scenario_ref(dia: _Dialect, table: str, key: str, sc: str, base: Path) -> str:
    """A scenario file (resolved against the recipe) or a built-in scenario name."""
    if sc.endswith(".toml") or "/" in sc or os.sep in sc:
        p = _resolve(base, sc)
        if not p.is_file():
            raise ConfigError(f"{dia.src}: [{table}].{key} {sc!r}: no such file ({p})")
        return str(p)
    from ..sim.scenario import builtin_scenarios

    names = list(builtin_scenarios())
    if sc not in names:
        raise ConfigError(dia.bad(table, key, "a scenario file (.toml) or a built-in name, one of "
                                  + ", ".join(repr(n) for n in names), sc))
    return sc


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"controller": {"kind": "x"}}`` and ``{"controller.kind": "x"}`` both become dotted keys;
    tables that a scenario takes whole (``friction``) stay tables when given at the top."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and prefix == "" and k != "friction" and "." not in k:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def load_recipe(path: str | os.PathLike[str]) -> Recipe:
    """Read and validate a recipe file.

    Parameters
    ----------
    path : path-like
        The recipe (TOML, UTF-8).

    Returns
    -------
    Recipe

    Raises
    ------
    ConfigError
        A TOML syntax error, an unknown key or a bad value (names the file and the key).
    """
    p = Path(path)
    try:
        raw = regular_input(p, max_bytes=CONFIG_MAX_BYTES).read_bytes()  # a stream: read once, capped
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such recipe file") from None
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a folder, expected a recipe file (.toml)") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file") from None
    try:
        d = loads_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None
    return recipe_from_dict(d, p, hashlib.sha256(raw).hexdigest())
