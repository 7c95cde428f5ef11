"""Hyperparameters by blocked time-series cross-validation, and scores on logs the fit never saw.

:func:`select_hyperparameters` chooses harmonics, ridge, smoothness and the share of the base
period the domain spans (``period_fraction``: at 0.5 the first harmonic is monotone over the
domain, which a shaped fit needs; at 0.9 the default) on the *estimation* part of a log only
(the held-back part is neither fitted nor looked at): the estimation part is cut into ``n_folds`` contiguous blocks in time; for each candidate and each block the FSNN
is fitted by least squares (with the shape constraints, when given) on the other blocks and
scored on the left-out block by

* ``simulation``: the free-run simulation of the block (the model plant driven by the logged
  force from the block's measured initial position and velocity, at the log's own sample
  rate), RMSE of the position; a run that blows up scores infinity;
* ``equation``: the one-step force RMSE on the block.

The score of a candidate is the root mean square of its block scores; the smallest wins,
ties (within 0.1 %) going to the simpler candidate (fewer harmonics, then more ridge and
smoothness).  Contiguous blocks keep the correlation of neighbouring samples out of the
score that random folds would leak.

With ``exclude_transitions``, ``exclude_below`` or the two-stage ``stick_band="events"`` fit,
each fold is the whole fit (:func:`fsnn_toolbox.model.workflow.fit_dataset` with the block
as its ``holdout``): the exclusions, the stick events and the estimation part are the whole
log's; the block's rows are fitted by neither stage, its slip onsets leave the band, and it
is scored on the rows the fit would have used there (for the two-stage fit: every row but
the stuck intervals).

:func:`validate_on_logs` scores a fitted model on other logs by both criteria.
"""

from __future__ import annotations

import itertools
import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError

__all__ = ["SelectResult", "select_hyperparameters", "parse_select", "validate_on_logs", "SELECTABLE",
           "default_criterion"]

#: fit arguments that make each fold a whole fit (the exclusions and the two-stage fit)
_PIPELINE = ("exclude_transitions", "exclude_below", "stick_band")

#: hyperparameters --select can choose, with their estimator parameter names
SELECTABLE = {"harmonics": "n_harmonics", "ridge": "ridge", "smoothness": "smoothness",
              "period_fraction": "period_fraction"}


def parse_select(items: Sequence[str]) -> dict[str, list[Any]]:
    """Parse ``["harmonics=3..12", "ridge=0,1e-3,1e-2"]``.

    ``a..b`` is an integer range (harmonics); otherwise a comma-separated list of numbers.

    Parameters
    ----------
    items : sequence of str

    Returns
    -------
    dict
        Name -> candidate values.

    Examples
    --------
    >>> parse_select(["harmonics=3..5", "ridge=0,0.1"])
    {'harmonics': [3, 4, 5], 'ridge': [0.0, 0.1]}
    """
    out: dict[str, list[Any]] = {}
    for it in items:
        if "=" not in it:
            raise ParameterError(f"--select expects NAME=VALUES (e.g. harmonics=3..12), got {it!r}")
        k, v = (s.strip() for s in it.split("=", 1))
        if k not in SELECTABLE:
            raise ParameterError(f"--select {k!r}: can select {sorted(SELECTABLE)}")
        try:
            if ".." in v:
                a, b = (int(x) for x in v.split(".."))
                vals: list[Any] = list(range(a, b + 1))
            else:
                vals = [int(x) if k == "harmonics" else float(x) for x in v.split(",") if x.strip()]
        except ValueError:
            raise ParameterError(f"--select {it!r}: values must be a..b or a comma-separated list of numbers") from None
        if not vals:
            raise ParameterError(f"--select {it!r}: no candidate values")
        if k == "harmonics" and any(x < 1 for x in vals):
            raise ParameterError(f"--select {it!r}: harmonics must be >= 1")
        if k != "harmonics" and any(not (math.isfinite(x) and x >= 0) for x in vals):
            raise ParameterError(f"--select {it!r}: {k} must be finite and >= 0")
        if k == "period_fraction" and any(not 0 < x <= 1 for x in vals):
            raise ParameterError(f"--select {it!r}: period_fraction must be in (0, 1]")
        out[k] = vals
    return out


@dataclass
class SelectResult:
    """What the cross-validation chose.

    Attributes
    ----------
    best : dict
        Estimator parameters chosen (``n_harmonics``, ``ridge``, ``smoothness``).
    criterion : str
        ``simulation`` or ``equation``.
    n_folds : int
        Contiguous blocks of the estimation part.
    table : list of dict
        One row per candidate: its parameters, its score and each block's.
    unit : str
        Unit of the scores (position unit in simulation, force unit otherwise).
    estimation_span : (float, float)
        Time span of the estimation part the folds cut (the held-back part is after it).
    """

    best: dict[str, Any]
    criterion: str
    n_folds: int
    table: list[dict[str, Any]] = field(default_factory=list)
    unit: str = ""
    estimation_span: tuple[float, float] = (math.nan, math.nan)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"best": dict(self.best), "criterion": self.criterion, "n_folds": self.n_folds,
                "unit": self.unit, "estimation_span": list(self.estimation_span),
                "table": [dict(r) for r in self.table]}

    def summary(self) -> str:
        """One line: the choice and its score."""
        back = {v: k for k, v in SELECTABLE.items()}
        row = next(r for r in self.table if all(r[back[k]] == v for k, v in self.best.items()))
        return (f"selected {', '.join(f'{k}={v:g}' for k, v in self.best.items())} by {self.n_folds}-fold blocked "
                f"cross-validation on the estimation part ({self.criterion} error {row['score']:.4g} {self.unit}; "
                f"{len(self.table)} candidates)")


def _folds(n: int, k: int) -> list[tuple[int, int]]:
    edges = np.linspace(0, n, k + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def default_criterion(time: str | None, position: str | None, linear: Sequence[str],
                      stick_band: str | None = None) -> str:
    """The score ``--select`` (and a recipe's ``select``) uses by default.

    The free-run simulation error needs a time column, a position column and an
    ``acceleration`` linear regressor (the inertia the simulation integrates); without all
    three, the one-step (equation) error.  The two-stage fit of a stick-slip log
    (``stick_band``) is scored one step ahead too: such a log is a closed loop's, and its
    logged torque drives a free run off the measured path at the first stick the model
    times differently (the free run then measures the loop, not the curve).

    Parameters
    ----------
    time, position : str or None
        The log's time and position columns.
    linear : sequence of str
        The linear regressors.
    stick_band : str or None
        The fit's ``stick_band``.

    Returns
    -------
    {"simulation", "equation"}

    Examples
    --------
    >>> default_criterion("t_s", "q_rad", ["acceleration"]), default_criterion("t_s", None, [])
    ('simulation', 'equation')
    """
    if stick_band:
        return "equation"
    return "simulation" if (time and position and "acceleration" in linear) else "equation"


def select_hyperparameters(path: str | os.PathLike[str], candidates: Mapping[str, Sequence[Any]], *,
                           criterion: str = "simulation", n_folds: int = 5, substeps: int = 1,
                           **fit_kwargs: Any) -> SelectResult:
    """Choose FSNN hyperparameters by blocked cross-validation on the estimation part of a log.

    Parameters
    ----------
    path : path-like
        The log.
    candidates : mapping
        ``harmonics``, ``ridge``, ``smoothness``, ``period_fraction`` -> values to try (their product is searched).
    criterion : {"simulation", "equation"}
        Score of a left-out block (see the module docstring).
    n_folds : int
        Contiguous blocks (>= 2).
    substeps : int
        RK4 sub-steps of the simulations.
    **fit_kwargs
        :func:`fsnn_toolbox.model.workflow.fit_log` arguments (``target``, ``inputs``,
        ``linear``, ``time``, ``position``, ``valid_fraction``, ``shape``, ...); the
        candidates override theirs.

    Returns
    -------
    SelectResult
    """
    from ..data import Dataset
    from ..errors import IllConditionedWarning
    from ..model.fsnn import FSNNRegressor
    from ..model.workflow import load_fit_data
    from ..sim.forward import ForwardModel, forward_roles
    from .identify import load_series

    if criterion not in ("simulation", "equation"):
        raise ParameterError(f"selection criterion must be 'simulation' or 'equation', got {criterion!r}")
    if not (isinstance(n_folds, int) and n_folds >= 2):
        raise ParameterError(f"n_folds must be an int >= 2, got {n_folds!r}")
    unknown = sorted(set(candidates) - set(SELECTABLE))
    if unknown:
        raise ParameterError(f"cannot select {unknown[0]!r}: can select {sorted(SELECTABLE)}")
    kw = dict(fit_kwargs)
    target, inputs, linear = kw.pop("target"), list(kw.pop("inputs")), list(kw.pop("linear", ()))
    time, position = kw.get("time"), kw.get("position")
    if criterion == "simulation" and not (time and position):
        raise ParameterError("selection by simulation error needs --time and --position")
    valid_fraction = float(kw.pop("valid_fraction", 0.2))
    load_keys = ("time", "position", "cutoff", "edge", "decimate", "units")
    ds = load_fit_data(path, target=target, inputs=inputs, linear=linear,
                       extra_columns=[kw["curve_input"]] if kw.get("curve_input") else (),
                       **{k: kw.pop(k) for k in load_keys if k in kw})
    cols = inputs + linear
    pipeline = any(kw.get(k) is not None for k in _PIPELINE)
    series = None
    if criterion == "simulation":
        series, _ = load_series(Dataset, ds.spec(), path, target)
    names = sorted(candidates, key=list(SELECTABLE).index)
    combos = list(itertools.product(*[list(candidates[k]) for k in names]))

    def score(m: Any, X: np.ndarray, y: np.ndarray, t0: float, t1: float,
              columns: Sequence[str] = tuple(cols)) -> float:
        """The left-out block's score of a model fitted without it (on ``columns``)."""
        if criterion == "equation":
            return float(np.sqrt(np.mean((y - m.predict(X)) ** 2)))
        assert series is not None
        i0, i1 = np.searchsorted(series.time, [t0, t1])
        part = series.part(int(i0), int(i1) + 1)
        try:
            fm = ForwardModel.from_estimator(m, list(columns), forward_roles(list(columns), ds.units,
                                                                             position=position))
            sim = fm.simulate(part.time, part.drive, float(part.position[0]), float(part.velocity[0]),
                              substeps=substeps, raise_on_error=False)
            err = part.position - sim.position
            return float(np.sqrt(np.mean(err**2))) if sim.ok and np.all(np.isfinite(err)) else math.inf
        except ParameterError:
            return math.inf

    table: list[dict[str, Any]] = []
    if pipeline:
        # the exclusions and the two-stage stick-band fit: each fold is the whole fit
        # (fit_dataset) with the block held out of both stages and of the band
        from ..model.workflow import fit_dataset

        if ds.time is None:
            raise ParameterError("--select with exclude-transitions, exclude-below or stick-band needs --time")
        fk = dict(kw, target=target, inputs=inputs, linear=linear, valid_fraction=valid_fraction)

        def fit(combo: tuple[Any, ...], holdout: tuple[float, float] | None = None) -> Any:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", IllConditionedWarning)
                return fit_dataset(ds, **{**fk, **{SELECTABLE[k]: v for k, v in zip(names, combo)}},
                                   holdout=holdout)

        first = fit(combos[0])  # its estimation part (the exclusions' and the split's) is every fold's
        t_all = first.dataset.column(ds.time)
        t_est = t_all[: first.n_estimation]
        edges = np.linspace(float(t_est[0]), float(t_est[-1]), n_folds + 1)
        blocks = [(float(edges[i]), float(np.nextafter(edges[i + 1], -np.inf)) if i < n_folds - 1
                   else float(edges[-1])) for i in range(n_folds)]
        for combo in combos:
            scores = []
            for a, b in blocks:
                r = fit(combo, (a, b))
                t = r.dataset.column(ds.time)
                rows = (t >= a) & (t <= b)
                X = r.dataset.matrix(r.columns)[rows]
                scores.append(score(r.model, X, r.dataset.column(target)[rows], a, b, r.columns))
            table.append(_row(names, combo, scores))
        span = (float(t_est[0]), float(t_est[-1]))
    else:
        est, _ = ds.split(valid_fraction)  # the held-back part is never touched
        X, y = est.matrix(cols), est.column(target)
        tcol = ds.time
        t_est = est.column(tcol) if tcol else np.arange(len(est), dtype=float)
        folds = _folds(len(est), n_folds)
        for k in (*_PIPELINE, "exclude_column", "stick_velocity", "min_stuck", "curve_input"):
            kw.pop(k, None)
        est_params = {k: v for k, v in kw.items() if k in FSNNRegressor._param_names()}
        rest = sorted(set(kw) - set(est_params))
        if rest:
            raise ParameterError(f"select_hyperparameters: unknown fit argument {rest[0]!r}")
        for combo in combos:
            params = {**est_params, "input_names": cols, "n_linear": len(linear)}
            params.update({SELECTABLE[k]: v for k, v in zip(names, combo)})
            params["jump"] = list(params.get("jump", ()))
            scores = []
            for a, b in folds:
                train = np.r_[0:a, b:len(est)]
                m = FSNNRegressor(**params)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", IllConditionedWarning)
                    m.fit(X[train], y[train])
                scores.append(score(m, X[a:b], y[a:b], float(t_est[a]), float(t_est[b - 1])))
            table.append(_row(names, combo, scores))
        span = (float(t_est[0]), float(t_est[-1])) if len(t_est) else (math.nan, math.nan)
    # simplest among the (near) best: fewer harmonics, then more regularisation
    best_score = min(r["score"] for r in table)
    if not math.isfinite(best_score):
        raise ParameterError("no candidate gave a finite cross-validation score (every model blew up)")
    near = [r for r in table if r["score"] <= best_score * 1.001]
    near.sort(key=lambda r: (r.get("harmonics", 0), -r.get("ridge", 0.0), -r.get("smoothness", 0.0),
                             -r.get("period_fraction", 0.0)))
    best = {k: near[0][k] for k in names}
    unit = ds.units.get(position or "", "") if criterion == "simulation" else ds.units.get(target, "")
    return SelectResult(best={SELECTABLE[k]: v for k, v in best.items()}, criterion=criterion, n_folds=n_folds,
                        table=table, unit=unit, estimation_span=span)


def _row(names: Sequence[str], combo: Sequence[Any], scores: list[float]) -> dict[str, Any]:
    """One candidate's table row: its values, its score (RMS of the blocks') and each block's."""
    total = float(np.sqrt(np.mean(np.square(scores)))) if all(map(math.isfinite, scores)) else math.inf
    return {**dict(zip(names, combo)), "score": total, "folds": scores}


def validate_on_logs(model: Any, paths: Sequence[str | os.PathLike[str]], *, substeps: int = 1,
                     skip: int = 0) -> list[dict[str, Any]]:
    """Score a fitted model on other logs: one-step force error and free-run simulation error.

    Parameters
    ----------
    model : SavedModel or path-like
        The fitted model.
    paths : sequence of path-like
        Logs the fit never saw (loaded like the model's data).
    substeps : int
        RK4 sub-steps of the simulation.
    skip : int
        Leading samples left out of the simulation figures.

    Returns
    -------
    list of dict
        Per log: ``path``, ``one_step`` and ``simulation`` metrics (None with a ``note`` when the
        model cannot be simulated or blew up), ``outside_domain_fraction``.
    """
    from ..errors import DatasetError, ModelFileError, SimulationError
    from .compare import compare_log

    out = []
    for p in paths:
        row: dict[str, Any] = {"path": os.fspath(p)}
        pr = compare_log(model, p, mode="prediction")
        row["one_step"] = pr.metrics.to_dict()
        row["outside_domain_fraction"] = dict(pr.outside_domain)
        try:
            sr = compare_log(model, p, mode="simulation", skip=skip, substeps=substeps)
            row["simulation"] = sr.metrics.to_dict()
            row["simulation_units"] = sr.units.get("output", "")
            row["outside_domain_fraction"].update({"simulated": sr.outside_domain.get("simulated", 0.0)})
            row["baselines"] = {k: (None if v is None else v.to_dict()) for k, v in sr.baselines.items()}
        except (ModelFileError, SimulationError, ParameterError, DatasetError) as exc:
            row["simulation"] = None
            row["note"] = str(exc)
        out.append(row)
    return out
