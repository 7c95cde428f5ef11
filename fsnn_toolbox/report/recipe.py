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

from .._inputs import CONFIG_MAX_BYTES, regular_input
from .._parse import loads_toml
from ..errors import ConfigError

__all__ = ["Recipe", "DataSpec", "FitSpec", "ChecksSpec", "RunSpec", "ClosedLoopSpec",
           "VerdictSpec", "load_recipe", "recipe_from_dict", "BASELINE_MODELS"]

#: parametric friction models a recipe may ask to fit beside the FSNN
BASELINE_MODELS = ("coulomb", "viscous", "stribeck", "tanh", "tanh_stribeck")
_FORMS = ("product", "tensor")
_METHODS = ("lstsq", "delta")
_JUMP_KINDS = ("sign", "stribeck")
_LAWS = ("gradient", "sigma", "emod", "projection", "deadzone")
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
    learning_rate_fraction : float
        Delta-rule rate as a fraction of ``eta_max_sample`` (the paper: 0.25).
    delta_epochs : int
        Epochs of the delta-rule fit.
    random_state : int
        Seed of the delta rule's shuffling.
    baselines : list of str
        Parametric friction models fitted to the same ``(velocity, friction)`` pairs.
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
    learning_rate_fraction: float = 0.25
    delta_epochs: int = 20
    random_state: int = 0
    baselines: list[str] = field(default_factory=lambda: ["coulomb", "viscous", "stribeck"])


@dataclass(frozen=True)
class ChecksSpec:
    """``[checks]``: arguments of :func:`fsnn_toolbox.design.check_gains`.

    ``eps_bound`` is a number (N m) or ``"fit"`` (``max |residual|`` of the fit on the
    estimation and validation parts, with the fitted weights' norm as ``W_B``).  Every
    other key is passed through under the same name (SI units, see ``check_gains``).
    """

    inertia: float
    kv: float
    lam: float
    eps_bound: float | str = "fit"
    options: dict[str, Any] = field(default_factory=dict)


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
    """

    fit_min_percent: float = 90.0
    whiteness_max_fraction: float = 0.2
    whiteness_lags: int = 25
    inertia_tolerance: float = 0.05
    improvement_factor: float = 2.0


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
    checks : ChecksSpec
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
    checks: ChecksSpec
    closed_loop: ClosedLoopSpec
    source: Path
    sha256: str = ""
    robustness_sweep: Path | None = None
    verdict: VerdictSpec = field(default_factory=VerdictSpec)
    hunting_scenario: str | None = None
    hunting_model: Path | None = None
    machine_replay: list[tuple[str, Path]] = field(default_factory=list)
    machine_twin: list[tuple[str, Path]] = field(default_factory=list)


# ---------------------------------------------------------------------- validation helpers
class _V:
    """Validation of one table, with messages ``SRC: [table].key must be ...; got ...``."""

    def __init__(self, src: str, table: str, d: Any, allowed: tuple[str, ...]) -> None:
        self.src, self.table = src, table
        if not isinstance(d, dict):
            raise ConfigError(f"{src}: [{table}] must be a table; got {d!r}")
        unknown = sorted(set(d) - set(allowed))
        if unknown:
            raise ConfigError(f"{src}: unknown key [{table}].{unknown[0]}; allowed in [{table}]: "
                              + ", ".join(allowed))
        self.d = d

    def fail(self, key: str, expected: str, got: Any) -> ConfigError:
        return ConfigError(f"{self.src}: [{self.table}].{key} must be {expected}; got {got!r}")

    def has(self, key: str) -> bool:
        return key in self.d

    def str_(self, key: str, default: Any = ..., *, choices: tuple[str, ...] = ()) -> Any:
        if key not in self.d:
            if default is ...:
                raise ConfigError(f"{self.src}: [{self.table}].{key} is required")
            return default
        v = self.d[key]
        if choices:
            if v not in choices:
                raise self.fail(key, "one of " + ", ".join(repr(c) for c in choices), v)
            return v
        if not isinstance(v, str) or not v.strip():
            raise self.fail(key, "a non-empty string", v)
        return v

    def num(self, key: str, default: Any = ..., *, lo: float = -math.inf, hi: float = math.inf,
            strict_lo: bool = False) -> Any:
        if key not in self.d:
            if default is ...:
                raise ConfigError(f"{self.src}: [{self.table}].{key} is required")
            return default
        v = self.d[key]
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if ok:
            ok = (v > lo if strict_lo else v >= lo) and v <= hi
        if not ok:
            lo_txt = "" if lo == -math.inf else (f" > {lo:g}" if strict_lo else f" >= {lo:g}")
            hi_txt = "" if hi == math.inf else f" and <= {hi:g}"
            raise self.fail(key, f"a finite number{lo_txt}{hi_txt}", v)
        return float(v)

    def int_(self, key: str, default: Any = ..., *, lo: int = 0, hi: int = 10**9) -> Any:
        if key not in self.d:
            if default is ...:
                raise ConfigError(f"{self.src}: [{self.table}].{key} is required")
            return default
        v = self.d[key]
        if not (isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi):
            raise self.fail(key, f"an integer in [{lo}, {hi}]", v)
        return int(v)

    def names(self, key: str, default: Any = ..., *, choices: tuple[str, ...] = (),
              min_len: int = 0) -> Any:
        if key not in self.d:
            if default is ...:
                raise ConfigError(f"{self.src}: [{self.table}].{key} is required")
            return list(default)
        v = self.d[key]
        if not (isinstance(v, list) and all(isinstance(x, str) and x for x in v)) or len(v) < min_len:
            more = f" (at least {min_len})" if min_len else ""
            raise self.fail(key, f"a list of column names{more}", v)
        for x in v:
            if choices and x not in choices:
                raise self.fail(key, "a list of names from " + ", ".join(repr(c) for c in choices), x)
        if len(set(v)) != len(v):
            raise self.fail(key, "a list of distinct names", v)
        return list(v)

    def bool_(self, key: str, default: bool) -> bool:
        v = self.d.get(key, default)
        if not isinstance(v, bool):
            raise self.fail(key, "true or false", v)
        return v


def _resolve(base: Path, value: str) -> Path:
    p = Path(value).expanduser()
    return p if p.is_absolute() else (base / p)


_DATA_KEYS = ("path", "scenario", "duration", "time", "position", "cutoff", "edge", "decimate", "units", "velocity", "truth")
_FIT_KEYS = ("target", "inputs", "linear", "n_harmonics", "form", "method", "jump", "jump_kind",
             "ridge", "valid_fraction", "exclude_below", "exclude_transitions", "stick_velocity",
             "learning_rate_fraction", "delta_epochs", "baselines")
#: check_gains keywords a recipe may set besides inertia, kv, lam, eps_bound
_CHECK_OPTS: dict[str, str] = {
    "damping": "nonneg", "disturbance_bound": "nonneg", "e_max": "pos", "law": "law",
    "sigma": "pos", "kappa": "pos", "w_bound": "pos", "w_max": "pos", "dead_zone": "pos",
    "adaptation_gain": "pos", "sample_time": "pos", "phi_norm_sq": "pos", "torque_limit": "pos",
    "reference_velocity_max": "nonneg", "reference_accel_max": "nonneg", "friction_max": "nonneg",
    "initial_filtered_error": "nonneg", "static_friction": "nonneg", "certificate": "bool",
}
_CHECK_KEYS = ("inertia", "kv", "lam", "eps_bound", *_CHECK_OPTS)
_CL_KEYS = ("duration", "moments", "window", "run")
_RUN_KEYS = ("scenario", "label", "overrides")
_REPORT_KEYS = ("name", "title", "description", "seed")
_ROBUSTNESS_KEYS = ("sweep",)
_VERDICT_KEYS = ("fit_min_percent", "whiteness_max_fraction", "whiteness_lags", "inertia_tolerance",
                 "improvement_factor")
_HUNTING_KEYS = ("scenario", "model")
_TOP_KEYS = ("report", "data", "fit", "checks", "closed_loop", "verdict", "robustness", "hunting",
             "machine")
_MACHINE_KEYS = ("replay", "twin", "labels_replay", "labels_twin")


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
    top = _V(src, "top level", d, _TOP_KEYS)
    for t in ("report", "data", "fit", "checks"):
        if not top.has(t):
            raise ConfigError(f"{src}: the [{t}] table is required")

    r = _V(src, "report", d["report"], _REPORT_KEYS)
    name = r.str_("name", src_path.stem)
    if not _NAME_RE.match(name):
        raise r.fail("name", "a file stem of letters, digits, '_', '.', '-' (at most 100)", name)
    title = r.str_("title", name)
    description = r.d.get("description", "")
    if not isinstance(description, str):
        raise r.fail("description", "a string", description)
    seed = r.int_("seed", 0, lo=0, hi=2**32 - 1)

    dv = _V(src, "data", d["data"], _DATA_KEYS)
    if dv.has("path") == dv.has("scenario"):
        raise ConfigError(f"{src}: [data] needs exactly one of path (a CSV log) or scenario "
                          "(simulated data)")
    path: Path | None = None
    scenario = None
    if dv.has("path"):
        path = _resolve(base, dv.str_("path"))
        if not path.is_file():
            raise ConfigError(f"{src}: [data].path {dv.d['path']!r}: no such file ({path})")
    else:
        scenario = _scenario_ref(dv, "scenario", base)
    units = dv.d.get("units", {})
    if not (isinstance(units, dict) and all(isinstance(k, str) and isinstance(v, str)
                                            for k, v in units.items())):
        raise dv.fail("units", "a table of column = \"unit\" strings", units)
    data = DataSpec(
        path=path, time=dv.str_("time", None), position=dv.str_("position", None),
        cutoff=dv.num("cutoff", None, lo=0, strict_lo=True), edge=dv.int_("edge", None, lo=0),
        decimate=dv.int_("decimate", 1, lo=1, hi=100000), units=dict(units),
        velocity=dv.str_("velocity", None), truth=dv.str_("truth", None),
        scenario=scenario, scenario_duration=dv.num("duration", None, lo=0, strict_lo=True),
    )
    if scenario is None and data.scenario_duration is not None:
        raise ConfigError(f"{src}: [data].duration is only used with [data].scenario")
    if scenario is not None and data.time is None:
        data = DataSpec(**{**data.__dict__, "time": "t"})

    fv = _V(src, "fit", d["fit"], _FIT_KEYS)
    nh_raw = fv.d.get("n_harmonics", 2)
    if isinstance(nh_raw, list):
        if not nh_raw or not all(isinstance(x, int) and not isinstance(x, bool) and 1 <= x <= 50
                                 for x in nh_raw):
            raise fv.fail("n_harmonics", "an integer in [1, 50] or a list of them", nh_raw)
        nh: int | list[int] = list(nh_raw)
    else:
        nh = fv.int_("n_harmonics", 2, lo=1, hi=50)
    inputs = fv.names("inputs", min_len=1)
    fit = FitSpec(
        target=fv.str_("target"), inputs=inputs, linear=fv.names("linear", ()),
        n_harmonics=nh, form=fv.str_("form", "product", choices=_FORMS),
        method=fv.str_("method", "lstsq", choices=_METHODS),
        jump=fv.names("jump", (), choices=tuple(inputs)),
        jump_kind=fv.str_("jump_kind", "sign", choices=_JUMP_KINDS),
        ridge=fv.num("ridge", 0.0, lo=0.0),
        valid_fraction=fv.num("valid_fraction", 0.2, lo=0.0, hi=0.9),
        exclude_below=fv.num("exclude_below", None, lo=0.0, strict_lo=True),
        exclude_transitions=fv.num("exclude_transitions", None, lo=0.0, strict_lo=True),
        stick_velocity=fv.num("stick_velocity", None, lo=0.0, strict_lo=True),
        learning_rate_fraction=fv.num("learning_rate_fraction", 0.25, lo=0.0, hi=1.0, strict_lo=True),
        delta_epochs=fv.int_("delta_epochs", 20, lo=1, hi=10000),
        random_state=seed,
        baselines=fv.names("baselines", ("coulomb", "viscous", "stribeck"), choices=BASELINE_MODELS),
    )
    if fit.exclude_transitions is not None and data.time is None:
        raise ConfigError(f"{src}: [fit].exclude_transitions needs [data].time (the time column)")
    if isinstance(nh, list) and len(nh) != len(inputs):
        raise fv.fail("n_harmonics", f"an integer or a list of {len(inputs)} (one per input)", nh)

    cv = _V(src, "checks", d["checks"], _CHECK_KEYS)
    eps_raw = cv.d.get("eps_bound", "fit")
    eps: float | str
    if eps_raw == "fit":
        eps = "fit"
    elif isinstance(eps_raw, str):
        raise cv.fail("eps_bound", "a number >= 0 (N m) or \"fit\"", eps_raw)
    else:
        eps = cv.num("eps_bound", lo=0.0)
    opts: dict[str, Any] = {}
    for key, kind in _CHECK_OPTS.items():
        if key not in cv.d:
            continue
        if kind == "law":
            opts[key] = cv.str_(key, choices=_LAWS)
        elif kind == "bool":
            opts[key] = cv.bool_(key, True)
        elif kind == "pos":
            opts[key] = cv.num(key, lo=0.0, strict_lo=True)
        else:
            opts[key] = cv.num(key, lo=0.0)
    checks = ChecksSpec(inertia=cv.num("inertia", lo=0, strict_lo=True),
                        kv=cv.num("kv", lo=0, strict_lo=True),
                        lam=cv.num("lam", lo=0, strict_lo=True), eps_bound=eps, options=opts)

    cl_raw = d.get("closed_loop", {})
    clv = _V(src, "closed_loop", cl_raw, _CL_KEYS)
    runs_raw = clv.d.get("run", [])
    if not isinstance(runs_raw, list):
        raise clv.fail("run", "an array of tables [[closed_loop.run]]", runs_raw)
    runs = []
    for i, rr in enumerate(runs_raw):
        rv = _V(src, f"closed_loop.run.{i}", rr, _RUN_KEYS)
        sc = _scenario_ref(rv, "scenario", base)
        ov = rv.d.get("overrides", {})
        if not isinstance(ov, dict):
            raise rv.fail("overrides", "a table of dotted keys", ov)
        ov = _flatten(ov)
        runs.append(RunSpec(scenario=sc, label=rv.str_("label", ""), overrides=ov))
    moments = clv.d.get("moments", [0.5, 2.0, 10.0, 25.0, 40.0])
    if not (isinstance(moments, list) and moments and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x >= 0
            for x in moments)):
        raise clv.fail("moments", "a non-empty list of times >= 0 (s)", moments)
    closed = ClosedLoopSpec(runs=runs, duration=clv.num("duration", None, lo=0, strict_lo=True),
                            moments=sorted(float(x) for x in moments),
                            window=clv.num("window", 2 * math.pi, lo=0, strict_lo=True))
    vv = _V(src, "verdict", d.get("verdict", {}), _VERDICT_KEYS)
    dflt = VerdictSpec()
    verdict = VerdictSpec(
        fit_min_percent=vv.num("fit_min_percent", dflt.fit_min_percent, lo=0.0, hi=100.0),
        whiteness_max_fraction=vv.num("whiteness_max_fraction", dflt.whiteness_max_fraction,
                                      lo=0.0, hi=1.0),
        whiteness_lags=vv.int_("whiteness_lags", dflt.whiteness_lags, lo=1, hi=10000),
        inertia_tolerance=vv.num("inertia_tolerance", dflt.inertia_tolerance, lo=0.0,
                                 strict_lo=True),
        improvement_factor=vv.num("improvement_factor", dflt.improvement_factor, lo=0.0,
                                  strict_lo=True),
    )
    sweep_dir: Path | None = None
    if top.has("robustness"):
        rb = _V(src, "robustness", d["robustness"], _ROBUSTNESS_KEYS)
        folder = rb.str_("sweep")
        sweep_dir = _resolve(base, folder)
        if not (sweep_dir / "summary.json").is_file():
            raise rb.fail("sweep", "the folder of a finished sweep (with summary.json; run fsnn sweep "
                          "first), relative to the recipe", folder)
    hunt_sc: str | None = None
    hunt_model: Path | None = None
    if top.has("hunting"):
        hv = _V(src, "hunting", d["hunting"], _HUNTING_KEYS)
        hunt_sc = _scenario_ref(hv, "scenario", base)
        if hv.has("model"):
            mf = hv.str_("model")
            hunt_model = _resolve(base, mf)
            if not hunt_model.is_file():
                raise hv.fail("model", "a fitted model file, relative to the recipe", mf)
    machine: dict[str, list[tuple[str, Path]]] = {"replay": [], "twin": []}
    if top.has("machine"):
        mv = _V(src, "machine", d["machine"], _MACHINE_KEYS)
        for key in ("replay", "twin"):
            files = mv.d.get(key, [])
            labels = mv.d.get(f"labels_{key}", [])
            if not (isinstance(files, list) and all(isinstance(x, str) and x.endswith(".toml") for x in files)):
                raise mv.fail(key, "a list of scenario files (.toml), relative to the recipe", files)
            if not (isinstance(labels, list) and all(isinstance(x, str) for x in labels)) or (
                    labels and len(labels) != len(files)):
                raise mv.fail(f"labels_{key}", f"a list of {len(files)} strings", labels)
            for i, sc in enumerate(files):
                pth = _resolve(base, sc)
                if not pth.is_file():
                    raise ConfigError(f"{src}: [machine].{key} {sc!r}: no such file ({pth})")
                machine[key].append((labels[i] if labels else "", pth))
    return Recipe(name=name, title=title, description=description, seed=seed, data=data, fit=fit,
                  checks=checks, closed_loop=closed, source=src_path, sha256=sha256,
                  robustness_sweep=sweep_dir, verdict=verdict, hunting_scenario=hunt_sc,
                  hunting_model=hunt_model, machine_replay=machine["replay"],
                  machine_twin=machine["twin"])


def _scenario_ref(v: _V, key: str, base: Path) -> str:
    """A scenario file (resolved against the recipe) or a built-in scenario name."""
    sc = v.str_(key)
    if sc.endswith(".toml") or "/" in sc or os.sep in sc:
        p = _resolve(base, sc)
        if not p.is_file():
            raise ConfigError(f"{v.src}: [{v.table}].{key} {sc!r}: no such file ({p})")
        return str(p)
    from ..sim.scenario import builtin_scenarios

    names = list(builtin_scenarios())
    if sc not in names:
        raise v.fail(key, "a scenario file (.toml) or a built-in name, one of "
                     + ", ".join(repr(n) for n in names), sc)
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
