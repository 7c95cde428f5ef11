"""Run a recipe: the fit, the parametric baselines, the learning-rate bounds, the gain checks
and the closed-loop runs, gathered in one typed :class:`Study` that the report is built from.

Nothing is computed in the template: every number and array it shows is a field here.
"""

from __future__ import annotations

import hashlib
import math
import os
import platform
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from .._repr import short_repr
from ..errors import ConfigError, FSNNInputError, FSNNWarning, ScenarioMismatchWarning
from .recipe import Recipe
from .verdict import VerdictRow, closed_loop_rows, identification_rows, slip_mask

__all__ = ["Study", "FitPart", "IdentPart", "Baseline", "RunPart", "VerdictRow", "run_study",
           "LR_BOUND_ROWS", "identification_evidence", "replay_fit"]

#: (field of LearningRateBounds, formula, meaning) of the learning-rate table
LR_BOUND_ROWS = (
    ("eta_max_sample", "2 / sup ||phi||^2", "per-sample stability of the delta rule (any data)"),
    ("eta_max_mean", "2 / lambda_max(R)", "mean-dynamics stability (batch gradient on this data)"),
    ("eta_max_trace", "2 / tr(R)", "conservative version of the mean-dynamics bound"),
)
_DEPENDENCIES = ("numpy", "scipy", "pandas", "numba", "control", "casadi", "matplotlib", "jinja2",
                 "weasyprint")


@short_repr("name", "rmse_estimation", "rmse_validation")
@dataclass
class Baseline:
    """A parametric friction model fitted to the same ``(velocity, friction)`` pairs.

    Attributes
    ----------
    name : str
        Model name (``coulomb``, ``stribeck``, ...).
    model : FrictionModel or None
        The fitted model (None when the fit failed).
    params : dict
        Fitted parameters (SI units).
    rmse_estimation, rmse_validation : float
        RMS error on the estimation and validation parts (friction unit); the parameters are
        fitted on at most 5000 evenly spread estimation samples.
    message : str
        ``least_squares``'s message or the error.
    """

    name: str
    model: Any
    params: dict[str, float]
    rmse_estimation: float
    rmse_validation: float
    message: str


@short_repr("velocity_name", "n_estimation", "source")
@dataclass
class FitPart:
    """The offline identification.

    Attributes
    ----------
    result : FitResult
        The reported fit (``[fit].method``).
    delta : FitResult
        The delta-rule fit (its ``model.loss_history_`` is the learning curve).
    t : ndarray
        Time of each row (s), or the row index when the log has no time column.
    y, y_hat : ndarray
        Target and the reported fit's prediction (target unit).
    friction, friction_hat : ndarray
        Target minus the fitted linear terms, and the FSNN part of the prediction.
    velocity : ndarray
        The velocity axis of friction plots.
    truth : ndarray or None
        The true friction column, when the recipe names one.
    n_estimation : int
        Rows ``[:n_estimation]`` are the estimation part, the rest validation.
    velocity_name, target_unit, velocity_unit : str
    grid_v, grid_f : ndarray or None
        The FSNN as a curve of velocity (single-input networks only).
    source, source_sha256 : str
        The log's file name (or the simulated scenario) and the SHA-256 of its bytes.
    slip : ndarray of bool
        Rows where the axis slips (``|velocity| >= stick_velocity``): where friction is a
        function of velocity, the rows ``fit_quality`` judges.
    stick_velocity : float
        The stuck band (velocity unit).
    target_name : str
        The target column.
    axis : str or None
        ``"translational"``, ``"rotational"`` or None (unknown), as the fit read it from the
        log's units (the model file's ``axis``).
    log_path : str
        The log the fit read (a temporary file for a simulated scenario: valid only while
        the study runs).
    selection : SelectResult or None
        The cross-validated choice of ``[fit].select``.
    validation_logs : list of dict or None
        Scores on the logs of ``[fit].validation_logs`` (see
        :func:`fsnn_toolbox.ident.validate_on_logs`).
    full : Dataset or None
        The whole loaded log, before the fit's exclusions (the events and the low-speed
        samples are read from it).
    near : ndarray of bool or None
        Rows within ``[fit].exclude_transitions`` s of a stick/slip transition (None without
        that key): there the one-step residual is the derivative filter's smear.
    """

    result: Any
    delta: Any
    t: np.ndarray
    y: np.ndarray
    y_hat: np.ndarray
    friction: np.ndarray
    friction_hat: np.ndarray
    velocity: np.ndarray
    truth: np.ndarray | None
    n_estimation: int
    velocity_name: str
    target_unit: str
    velocity_unit: str
    grid_v: np.ndarray | None
    grid_f: np.ndarray | None
    source: str = ""
    source_sha256: str = ""
    slip: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    stick_velocity: float = math.nan
    target_name: str = ""
    axis: str | None = None
    log_path: str = ""
    selection: Any = None
    validation_logs: list[dict[str, Any]] | None = None
    full: Any = None
    near: np.ndarray | None = None


@short_repr("label", "kind", "n_neurons")
@dataclass
class RunPart:
    """One closed-loop run.

    Attributes
    ----------
    label : str
    result : SimulationResult
    kind : str
        Controller kind.
    n_neurons : int or None
    metrics : dict
        From the run's ``SimulationResult.summary`` (the sim stage's windows):
        ``rms_e_first``, ``rms_e_last`` (rad), ``max_e`` (rad, whole run), ``fric_rmse_last``
        (N m, adaptive part against the true friction; NaN for non-adaptive controllers),
        ``settle_s`` (s, NaN when not converged).  Computed here from the logged signals,
        over the last ``last_window`` s of the log, because the summary has no such figure:
        ``max_e_last`` (rad), ``rms_tau`` and ``rms_tau_last`` (N m); and ``duration`` (s).
    moments : list of (float, ndarray, ndarray)
        ``(t_k, q_dot, W(t_k)^T phi(x))`` over the evaluation window, in time order (FSNN
        runs with a weight history); ``x`` are the FSNN inputs logged in the window.
    window : tuple of float
        The evaluation window ``(t0, t1)`` in s.
    """

    label: str
    result: Any
    kind: str
    n_neurons: int | None
    metrics: dict[str, float]
    moments: list[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=list)
    window: tuple[float, float] = (0.0, 0.0)


@short_repr("title=recipe.title", "passed", "seconds")
@dataclass
class Study:
    """Everything a report shows, computed once from a :class:`Recipe`.

    Attributes
    ----------
    recipe : Recipe
    fit : FitPart
    baselines : list of Baseline
    lr_rows : list of dict
        ``name, formula, meaning, value, used`` for each learning-rate bound, and the rate used.
    eps : EpsBound
    gains : GainCheck
    runs : list of RunPart
    verdict_rows : list of VerdictRow
    passed : bool
        Every verdict row passed.
    provenance : dict
        Versions, platform, seeds, hashes, the command.
    seconds : dict
        Wall time of each section, s.
    warnings : list of str
        Warnings raised while the study ran (ill-conditioning, sampling), one line each.
    ident : IdentPart or None
        Residual analysis and simulation error of the fit.
    machine : MachineStudy or None
        The recipe's ``[machine]`` replay and twin runs on the fitted model (their checks
        are in ``verdict_rows``).
    hunting : HuntingStudy or None
        The recipe's ``[hunting]`` loop simulated past its transient, with the predictions.
    robustness : tuple or None
        ``(RobustnessSummary, runs table)`` of the ``[robustness]`` sweep folder (read, not
        rerun).
    """

    recipe: Recipe
    fit: FitPart
    baselines: list[Baseline]
    lr_rows: list[dict[str, Any]]
    eps: Any
    gains: Any
    runs: list[RunPart]
    verdict_rows: list[VerdictRow]
    passed: bool
    provenance: dict[str, Any]
    seconds: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    ident: IdentPart | None = None
    machine: Any = None
    hunting: Any = None
    robustness: Any = None

    @property
    def units(self) -> dict[str, str]:
        """Units of the identified axis's quantities for printing (``position``, ``velocity``,
        ``force``, ``inertia``, ``damping``, ``stiffness``, ...), from the log's axis kind;
        ``"unknown unit"`` for each when the log does not tell."""
        from ..data.units import axis_units, show_unit

        return {k: show_unit(v) for k, v in axis_units(self.fit.axis).items()}

    def in_units(self, text: str) -> str:
        """``text`` with the design stage's rotational units rewritten for the fit's axis
        (``"unknown unit"`` when the axis is unknown).

        Parameters
        ----------
        text : str
            Text in rotational SI units (what the design stage prints).

        Returns
        -------
        str
        """
        from ..data.units import translate_units

        return translate_units(text, self.fit.axis)

    @property
    def verdict(self) -> str:
        """``"PASS"`` when every check passed, else ``"FAIL"``."""
        return "PASS" if self.passed else "FAIL"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (verdict, checks, fit metrics, units, residual analysis,
        simulation error, runs)."""
        from ..data.units import UNKNOWN_UNIT

        return {
            "name": self.recipe.name,
            "verdict": self.verdict,
            "checks": [r.to_dict() for r in self.verdict_rows],
            "fit": self.fit.result.to_dict() | {"loss_history": None},
            "selection": self.fit.selection.to_dict() if self.fit.selection is not None else None,
            "validation_logs": self.fit.validation_logs,
            "axis": self.fit.axis,
            "units": {k: (None if v == UNKNOWN_UNIT else v) for k, v in self.units.items()},
            "resid": self.ident.resid.to_dict() if self.ident and self.ident.resid else None,
            "simulation_error": (self.ident.compare.to_dict() if self.ident and self.ident.compare
                                 else None),
            "runs": [{"label": r.label, "kind": r.kind, "n_neurons": r.n_neurons,
                      "status": r.result.status, **r.metrics} for r in self.runs],
            "provenance": self.provenance,
            "seconds": dict(self.seconds),
        }


@dataclass
class IdentPart:
    """Residual analysis (MATLAB's ``resid``) and simulation error (``compare``) of the fit.

    Attributes
    ----------
    resid : ResidAnalysis or None
        One-step residuals ``y - y_hat`` of the validation part (the estimation part when
        there is none), against the first FSNN input; None with fewer than 4 samples.
    resid_part : str
        ``"validation"`` or ``"estimation"``.
    compare : CompareResult or None
        The fitted plant simulated from the logged drive (the target column) against the
        logged position (:func:`fsnn_toolbox.ident.compare_log`), when the log allows it.
    compare_note : str
        Why there is no simulation (empty when there is one).
    """

    resid: Any
    resid_part: str
    compare: Any = None
    compare_note: str = ""


# ---------------------------------------------------------------------------- helpers
def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _versions() -> dict[str, str]:
    from .._version import __version__

    out = {"fsnn_toolbox": __version__, "python": platform.python_version()}
    for name in _DEPENDENCIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _simulated_log(recipe: Recipe, folder: Path) -> Path:
    """Simulate ``[data].scenario`` and write its signals as a CSV log in ``folder``."""
    from ..data import write_log
    from ..sim import load_scenario, simulate

    d = recipe.data
    assert d.scenario is not None
    sc = load_scenario(d.scenario)
    if d.scenario_duration is not None:
        sc = sc.with_overrides({"time.duration": d.scenario_duration})
    res = simulate(sc)
    path = folder / f"{sc.name}.csv"
    write_log(res.to_frame(), path)
    return path


def _fit(recipe: Recipe, folder: Path) -> FitPart:
    from ..model.workflow import fit_dataset, load_fit_data

    d, f = recipe.data, recipe.fit
    path = d.path if d.path is not None else _simulated_log(recipe, folder)
    derived = d.time is not None and d.position is not None
    vel_name = d.velocity or f.inputs[0]
    # the log is loaded once: the fit's columns, the velocity axis and the true friction
    extra = [c for c in (vel_name, d.truth, f.curve_input) if c is not None]
    need = [c for c in dict.fromkeys([f.target, *f.inputs, *f.linear, *extra])
            if not (derived and c in ("velocity", "acceleration"))]
    keep = set(need) | {c for c in (d.time, d.position) if c}  # the loaded columns' units
    loaded = load_fit_data(path, target=f.target, inputs=f.inputs, linear=f.linear, time=d.time,
                           position=d.position, cutoff=d.cutoff, edge=d.edge, decimate=d.decimate,
                           units={k: v for k, v in d.units.items() if k in keep} or None,
                           extra_columns=extra)
    common: dict[str, Any] = dict(
        target=f.target, inputs=f.inputs, linear=f.linear, position=d.position,
        valid_fraction=f.valid_fraction, exclude_below=f.exclude_below,
        exclude_transitions=f.exclude_transitions,
        stick_velocity=f.stick_velocity if f.exclude_transitions is not None else None,
        n_harmonics=f.n_harmonics,
        form=f.form, jump=f.jump, jump_kind=f.jump_kind, ridge=f.ridge,
        learning_rate_fraction=f.learning_rate_fraction, random_state=f.random_state,
    )
    shaped: dict[str, Any] = {}
    if f.shape is not None:
        shaped["shape"] = f.shape
    if f.smoothness:
        shaped["smoothness"] = f.smoothness
    selection = None
    if f.select:
        from ..ident.select import default_criterion, select_hyperparameters

        crit = default_criterion(d.time, d.position, f.linear, f.stick_band)
        sel_kw = {k: v for k, v in common.items() if k not in ("random_state", "learning_rate_fraction")}
        two_sel: dict[str, Any] = ({"stick_band": f.stick_band, "min_stuck": f.min_stuck,
                                    "curve_input": f.curve_input} if f.stick_band else {})
        selection = select_hyperparameters(
            path, f.select, criterion=crit, time=d.time, cutoff=d.cutoff, edge=d.edge, decimate=d.decimate,
            units={k: v for k, v in d.units.items()
                   if k in keep - {d.truth, d.velocity} | {f.curve_input, *f.inputs}} or None,
            **sel_kw, **two_sel, **shaped)
        for k, v in selection.best.items():
            (common if k in common else shaped)[k] = v
    two: dict[str, Any] = ({"stick_band": f.stick_band, "min_stuck": f.min_stuck, "curve_input": f.curve_input}
                           if f.stick_band else {})
    res = fit_dataset(loaded, method=f.method, epochs=f.delta_epochs, **common, **shaped, **two)
    # the delta rule's learning curve, projected onto the same shape (no smoothness: a
    # least-squares penalty)
    dshape = {k: v for k, v in shaped.items() if k != "smoothness"}
    delta = res if f.method == "delta" else fit_dataset(loaded, method="delta",
                                                        epochs=f.delta_epochs, **common, **dshape)
    validation_logs = None
    if f.validation_logs:
        from ..ident.select import validate_on_logs
        from ..model.modelfile import model_from_dict

        validation_logs = validate_on_logs(model_from_dict(res.document), f.validation_logs)
    # the stuck band of the whole loaded log (as find_transitions takes it)
    stick = slip_mask(loaded.column(vel_name), f.stick_velocity)[1]
    ds = res.dataset  # the rows the fit used (after the exclusions), in time order
    model = res.model
    X = ds.matrix(res.columns)
    y = ds.column(f.target)
    y_hat = model.predict(X)
    lin = X[:, len(f.inputs):] @ model.linear_coef_ if f.linear else np.zeros_like(y)
    t = ds.column(d.time) if d.time else np.arange(len(y), dtype=float)
    grid_v = grid_f = None
    if len(res.inputs) == 1 and vel_name == res.inputs[0]:
        lo, hi = model.basis_.domain[0]
        grid_v = np.linspace(lo, hi, 801)
        Xg = np.zeros((grid_v.size, len(res.columns)))
        Xg[:, 0] = grid_v
        grid_f = model.predict(Xg)
    return FitPart(
        result=res, delta=delta, t=t, y=y, y_hat=y_hat, friction=y - lin, friction_hat=y_hat - lin,
        velocity=ds.column(vel_name), truth=ds.column(d.truth) if d.truth else None,
        n_estimation=res.n_estimation, velocity_name=vel_name,
        target_unit=ds.units.get(f.target, ""), velocity_unit=ds.units.get(vel_name, ""),
        grid_v=grid_v, grid_f=grid_f,
        source=str(d.path.name) if d.path is not None else f"simulated: scenario {d.scenario}",
        source_sha256=_file_sha256(path),
        slip=slip_mask(ds.column(vel_name), stick)[0], stick_velocity=stick,
        target_name=f.target, axis=res.document.get("axis"), log_path=str(path), full=loaded,
        near=_near(recipe, loaded, t), selection=selection, validation_logs=validation_logs,
    )


def _near(recipe: Recipe, full: Any, t: np.ndarray) -> np.ndarray | None:
    """Rows at times ``t`` within ``[fit].exclude_transitions`` of a transition of ``full``."""
    from ..data import find_transitions
    from ..data.transitions import near_transitions

    d, f = recipe.data, recipe.fit
    if f.exclude_transitions is None or not d.time:
        return None
    tr = find_transitions(full.column(d.time), full.column(f.inputs[0]), stick_velocity=f.stick_velocity)
    return near_transitions(t, tr.times, f.exclude_transitions)


def _ident(recipe: Recipe, fp: FitPart) -> IdentPart:
    """Residual analysis of the one-step fit and, when the log has time and position and the
    model an acceleration term, the simulation error of the fitted plant on the whole log."""
    from ..errors import SimulationError
    from ..ident import compare_log
    from ..model.modelfile import SavedModel
    from ..model.resid import resid

    n = fp.n_estimation
    part = "validation" if n < fp.y.size - 3 else "estimation"
    sl = slice(n, None) if part == "validation" else slice(0, n)
    e = (fp.y - fp.y_hat)[sl]
    ra = resid(e, fp.velocity[sl], input_name=fp.velocity_name) if e.size > 3 else None
    d, f = recipe.data, recipe.fit
    if not (d.time and d.position):
        return IdentPart(ra, part, None, "not simulated: the recipe's [data] names no time and "
                         "position columns, so there is no measured position to compare with")
    if "acceleration" not in f.linear:
        return IdentPart(ra, part, None, "not simulated: the model has no acceleration term "
                         "(no mass or inertia to integrate)")
    res = fp.result
    doc = res.document
    saved = SavedModel(estimator=res.model, target=res.target, inputs=list(res.inputs),
                       linear=list(res.linear), units=dict(doc.get("units") or {}),
                       data=dict(doc.get("data") or {}), axis=doc.get("axis"))
    try:
        cmp = compare_log(saved, fp.log_path, mode="simulation", baselines=False)
    except (FSNNInputError, SimulationError) as exc:
        return IdentPart(ra, part, None, f"not simulated: {exc}")
    return IdentPart(ra, part, cmp, "")


def _baselines(recipe: Recipe, fp: FitPart) -> list[Baseline]:
    from ..sim.friction import baseline_scale, fit_baseline

    v, fr, n = fp.velocity, fp.friction, fp.n_estimation
    ve, fe = v[:n], fr[:n]
    scale = baseline_scale(ve, fe)  # each kind's starting point (FrictionModel.baseline_start)
    # least squares on at most 5000 evenly spread estimation samples (the RMSEs below use all)
    sub = np.linspace(0, n - 1, min(n, 5000)).astype(int) if n else np.arange(0)
    out = []
    for name in recipe.fit.baselines:
        try:
            m = fit_baseline(name, ve[sub], fe[sub], scale=scale)
            pred = np.asarray(m(v), dtype=float)
            info = m.fit_
            out.append(Baseline(name, m, m.params, _rms(fe - pred[:n]), _rms(fr[n:] - pred[n:]),
                                info.message if info else ""))
        except (ValueError, ArithmeticError) as exc:
            out.append(Baseline(name, None, {}, math.nan, math.nan, f"fit failed: {exc}"))
    return out


def _lr_rows(fp: FitPart) -> list[dict[str, Any]]:
    m = fp.delta.model
    b = m.lr_bounds_
    used = float(m.learning_rate_)
    rows = []
    for key, formula, meaning in LR_BOUND_ROWS:
        val = getattr(b, key)
        rows.append({"name": key, "formula": formula, "meaning": meaning,
                     "value": math.nan if val is None else float(val),
                     "used": key == "eta_max_sample"})
    rows.append({"name": "learning_rate", "formula": f"{m.learning_rate_fraction:g} x eta_max_sample",
                 "meaning": "the rate the delta rule ran with", "value": used, "used": True})
    return rows


def _gains(recipe: Recipe, fp: FitPart) -> tuple[Any, Any]:
    from ..design import EpsBound, check_gains, eps_from_residuals, weight_bound

    c = recipe.checks
    if c is None:  # an identification-only recipe
        return None, None
    for note in c.notices:  # a hand-typed design value that the simulated scenario contradicts
        warnings.warn(note, ScenarioMismatchWarning, stacklevel=2)
    model = fp.result.model
    if c.eps_bound == "fit":
        # 200 resamples: the interval of a high quantile is a side note to eps_N = max |res|.
        # With the two-stage fit the rows hold the transitions' windows, where the residual
        # is the derivative filter's smear, not the friction's reconstruction error; and the
        # stuck samples (left out of the curve's fit) must be covered, since the closed loop
        # sticks: there the friction is set-valued, and a stuck sample's error is the drive's
        # distance to the model's band [F(0-), F(0+)] (0 inside it)
        res = fp.y - fp.y_hat
        band = _model_band(fp)
        if recipe.fit.stick_band and fp.full is not None and recipe.data.time and band is not None:
            from ..data import stick_events

            full, f = fp.full, recipe.fit
            ev = stick_events(full.column(recipe.data.time), full.column(f.inputs[0]),
                              full.column(f.target), stick_velocity=f.stick_velocity,
                              **({"min_stuck": f.min_stuck} if f.min_stuck is not None else {}))
            stuck = ev.stuck_mask(len(full))
            X = full.matrix(fp.result.columns)[stuck]
            lin = X[:, len(f.inputs):] @ model.linear_coef_ if f.linear else 0.0
            fr = full.column(f.target)[stuck] - lin
            res = np.concatenate([res[~fp.near] if fp.near is not None else res,
                                  fr - np.clip(fr, band[0], band[1])])
        eps = eps_from_residuals(res, seed=recipe.seed, n_boot=200,
                                 w_bound=weight_bound(model.weights_))
    else:
        eps = EpsBound(eps_bound=float(c.eps_bound), source="given")
    opts = dict(c.options)
    opts.setdefault("phi_norm_sq", float(model.basis_.phi_norm_sq))
    if "torque_limit" in opts:
        opts.setdefault("friction_max", float(np.max(np.abs(fp.friction))))
    try:
        gc = check_gains(inertia=c.inertia, kv=c.kv, lam=c.lam, eps_bound=eps, seed=recipe.seed,
                         **opts)
    except FSNNInputError as exc:
        raise ConfigError(f"{recipe.source}: [checks]: {exc}") from None
    return eps, gc


def _run_inputs(res: Any, names: tuple[str, ...]) -> np.ndarray:
    cols = []
    for nm in names:
        if nm in res.columns:
            cols.append(res[nm])
        elif nm == "q_d_ddot":
            cols.append(np.gradient(res["q_d_dot"], res.t))
        else:  # pragma: no cover - every FSNN input but q_d_ddot is logged
            raise KeyError(nm)
    return np.column_stack(cols)


def _settle_s(summary: dict[str, Any]) -> float:
    from .verdict import weights_converged_of

    # without the sim stage's convergence criterion there is no settle time (a figure tied
    # to the run's end is not one)
    conv, t, reported = weights_converged_of(summary)
    return t if (reported and conv and t is not None) else math.nan


def _closed_loop(recipe: Recipe, progress: Callable[[str], None]) -> list[RunPart]:
    """Every ``[[closed_loop.run]]``, one after the other, in the recipe's order."""
    n = len(recipe.closed_loop.runs)
    out = []
    for i in range(n):
        out.append(_closed_loop_run(recipe, i))
        progress(f"closed loop {i + 1}/{n}: {out[-1].label} ({out[-1].result.status})")
    return out


def _closed_loop_run(recipe: Recipe, i: int) -> RunPart:
    from ..sim import load_scenario, simulate

    cl = recipe.closed_loop
    spec = cl.runs[i]
    key = f"[closed_loop.run.{i}]"
    try:
        sc = load_scenario(spec.scenario)
        ov = dict(spec.overrides)
        if cl.duration is not None:
            ov["time.duration"] = cl.duration
            for w in ("first_window", "last_window"):
                ov[f"metrics.{w}"] = min(float(sc.metrics[w]), cl.duration / 2)
        if ov:
            sc = sc.with_overrides(ov)
    except ConfigError as exc:
        raise ConfigError(f"{recipe.source}: {key}: {exc}") from None
    res = simulate(sc, log_weights=True, raise_on_failure=False)
    t = res.t
    last_w = float(sc.metrics["last_window"])
    last = t >= t[-1] - last_w - 1e-9 if t.size else t.astype(bool)
    e, tau = res["e"], res["tau"]
    kind = sc.controller.kind
    adaptive = kind in ("pd_fsnn", "regressor", "exact")
    m = res.summary  # the sim stage's metrics, over its first and last windows
    metrics = {
        "rms_e_first": m["rms_e_first"], "rms_e_last": m["rms_e_last"],
        # not in the summary: the largest |e| and the torque over the last window
        "max_e_last": float(np.max(np.abs(e[last]))) if np.any(last) else math.nan,
        "max_e": m["max_abs_e"] if t.size else math.nan,
        "rms_tau": _rms(tau), "rms_tau_last": _rms(tau[last]),
        "fric_rmse_last": m["fsnn_friction_rmse_last"] if adaptive else math.nan,
        # the sim stage's settle time (None there when not converged): NaN in the table
        "settle_s": _settle_s(res.summary),
        "last_window": last_w,
        "duration": float(t[-1]) if t.size else 0.0,
    }
    part = RunPart(label=spec.label or sc.name, result=res, kind=kind,
                   n_neurons=res.basis.n_neurons if res.basis is not None else None,
                   metrics=metrics)
    if res.basis is not None and res.weights_history is not None and res.status == "ok":
        window = min(cl.window, float(t[-1]))
        if cl.window > float(t[-1]) + 1e-9:
            warnings.warn(f"closed_loop.window = {cl.window:g} s is longer than run {part.label!r} "
                          f"({float(t[-1]):g} s): the whole run is used", FSNNWarning, stacklevel=2)
        sel = t >= t[-1] - window - 1e-9
        X = _run_inputs(res, tuple(sc.controller.inputs))[sel]
        phi = res.basis.evaluate(X)
        v = res["q_dot"][sel]
        for tk in cl.moments:
            if tk > t[-1] + 1e-9:
                warnings.warn(f"closed_loop.moments: {tk:g} s is after the end of run "
                              f"{part.label!r} ({float(t[-1]):g} s); not plotted", FSNNWarning,
                              stacklevel=2)
                continue
            k = int(np.argmin(np.abs(t - tk)))
            # in time order: with two inputs the frozen network is not a function of
            # velocity alone (it traces a loop over one period)
            part.moments.append((float(t[k]), v, phi @ res.weights_history[k]))
        part.window = (float(t[-1] - window), float(t[-1]))
        if kind == "pd_fsnn":
            metrics["eps_network"] = _network_eps(phi, res["friction"][sel])
    return part


def _network_eps(phi: np.ndarray, friction: np.ndarray) -> float:
    """``eps_N`` of the network a PD + FSNN run adapts: ``max |F - W*^T phi|`` over the
    window, with ``W*`` the least-squares weights of that basis for the plant's friction
    ``F`` along the run (N m).

    The Lyapunov bound holds for the reconstruction error of the network in the loop, whose
    inputs and basis are the controller's (not the identified model's, which may have a jump
    neuron the online network lacks: then the Gibbs floor, about half the jump, remains).
    Least-squares weights are not the minimax ones, so this is an upper estimate of the
    smallest ``eps_N`` of that basis on the window.
    """
    if phi.shape[0] == 0 or not np.all(np.isfinite(friction)):
        return math.nan
    w, *_ = np.linalg.lstsq(phi, friction, rcond=None)
    return float(np.max(np.abs(friction - phi @ w)))


#: design checks that pass when the value is at least the limit (the others: at most)
_AT_LEAST = frozenset({"dead_zone_width"})


def _model_band(fp: FitPart) -> tuple[float, float] | None:
    """The fitted curve's one-sided limits at rest, when it is a function of velocity alone."""
    model = fp.result.model
    b = model.basis_
    if b.n_inputs != 1:
        return None
    x = np.zeros((2, len(fp.result.columns)))
    eps = 1e-12 * max(1.0, abs(b.domain[0][1] - b.domain[0][0]))
    x[:, 0] = (-eps, eps)
    lo, hi = model.predict(x)
    return float(lo), float(hi)


def replay_fit(scenario: Any) -> tuple[float, str]:
    """FIT of the tracking error of a replayed logged loop, simulated against logged.

    In closed loop the position is mostly the reference, so the position's own FIT is high
    for any plant that the controller can drive; the tracking error ``q_d - q`` is what the
    plant's friction decides.

    Parameters
    ----------
    scenario : Scenario
        With a ``[replay]`` table naming the measured position.

    Returns
    -------
    (float, str)
        The FIT in % (NaN when the run did not finish) and what was compared.
    """
    from ..model.metrics import fit_metrics
    from ..sim import simulate

    res = simulate(scenario, raise_on_failure=False)
    rs = scenario.replay
    name = scenario.name
    if res.status != "ok" or rs is None or rs.position is None:
        why = (f"the replay did not finish (status {res.status})" if res.status != "ok"
               else "the replay scenario names no measured position ([replay].position)")
        return math.nan, f"replay of {name}: {why}"
    q_meas = rs.measured(rs.position, res.t)
    m = fit_metrics(res["q_d"] - q_meas, res["q_d"] - res["q"])
    mq = fit_metrics(q_meas, res["q"])
    return m.fit_percent, (
        f"replay of the logged loop ({name}: its reference and controller, "
        f"{res.t[-1] - res.t[0]:.4g} s): FIT of the tracking error q_d - q, simulated against "
        f"logged (the position's own FIT, {mq.fit_percent:.2f} %, is mostly the reference's)")


def _replay_fit(recipe: Recipe, fp: FitPart) -> tuple[float, str]:
    """:func:`replay_fit` of ``[verdict].replay`` with the fitted model as the plant."""
    from ..errors import ModelFileError, ParameterError
    from .machine import scenario_on_model

    path = recipe.verdict.replay
    assert path is not None
    with tempfile.TemporaryDirectory(prefix="fsnn-replay-") as tmp:
        mf = Path(tmp) / "fitted_model.json"
        fp.result.save(mf)
        try:
            sc = scenario_on_model(path, mf)
        except (ConfigError, ModelFileError, ParameterError) as exc:
            return math.nan, f"replay of {path.name} on the fitted model: cannot be built: {exc}"
        return replay_fit(sc)


def identification_evidence(recipe: Recipe, fp: FitPart, ident: IdentPart | None) -> dict[str, Any]:
    """What the identification checks need beyond the fit's rows (see
    :func:`~fsnn_toolbox.report.verdict.identification_rows`).

    Parameters
    ----------
    recipe : Recipe
    fp : FitPart
    ident : IdentPart or None
        Its free-run simulation (``compare``) serves ``simulation_fit`` without a replay.

    Returns
    -------
    dict
    """
    from ..data import default_cutoff, sampling_frequency, static_band_from_events, stick_events
    from .verdict import filter_decimation

    d, f, vs = recipe.data, recipe.fit, recipe.verdict
    full = fp.full
    ev: dict[str, Any] = {}
    t_full = full.column(d.time) if (full is not None and d.time) else None
    fit_v = f.inputs[0]
    ev["near"] = fp.near
    # decimation of the residual tests: the derivative filter's fs / cutoff
    if vs.whiteness_decimation is not None:
        ev["decimation"], ev["decimation_why"] = vs.whiteness_decimation, " ([verdict].whiteness_decimation)"
    elif t_full is not None and d.position is not None:
        fs = float(sampling_frequency(t_full))
        fc = d.cutoff if d.cutoff is not None else default_cutoff(fs)
        ev["decimation"] = filter_decimation(fs, fc)
        ev["decimation_why"] = f" (fs {fs:.4g} Hz, cutoff {fc:.4g} Hz)"
    else:
        ev["decimation"], ev["decimation_why"] = 1, " (no derivative filter: the velocity is logged)"
    # stick_band: the breakaway events of the whole log
    ev["model_band"] = _model_band(fp)
    if t_full is None:
        ev["events_why"] = "the log has no time column ([data].time): no stuck intervals to time"
    elif ev["model_band"] is None:
        ev["events_why"] = "the model is not a function of the velocity alone"
    else:
        allev = stick_events(
            t_full, full.column(fit_v), full.column(f.target), stick_velocity=f.stick_velocity,
            **({"min_stuck": f.min_stuck} if f.min_stuck is not None else {}))
        # judged on the validation part's events (the two-stage fit takes its band from the
        # estimation part's); all the log's events when the validation part has too few
        t_end = float(fp.t[fp.n_estimation - 1]) if fp.n_estimation else -math.inf
        band = static_band_from_events(allev.select(t_full[allev.stop] > t_end))
        ev["events_part"] = "validation"
        if not band.complete:
            band = static_band_from_events(allev)
            ev["events_part"] = "all (the validation part has fewer than two per side)"
        if band.complete:
            ev["events"] = band
        else:
            ev["events_why"] = (f"the log has {band.n_plus} positive and {band.n_minus} negative "
                                "slip onsets after a stuck interval; the band needs two of each")
    # low_speed_error: the whole log's slipping samples below the stated velocity
    if full is not None and ev["model_band"] is not None:
        vaxis = full.column(fp.velocity_name)
        vmax = float(np.max(np.abs(vaxis))) if vaxis.size else 0.0
        stick = fp.stick_velocity
        v_low = vs.low_speed_velocity if vs.low_speed_velocity is not None else 0.05 * vmax
        sel = (np.abs(vaxis) >= stick) & (np.abs(vaxis) < v_low)
        model = fp.result.model
        if d.truth is not None:
            X = np.zeros((int(np.count_nonzero(sel)), len(fp.result.columns)))
            X[:, 0] = vaxis[sel]
            err = model.predict(X) - full.column(d.truth)[sel]
            against = f"the log's true friction {d.truth} (the model's curve at {fp.velocity_name})"
        else:
            X = full.matrix(fp.result.columns)[sel]
            err = model.predict(X) - full.column(f.target)[sel]
            against = f"the logged {f.target} (one-step residual; the log has no true friction)"
        if vs.low_speed_max is not None:
            limit = vs.low_speed_max
        elif ev.get("events") is not None:
            limit = 0.05 * (ev["events"].f0_plus - ev["events"].f0_minus)
        else:
            limit = 0.1 * float(np.max(np.abs(full.column(f.target))))
        if v_low <= stick:
            ev["low_speed_why"] = (f"the stated velocity {v_low:.4g} is within the stuck band "
                                   f"{stick:.4g}: no slipping samples below it")
        else:
            ev["low_speed"] = {"error": err, "velocity_limit": v_low, "stick_velocity": stick,
                               "limit": limit, "against": against, "velocity_name": fp.velocity_name}
    else:
        ev["low_speed_why"] = "the model is not a function of the velocity alone"
    # simulation_fit: the replay of the logged loop, else the free run
    if vs.replay is not None:
        ev["sim"] = _replay_fit(recipe, fp)
    elif ident is not None and ident.compare is not None:
        c = ident.compare
        ev["sim"] = (c.metrics.fit_percent,
                     f"free run of the fitted model from the logged drive and initial state "
                     f"(fsnn compare): FIT of the position over {c.metrics.n} samples")
    else:
        ev["sim_why"] = ident.compare_note if ident is not None else "not simulated"
    return ev


def _verdict(recipe: Recipe, fp: FitPart, study_gc: Any, runs: list[RunPart],
             ident: IdentPart | None = None, evidence: dict[str, Any] | None = None) -> list[VerdictRow]:
    ev = evidence if evidence is not None else identification_evidence(recipe, fp, ident)
    rows = identification_rows(recipe, fp, ev)
    from ..data.units import translate_units

    ax = fp.axis
    # the design stage writes rotational SI units: rewritten for the identified axis
    if study_gc is None:  # an identification-only recipe: no design, no closed loop
        return rows
    rows += [VerdictRow("design", c.name, float(c.value), float(c.limit),
                        translate_units(c.unit, ax) if c.unit else c.unit, bool(c.passed),
                        translate_units(c.detail, ax), ">=" if c.name in _AT_LEAST else "<=")
             for c in study_gc.checks]
    return rows + closed_loop_rows(runs, study_gc, recipe)


def run_study(recipe: Recipe, *, progress: Callable[[str], None] | None = None,
              command: str | None = None, on_fit: Callable[[Study], None] | None = None) -> Study:
    """Run everything a recipe asks for.

    Parameters
    ----------
    recipe : Recipe
        From :func:`~fsnn_toolbox.report.load_recipe`.
    progress : callable, optional
        Called with one line of text per finished section.
    command : str, optional
        The command line recorded in the reproducibility section (default ``sys.argv``).
    on_fit : callable, optional
        Called in this thread with the study so far (the fit, its baselines, residual
        analysis and gain checks; no closed-loop runs, no verdict yet) while the closed loops
        still run in other threads: :func:`~fsnn_toolbox.report.build_report` draws the fit's
        figures there.

    Returns
    -------
    Study

    Raises
    ------
    ConfigError, DatasetError, ParameterError
        Bad recipe values, an unusable log or bad fit options.
    """
    say = progress or (lambda _msg: None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        study = _run(recipe, say, command, on_fit)
    seen: list[str] = []
    for w in caught:
        line = f"{w.category.__name__}: {w.message}"
        if line not in seen:
            seen.append(line)
            say(f"warning: {line}")
    study.warnings = seen
    return study


def _run(recipe: Recipe, say: Callable[[str], None], command: str | None,
         on_fit: Callable[[Study], None] | None = None) -> Study:
    from concurrent.futures import ThreadPoolExecutor

    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    # the closed-loop runs do not depend on the fit: they run in other threads (the numba
    # kernel releases the GIL) while the fit and the design checks run in this one, one
    # run per core, so that the cores the fit leaves are used too
    n = len(recipe.closed_loop.runs)
    with ThreadPoolExecutor(max_workers=max(1, min(n, os.cpu_count() or 1)),
                            thread_name_prefix="fsnn-closed-loop") as pool:
        t_cl = time.perf_counter()

        def one(i: int) -> tuple[RunPart, float]:
            part = _closed_loop_run(recipe, i)
            say(f"closed loop {i + 1}/{n}: {part.label} ({part.result.status})")
            return part, time.perf_counter()

        pending = [pool.submit(one, i) for i in range(n)]
        try:
            with tempfile.TemporaryDirectory(prefix="fsnn-report-") as tmp:
                fp = _fit(recipe, Path(tmp))
                seconds["fit"] = time.perf_counter() - t0
                t1 = time.perf_counter()
                ident = _ident(recipe, fp)  # the (simulated) log still exists here
                seconds["simulation_error"] = time.perf_counter() - t1
            sim_msg = ("simulation error: " + (f"free-run simulation FIT of the position (all samples) "
                                        f"{ident.compare.metrics.fit_percent:.1f} %, RMSE "
                                        f"{ident.compare.metrics.rmse:.4g} "
                                        f"{ident.compare.units.get('output') or 'unknown unit'}"
                                        if ident.compare is not None else ident.compare_note)
                + f" ({seconds['simulation_error']:.1f} s)")
            idf = fp.result.identifiability
            say(f"fit: {fp.result.model.basis_.n_neurons} neurons, one-step FIT on all validation samples "
                f"{fp.result.validation.fit_percent if fp.result.validation else math.nan:.1f} % "
                + ("" if idf is None or idf.determined else
                   f"(the data determines {idf.dimension} of {idf.n_parameters} weight "
                   "directions) ")
                + f"({seconds['fit']:.1f} s)")
            say(sim_msg)
            t1 = time.perf_counter()
            baselines = _baselines(recipe, fp)
            lr = _lr_rows(fp)
            seconds["baselines"] = time.perf_counter() - t1
            say(f"baselines: {', '.join(b.name for b in baselines) or 'none'} "
                f"({seconds['baselines']:.1f} s)")
            t1 = time.perf_counter()
            eps, gc = _gains(recipe, fp)
            seconds["gains"] = time.perf_counter() - t1
            say("gain checks: " + ("none (identification only)" if gc is None else
                                   'passed' if gc.passed else 'failed: ' + ', '.join(gc.failed))
                + f" ({seconds['gains']:.1f} s)")
            # the identification checks' evidence (the replay of the logged loop simulates)
            # does not need the closed loops either
            evidence = identification_evidence(recipe, fp, ident)
            if on_fit is not None:
                on_fit(Study(recipe=recipe, fit=fp, baselines=baselines, lr_rows=lr, eps=eps, gains=gc,
                             runs=[], verdict_rows=[], passed=False, provenance={}, seconds=seconds,
                             ident=ident))
        except BaseException:
            for p in pending:
                p.cancel()
            raise
        done = [p.result() for p in pending]
        runs = [part for part, _t in done]
        # from the start of the study to the last run's end (they overlap the fit)
        seconds["closed_loop"] = max((t for _p, t in done), default=t_cl) - t_cl
    rows = _verdict(recipe, fp, gc, runs, ident, evidence)
    prov = {
        "versions": _versions(),
        "platform": f"{platform.system()} {platform.release()} {platform.machine()}",
        "seeds": {"recipe seed (delta-rule shuffling, certificate starts, bootstrap)": recipe.seed},
        "data_file": fp.source,
        "data_file_sha256": fp.source_sha256,
        "data_columns_sha256": fp.result.data_sha256,
        "recipe_file": str(recipe.source),
        "recipe_sha256": recipe.sha256,
        "command": command if command is not None else " ".join(["fsnn", *sys.argv[1:]])
        if Path(sys.argv[0]).name == "fsnn" else " ".join(sys.argv),
        "built_utc": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "scenarios": [{"label": r.label, "name": r.result.name, "scheme": r.result.scheme}
                      for r in runs],
    }
    study = Study(recipe=recipe, fit=fp, baselines=baselines, lr_rows=lr, eps=eps, gains=gc,
                  runs=runs, verdict_rows=rows, passed=all(r.passed for r in rows), provenance=prov,
                  seconds=seconds, ident=ident)
    if recipe.machine_replay or recipe.machine_twin:
        # the identified machine in closed loop: its checks join the verdict
        from .machine import machine_rows, machine_study_of

        t1 = time.perf_counter()
        study.machine = machine_study_of(recipe, fp.result)
        seconds["machine"] = time.perf_counter() - t1
        study.verdict_rows = rows + machine_rows(study.machine.section)
    if recipe.hunting_scenario is not None:
        from ..sim import load_scenario
        from .hunting import hunting_rows, hunting_study

        t1 = time.perf_counter()
        study.hunting = hunting_study(load_scenario(recipe.hunting_scenario), model_file=recipe.hunting_model)
        seconds["hunting"] = time.perf_counter() - t1
        # its checks join the verdict where the recipe asks ([hunting] expect, max_amplitude)
        study.verdict_rows = study.verdict_rows + hunting_rows(
            study.hunting, expect=recipe.hunting_expect, max_amplitude=recipe.hunting_max_amplitude)
    if recipe.robustness_sweep is not None:
        from ..sweep import read_runs, read_summary

        study.robustness = (read_summary(recipe.robustness_sweep), read_runs(recipe.robustness_sweep))
    study.passed = all(r.passed for r in study.verdict_rows)
    return study
