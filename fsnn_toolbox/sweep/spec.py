"""Sweep specs: grids and seeded random draws over scenario parameters, in TOML.

A sweep spec sits beside a scenario file and names it::

    [sweep]
    name = "paper_friction_gains"
    scenario = "paper_n2"        # a shipped scenario, or a path relative to this file
    seed = 20261213              # draws of run i use the seed sequence (seed, i)
    samples = 100                # random draws per grid point
    chunk_size = 100             # runs per chunk (the unit of resume and of Dask tasks)

    [overrides]                  # fixed changes to the scenario, applied first
    "time.step" = 1e-3

    [grid]                       # the Cartesian product of these lists
    "controller.kv" = [1.0, 2.0, 4.0]
    "controller.lam" = { start = 5.0, stop = 25.0, num = 5 }          # linspace
    "law.learning_rate_fraction" = { start = 0.05, stop = 0.5, num = 4, scale = "log" }

    [random]                     # seeded draws, per run
    "friction.fc" = { dist = "uniform", low = 0.5, high = 1.5, relative = true, also = ["friction.fs"] }
    "plant.inertia" = { dist = "normal", mean = 1.0, std = 0.1, relative = true }
    "law.sigma" = { dist = "log_uniform", low = 1e-3, high = 1e-1 }

    [spec]                       # the tracking spec a run must meet
    e_max = 0.02                 # rad, on max |e| after learning
    rms_e_max = 0.01             # rad, on the RMS of e after learning (optional)

    [bounds]                     # the computed (a-priori) Lyapunov bound checked per run
    eps_bound = 1.0              # N m, or "breakaway" (eps_N = F_s of each run's friction)
    disturbance_bound = 0.0      # N m (default: sup |d(t)| of the scenario's disturbance)
    rtol = 1e-3                  # slack of the comparison (see design.crosscheck_simulation)
    realised_rtol = 0.1          # slack of sup|r| against the realised torque error / (K_v + B)

    [summary]
    target = "max_e_last"        # the figure the sensitivity ranks
    heatmap = ["friction.fc", "controller.kv"]
    bins = 8

Keys of the scenario are dotted (``table.key``), as in
:meth:`fsnn_toolbox.sim.Scenario.with_overrides`.  ``relative = true`` multiplies the
scenario's value by the drawn factor; ``also`` applies the same value (or factor) to
other keys (e.g. keep ``fs = fc`` of Coulomb friction).  Run ``i`` is grid point
``i // samples``, draw ``i % samples``; its random values come from
``numpy.random.default_rng(SeedSequence([seed, i]))``, so they depend on the spec and the
run index only, never on chunking or worker order.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._config import Dialect, validate
from .._inputs import CONFIG_MAX_BYTES, regular_input
from .._names import check_name, name_from_stem
from .._parse import loads_toml
from ..errors import ConfigError, ScenarioMismatchWarning
from .schema import FIGURES, GRID_KEYS, MAX_RUNS, RANDOM_KEYS, BoundsTable, SpecTable, SweepFile

__all__ = ["SweepParameter", "SweepSpec", "load_sweep", "sweep_from_dict", "DISTRIBUTIONS",
           "FIGURES"]

#: random distributions accepted in ``[random]``
DISTRIBUTIONS = ("uniform", "normal", "log_uniform")




def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


@dataclass(frozen=True)
class SweepParameter:
    """One swept scenario parameter.

    Parameters
    ----------
    key : str
        Dotted scenario key, e.g. ``"friction.fc"`` (see
        :meth:`fsnn_toolbox.sim.Scenario.with_overrides`).
    kind : {"grid", "uniform", "normal", "log_uniform"}
    values : tuple of float
        Grid values (``kind = "grid"``), in the key's unit (or factors if ``relative``).
    a, b : float
        ``low, high`` (uniform, log-uniform) or ``mean, std`` (normal).
    relative : bool
        The value is a factor on the scenario's value of ``key`` (and of each ``also`` key).
    also : tuple of str
        Other dotted keys that receive the same value (or factor).
    """

    key: str
    kind: str
    values: tuple[float, ...] = ()
    a: float = math.nan
    b: float = math.nan
    relative: bool = False
    also: tuple[str, ...] = ()

    @property
    def column(self) -> str:
        """Column name in the results table (the dotted key; it holds the value applied
        to ``key``, i.e. factor x scenario value when ``relative``)."""
        return self.key

    def draw(self, rng: np.random.Generator) -> float:
        """One random value (random kinds only).

        Parameters
        ----------
        rng : numpy.random.Generator
            The run's generator.

        Returns
        -------
        float
            In the key's unit (or a factor when ``relative``).
        """
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "normal":
            return float(rng.normal(self.a, self.b))
        return float(math.exp(rng.uniform(math.log(self.a), math.log(self.b))))

    def to_dict(self) -> dict[str, Any]:
        """Canonical form (used in the spec hash)."""
        d: dict[str, Any] = {"key": self.key, "kind": self.kind}
        if self.kind == "grid":
            d["values"] = list(self.values)
        else:
            d["a"] = self.a
            d["b"] = self.b
        d["relative"] = self.relative
        d["also"] = list(self.also)
        return d


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep spec (see the module docstring for the file format).

    Attributes
    ----------
    name : str
    scenario : Scenario
        The base scenario with ``[overrides]`` applied.
    grid : tuple of SweepParameter
        Grid parameters, in file order (the first varies slowest).
    random : tuple of SweepParameter
        Random parameters, drawn in file order per run.
    seed : int
    samples : int
        Random draws per grid point.
    chunk_size : int
        Runs per chunk.
    e_max, rms_e_max : float
        Tracking spec after learning, rad (NaN: not checked).
    eps_bound : float or str
        ``eps_N`` in N m for the computed bound, or ``"breakaway"``.
    disturbance_bound : float
        ``b_d``, N m (default: ``sup |d(t)|`` of the scenario's disturbance).
    w_bound : float
        ``W_B`` (N m) for the sigma/e-mod/projection bounds (NaN: not given).
    rtol : float
        Slack of the a-priori bound comparison.
    realised_rtol : float
        Slack of the realised-bound comparison (default 0.1): the bound is tight (``r``
        follows the torque error with the time constant ``J / (K_v + B)``, 1.6 ms on the
        paper's wheel) while the log samples both every ``log_interval`` and the controller
        holds its torque over each step ``h``, so the sampled ratio scatters by a few %.
    target : str
        Figure ranked by the sensitivity analysis.
    heatmap : tuple of str
        Two parameter keys for the report's heat maps (empty: the first two swept).
    bins : int
        Bins per axis of the heat maps.
    worst : int
        Worst cases listed in the summary.
    source : str
        Where the spec came from.
    description : str
    _base : dict
        Internal: the base scenario's flattened values (dotted keys), for relative draws.
    notices : tuple of str
        Typed ``[bounds]`` values that the scenario contradicts (also warned as
        :class:`~fsnn_toolbox.errors.ScenarioMismatchWarning`).
    """

    name: str
    scenario: Any
    grid: tuple[SweepParameter, ...] = ()
    random: tuple[SweepParameter, ...] = ()
    seed: int = 0
    samples: int = 1
    chunk_size: int = 100
    e_max: float = math.nan
    rms_e_max: float = math.nan
    eps_bound: float | str = "breakaway"
    disturbance_bound: float = 0.0
    w_bound: float = math.nan
    rtol: float = 1e-3
    realised_rtol: float = 0.1
    target: str = "max_e_last"
    heatmap: tuple[str, ...] = ()
    bins: int = 8
    worst: int = 5
    source: str = "sweep"
    description: str = ""
    _base: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    notices: tuple[str, ...] = field(default=(), repr=False, compare=False)

    @property
    def parameters(self) -> tuple[SweepParameter, ...]:
        """Grid then random parameters."""
        return self.grid + self.random

    @property
    def grid_size(self) -> int:
        """Number of grid points (1 without a grid)."""
        return int(np.prod([len(p.values) for p in self.grid])) if self.grid else 1

    @property
    def n_runs(self) -> int:
        """Total runs: grid points x samples."""
        return self.grid_size * self.samples

    @property
    def n_chunks(self) -> int:
        """Number of chunks."""
        return -(-self.n_runs // self.chunk_size)

    def chunk_bounds(self, index: int) -> tuple[int, int]:
        """``(start, stop)`` run indices of a chunk.

        Parameters
        ----------
        index : int
            Chunk index in ``[0, n_chunks)``.

        Returns
        -------
        tuple of int
        """
        start = index * self.chunk_size
        return start, min(self.n_runs, start + self.chunk_size)

    def to_dict(self) -> dict[str, Any]:
        """Canonical JSON-ready form (the resolved scenario inline); what the hash covers."""
        return {
            "name": self.name,
            "description": self.description,
            "scenario": self.scenario.to_dict(),
            "grid": [p.to_dict() for p in self.grid],
            "random": [p.to_dict() for p in self.random],
            "seed": self.seed,
            "samples": self.samples,
            "chunk_size": self.chunk_size,
            "spec": {"e_max": _nan_none(self.e_max), "rms_e_max": _nan_none(self.rms_e_max)},
            "bounds": {"eps_bound": self.eps_bound, "disturbance_bound": self.disturbance_bound,
                       "w_bound": _nan_none(self.w_bound), "rtol": self.rtol,
                       "realised_rtol": self.realised_rtol},
            "summary": {"target": self.target, "heatmap": list(self.heatmap), "bins": self.bins,
                        "worst": self.worst},
        }

    @property
    def hash(self) -> str:
        """SHA-256 (hex) of :meth:`to_dict` as canonical JSON, plus the toolbox version:
        chunks written under another hash are never reused."""
        from .._version import __version__

        text = json.dumps({"spec": self.to_dict(), "version": __version__}, sort_keys=True,
                          allow_nan=False, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def run_values(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """Parameter values of runs ``start <= i < stop``.

        Parameters
        ----------
        start, stop : int
            Run indices (``stop`` excluded).

        Returns
        -------
        dict of str -> ndarray
            Swept key -> drawn or grid value (a factor when ``relative``), plus ``run``
            (the index), ``grid_point`` and ``sample``.  Deterministic in (spec, i).
        """
        if not (0 <= start <= stop <= self.n_runs):
            raise ConfigError(f"{self.source}: runs [{start}, {stop}) outside [0, {self.n_runs})")
        idx = np.arange(start, stop, dtype=np.int64)
        gp = idx // self.samples
        out: dict[str, np.ndarray] = {"run": idx, "grid_point": gp, "sample": idx % self.samples}
        sizes = [len(p.values) for p in self.grid]
        rem = gp.copy()
        for p, size, stride in zip(self.grid, sizes,
                                   [int(np.prod(sizes[k + 1:])) for k in range(len(sizes))]):
            out[p.column] = np.asarray(p.values, dtype=float)[(rem // stride) % size]
        for p in self.random:
            out[p.column] = np.empty(idx.size)
        if self.random:
            for j, i in enumerate(idx):
                rng = np.random.default_rng(np.random.SeedSequence([self.seed, int(i)]))
                for p in self.random:
                    out[p.column][j] = p.draw(rng)
        return out

    def overrides(self, values: dict[str, np.ndarray], j: int) -> dict[str, Any]:
        """Dotted-key overrides of one run.

        Parameters
        ----------
        values : dict
            From :meth:`run_values`.
        j : int
            Row in ``values``.

        Returns
        -------
        dict
            Dotted key -> value (``also`` keys included, relative factors applied).
        """
        ov: dict[str, Any] = {}
        for p in self.parameters:
            v = float(values[p.column][j])
            for key in (p.key, *p.also):
                ov[key] = v * self._base[key] if p.relative else v
        return ov

    def scenario_for(self, values: dict[str, np.ndarray], j: int) -> Any:
        """The scenario of one run (validated).

        Parameters
        ----------
        values : dict
            From :meth:`run_values`.
        j : int
            Row in ``values``.

        Returns
        -------
        Scenario

        Raises
        ------
        ConfigError
            Naming the run and the values when they make an invalid scenario.
        """
        ov = self.overrides(values, j)
        try:
            return self.scenario.with_overrides(ov)
        except (ConfigError, ValueError) as exc:
            raise ConfigError(f"{self.source}: run {int(values['run'][j])} with {ov}: {exc}") from None


def _nan_none(v: float) -> float | None:
    return None if not math.isfinite(v) else v


def _scenario_value(d: dict[str, Any], key: str, src: str, table: str) -> Any:
    parts = key.split(".")
    node: Any = d
    for k, p in enumerate(parts):
        if not isinstance(node, dict) or p not in node:
            have = sorted(node) if isinstance(node, dict) else []
            where = ".".join(parts[:k]) or "the scenario"
            raise ConfigError(f"{src}: [{table}] key {key!r}: {where} has no {p!r} "
                              f"(allowed: {have})")
        node = node[p]
    return node


def _check_key(base: dict[str, Any], key: str, src: str, table: str, *, need_number: bool,
               allow_missing: bool) -> None:
    parts = key.split(".")
    if len(parts) != 2 or not all(parts):
        tables = sorted(k for k, v in base.items() if isinstance(v, dict))
        raise ConfigError(f"{src}: [{table}] key {key!r} must be dotted 'table.key' with table "
                          f"one of {tables}")
    t = base.get(parts[0])
    if not isinstance(t, dict):
        tables = sorted(k for k, v in base.items() if isinstance(v, dict))
        raise ConfigError(f"{src}: [{table}] key {key!r}: no scenario table {parts[0]!r} "
                          f"(allowed: {tables})")
    if parts[1] not in t:
        if allow_missing:
            return
        raise ConfigError(f"{src}: [{table}] key {key!r}: the scenario's [{parts[0]}] has no "
                          f"{parts[1]!r} (keys there: {sorted(t)})")
    if need_number and not _is_num(t[parts[1]]):
        raise ConfigError(f"{src}: [{table}] key {key!r} is relative but the scenario's value is "
                          f"{t[parts[1]]!r}, not a number")


class _Dialect(Dialect):
    """The sweep spec's wording (the scenario's, with "allowed tables" at the top)."""

    def unknown(self, table: str, keys: list[str], allowed: list[str]) -> str:
        if not table:
            return f"{self.src}: unknown key(s) {sorted(keys)}; allowed tables: {allowed}"
        return super().unknown(table, keys, allowed)


def _disturbance_bound(given: float | None, scenario: Any, swept: tuple[SweepParameter, ...], src: str,
                       notices: list[str]) -> float:
    """``b_d`` of the bound: given, or sup |d(t)| of the scenario's disturbance."""
    lo, hi = scenario.disturbance.bounds()[0]
    sup = max(abs(lo), abs(hi))
    varied = [k for p in swept for k in (p.key, *p.also) if k.split(".")[0] == "disturbance"]
    if given is None:
        if varied or not math.isfinite(sup):
            why = f"[grid]/[random] sweep {varied[0]}" if varied else "the scenario's disturbance is unbounded"
            raise ConfigError(f"{src}: bounds.disturbance_bound is required: {why} (b_d must bound "
                              "|d(t)| of every run, N m)")
        return sup
    b = _nonneg(given, "bounds", "disturbance_bound", 0.0, src)
    if b < sup * (1 - 1e-9):
        notices.append(f"bounds.disturbance_bound = {b:g} N m is below sup |d(t)| = {sup:g} N m of the "
                       f"scenario's disturbance: the computed bound does not cover the simulated runs")
    return b


def _nonneg(v: float | None, table: str, key: str, default: float, src: str, *, positive: bool = False) -> float:
    """A ``[spec]``/``[bounds]`` number: finite (or NaN: not given), > 0 or >= 0."""
    v = default if v is None else v
    if math.isinf(v):
        raise ConfigError(f"{src}: {table}.{key} must be a finite number, got {v!r}")
    if positive and math.isfinite(v) and not v > 0:
        raise ConfigError(f"{src}: {table}.{key} must be > 0, got {v!r}")
    if not positive and math.isfinite(v) and v < 0:
        raise ConfigError(f"{src}: {table}.{key} must be >= 0, got {v!r}")
    return v


def _grid_param(key: str, v: Any, src: str) -> SweepParameter:
    relative = False
    also: tuple[str, ...] = ()
    if isinstance(v, list):
        vals = v
    elif isinstance(v, dict):
        unknown = set(v) - set(GRID_KEYS)
        if unknown:
            raise ConfigError(f"{src}: [grid] {key!r}: unknown key(s) {sorted(unknown)}; "
                              f"allowed: {list(GRID_KEYS)}")
        relative = _bool(v.get("relative", False), f"grid.{key}.relative", src)
        also = _keys(v.get("also", []), f"grid.{key}.also", src)
        if "values" in v:
            if any(k in v for k in ("start", "stop", "num", "scale")):
                raise ConfigError(f"{src}: [grid] {key!r}: give either values or start/stop/num")
            vals = v["values"]
        else:
            for k in ("start", "stop", "num"):
                if k not in v:
                    raise ConfigError(f"{src}: [grid] {key!r}: {k} is required (or values = [...])")
            num = v["num"]
            if not (isinstance(num, int) and not isinstance(num, bool) and 1 <= num <= 100000):
                raise ConfigError(f"{src}: grid.{key}.num must be an int in [1, 100000], got {num!r}")
            a, b = v["start"], v["stop"]
            if not (_is_num(a) and _is_num(b)):
                raise ConfigError(f"{src}: grid.{key}.start and stop must be numbers, got {a!r}, {b!r}")
            scale = v.get("scale", "linear")
            if scale not in ("linear", "log"):
                raise ConfigError(f"{src}: grid.{key}.scale must be one of ['linear', 'log'], got {scale!r}")
            if scale == "log":
                if not (a > 0 and b > 0):
                    raise ConfigError(f"{src}: grid.{key}: a log grid needs start, stop > 0, got {a!r}, {b!r}")
                vals = np.geomspace(float(a), float(b), num).tolist()
            else:
                vals = np.linspace(float(a), float(b), num).tolist()
    else:
        raise ConfigError(f"{src}: [grid] {key!r} must be a list of numbers or a table "
                          f"{{start, stop, num[, scale]}}, got {v!r}")
    if not (isinstance(vals, list) and vals and all(_is_num(x) for x in vals)):
        raise ConfigError(f"{src}: [grid] {key!r} must be a non-empty list of finite numbers, got {vals!r}")
    return SweepParameter(key, "grid", tuple(float(x) for x in vals), relative=relative, also=also)


def _random_param(key: str, v: Any, src: str) -> SweepParameter:
    if not isinstance(v, dict):
        raise ConfigError(f"{src}: [random] {key!r} must be a table with dist = one of "
                          f"{list(DISTRIBUTIONS)}, got {v!r}")
    dist = v.get("dist")
    if dist not in DISTRIBUTIONS:
        raise ConfigError(f"{src}: random.{key}.dist must be one of {list(DISTRIBUTIONS)}, got {dist!r}")
    allowed = RANDOM_KEYS[dist]
    unknown = set(v) - set(allowed)
    if unknown:
        raise ConfigError(f"{src}: [random] {key!r}: unknown key(s) {sorted(unknown)}; "
                          f"allowed for dist = {dist!r}: {list(allowed)}")
    names = ("mean", "std") if dist == "normal" else ("low", "high")
    for k in names:
        if k not in v or not _is_num(v[k]):
            raise ConfigError(f"{src}: random.{key}.{k} must be a finite number, got {v.get(k)!r}")
    a, b = float(v[names[0]]), float(v[names[1]])
    if dist == "normal" and not b >= 0:
        raise ConfigError(f"{src}: random.{key}.std must be >= 0, got {b!r}")
    if dist != "normal" and not b >= a:
        raise ConfigError(f"{src}: random.{key}: high must be >= low, got low = {a!r}, high = {b!r}")
    if dist == "log_uniform" and not a > 0:
        raise ConfigError(f"{src}: random.{key}.low must be > 0 for a log-uniform draw, got {a!r}")
    return SweepParameter(key, dist, a=a, b=b,
                          relative=_bool(v.get("relative", False), f"random.{key}.relative", src),
                          also=_keys(v.get("also", []), f"random.{key}.also", src))


def _bool(v: Any, name: str, src: str) -> bool:
    if not isinstance(v, bool):
        raise ConfigError(f"{src}: {name} must be true or false, got {v!r}")
    return v


def _keys(v: Any, name: str, src: str) -> tuple[str, ...]:
    if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
        raise ConfigError(f"{src}: {name} must be a list of dotted keys, got {v!r}")
    return tuple(v)


def sweep_from_dict(d: dict[str, Any], *, source: str = "sweep", base_dir: str | Path | None = None) -> SweepSpec:
    """Build a :class:`SweepSpec` from its dict (TOML) form.

    Parameters
    ----------
    d : dict
        The parsed TOML.
    source : str
        Name used in error messages (the file).
    base_dir : path-like, optional
        Folder that a relative ``sweep.scenario`` path is resolved against.

    Returns
    -------
    SweepSpec

    Raises
    ------
    ConfigError
        Naming the key and the allowed keys or values.
    """
    from ..sim import builtin_scenarios, load_scenario

    src = source
    if not isinstance(d, dict):
        raise ConfigError(f"{src}: a sweep spec must be a table")
    doc = validate(SweepFile, d, _Dialect(src))
    sw = doc.sweep.given() if doc.sweep else {}
    if not isinstance(sw.get("scenario"), str):
        raise ConfigError(f"{src}: sweep.scenario is required: a scenario TOML path or one of "
                          f"{list(builtin_scenarios())}")
    sc_name = sw["scenario"]
    sc_path = Path(sc_name)
    if base_dir is not None and not sc_path.is_absolute() and (Path(base_dir) / sc_path).exists():
        sc_path = Path(base_dir) / sc_path
    if not sc_path.exists() and sc_name not in builtin_scenarios():
        raise ConfigError(f"{src}: sweep.scenario {sc_name!r}: no such file (relative to the spec) "
                          f"nor shipped scenario {list(builtin_scenarios())}")
    scenario = load_scenario(sc_path if sc_path.exists() else sc_name)
    ov = doc.overrides.given() if doc.overrides else {}
    base = scenario.to_dict()
    for key in ov:
        _check_key(base, key, src, "overrides", need_number=False, allow_missing=True)
    if ov:
        try:
            scenario = scenario.with_overrides(dict(ov))
        except (ConfigError, ValueError) as exc:
            raise ConfigError(f"{src}: [overrides]: {exc}") from None
        base = scenario.to_dict()
    grid = tuple(_grid_param(k, v, src) for k, v in (doc.grid.given() if doc.grid else {}).items())
    rand = tuple(_random_param(k, v, src) for k, v in (doc.random.given() if doc.random else {}).items())
    seen: set[str] = set()
    flat: dict[str, Any] = {}
    for p in grid + rand:
        table = "grid" if p.kind == "grid" else "random"
        for key in (p.key, *p.also):
            if key in seen:
                raise ConfigError(f"{src}: [{table}] key {key!r} is swept twice")
            seen.add(key)
            _check_key(base, key, src, table, need_number=p.relative, allow_missing=not p.relative)
            if p.relative:
                flat[key] = float(_scenario_value(base, key, src, table))
    samples = sw.get("samples", 1)
    if not rand and "samples" in sw and samples != 1:
        raise ConfigError(f"{src}: sweep.samples = {samples} needs a [random] table (without one, "
                          "every sample of a grid point would be the same run)")
    name = (check_name(sw["name"], "sweep.name", src) if "name" in sw
            else name_from_stem(Path(source).stem, "sweep") if str(source).endswith(".toml") else "sweep")
    notices: list[str] = []
    st = doc.spec or SpecTable.model_validate({})
    bt = doc.bounds or BoundsTable.model_validate({})
    eps = "breakaway" if bt.eps_bound is None else bt.eps_bound
    if not (eps == "breakaway" or (math.isfinite(eps) and eps >= 0)):
        raise ConfigError(f"{src}: bounds.eps_bound must be a number >= 0 (N m) or 'breakaway', got {eps!r}")
    sm = doc.summary.given() if doc.summary else {}
    hm = sm.get("heatmap", [])
    keys = [p.key for p in grid + rand]
    if not (isinstance(hm, list) and (len(hm) == 0 or (len(hm) == 2 and all(k in keys for k in hm)))):
        raise ConfigError(f"{src}: summary.heatmap must be two of the swept keys {keys}, got {hm!r}")
    spec = SweepSpec(
        name=name, scenario=scenario, grid=grid, random=rand, seed=sw.get("seed", 0), samples=samples,
        chunk_size=sw.get("chunk_size", 100),
        e_max=_nonneg(st.e_max, "spec", "e_max", math.nan, src, positive=True),
        rms_e_max=_nonneg(st.rms_e_max, "spec", "rms_e_max", math.nan, src, positive=True),
        eps_bound=eps,
        disturbance_bound=_disturbance_bound(bt.disturbance_bound, scenario, grid + rand, src, notices),
        w_bound=_nonneg(bt.w_bound, "bounds", "w_bound", math.nan, src),
        rtol=_nonneg(bt.rtol, "bounds", "rtol", 1e-3, src),
        realised_rtol=_nonneg(bt.realised_rtol, "bounds", "realised_rtol", 0.1, src),
        target=sm.get("target", "max_e_last"), heatmap=tuple(hm), bins=sm.get("bins", 8),
        worst=sm.get("worst", 5), source=src, description=sw.get("description", ""), _base=flat,
        notices=tuple(notices),
    )
    for note in notices:
        warnings.warn(note, ScenarioMismatchWarning, stacklevel=2)
    if spec.n_runs > MAX_RUNS:
        raise ConfigError(f"{src}: {spec.n_runs} runs (grid {spec.grid_size} x samples {samples}) "
                          f"is more than {MAX_RUNS}")
    # every grid corner must make a valid scenario: fail before any run
    corners = list(itertools.product(*[(min(p.values), max(p.values)) for p in grid])) or [()]
    for corner in corners[:64]:
        vals = {p.column: np.array([v]) for p, v in zip(grid, corner)}
        vals.update({p.column: np.array([p.a if p.kind != "normal" else p.a]) for p in rand})
        vals["run"] = np.array([0])
        try:
            spec.scenario_for(vals, 0)
        except ConfigError as exc:
            raise ConfigError(f"{src}: a grid corner makes an invalid scenario: {exc}") from None
    return spec


def load_sweep(path: str | Path) -> SweepSpec:
    """Read a sweep spec TOML file (its ``sweep.scenario`` is resolved relative to it).

    Parameters
    ----------
    path : path-like
        The spec file.

    Returns
    -------
    SweepSpec

    Raises
    ------
    ConfigError
        On a missing file, a TOML syntax error or a bad key/value (names the file and key).
    """
    p = Path(path)
    try:
        text = regular_input(p, max_bytes=CONFIG_MAX_BYTES).read_text(encoding="utf-8")  # a stream: read once, capped
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such sweep spec") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file") from None
    try:
        data = loads_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None
    return sweep_from_dict(data, source=str(p), base_dir=p.parent)
