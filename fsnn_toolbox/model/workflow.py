"""From a logged CSV to a fitted, evaluated and saved FSNN (what ``fsnn fit`` and
``fsnn predict`` do), as Python functions."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._repr import short_repr
from ..data import DERIVED_NAMES, Dataset, load_log, read_header
from ..errors import DatasetError, ParameterError
from .fsnn import FSNNRegressor
from .identify import Identifiability, identifiability
from .lr import DEFAULT_LEARNING_RATE_FRACTION, LearningRateBounds
from .metrics import FitMetrics, fit_metrics, residual_autocorrelation
from .modelfile import SavedModel, load_model, model_to_dict

__all__ = ["FitResult", "PredictResult", "fit_log", "fit_dataset", "load_fit_data", "predict_log"]


@short_repr("target", "inputs", "linear", "n_estimation", "n_validation", "rel_error_est=estimation.relative_error_percent", "rel_error_val=validation.relative_error_percent")
@dataclass
class FitResult:
    """A fitted FSNN with its honest metrics.

    Attributes
    ----------
    model : FSNNRegressor
        The fitted estimator.
    target : str
        Target column.
    inputs, linear : list of str
        Basis inputs and linear regressors.
    estimation : FitMetrics
        Metrics on the estimation part.
    validation : FitMetrics or None
        Metrics on the held-back (last, time-ordered) part; None if ``valid_fraction`` is 0.
    residual_acf : dict
        Residual autocorrelation of the estimation part (see
        :func:`~fsnn_toolbox.model.residual_autocorrelation`).
    lr_bounds : LearningRateBounds
        Learning-rate bounds of the basis on the estimation data.
    dataset : Dataset
        The loaded log after the exclusions (with any further columns loaded beside the
        fit's, see :func:`load_fit_data`): what the report plots.
    n_estimation, n_validation, n_excluded : int
        Rows in each part, and rows dropped by ``exclude_transitions`` and ``exclude_below``.
    data_sha256 : str
        Hash of the columns used (whole log after exclusion).
    document : dict
        The model file's JSON document.
    identifiability : Identifiability or None
        How many of the weights the estimation data determines, and why not all.
    n_transitions : int
        Stick/slip transitions found when ``exclude_transitions`` was given (else 0).
    n_excluded_transitions : int
        Rows dropped within ``+-exclude_transitions`` s of them.
    stick_velocity : float or None
        The stuck band used to find them (velocity unit).
    stick_band : StaticBand or None
        With ``stick_band="events"``: ``F(0+)``, ``F(0-)`` from the breakaway events (the
        fitted curve's one-sided limits at rest are pinned to them).
    stages : dict
        With ``stick_band="events"``: what each stage fitted on which rows (``inertia``:
        the sliding rows, transitions out; ``friction``: every row but the stuck intervals).
    """

    model: FSNNRegressor
    target: str
    inputs: list[str]
    linear: list[str]
    estimation: FitMetrics
    validation: FitMetrics | None
    residual_acf: dict[str, Any]
    lr_bounds: LearningRateBounds
    dataset: Dataset
    n_estimation: int
    n_validation: int
    n_excluded: int
    data_sha256: str
    document: dict[str, Any] = field(default_factory=dict)
    identifiability: Identifiability | None = None
    n_transitions: int = 0
    n_excluded_transitions: int = 0
    stick_velocity: float | None = None
    stick_band: Any = None
    stages: dict[str, Any] = field(default_factory=dict)

    @property
    def columns(self) -> list[str]:
        """Inputs then linear regressors (the columns of ``X``)."""
        return self.inputs + self.linear

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model file (atomically).

        Parameters
        ----------
        path : path-like
            Destination of the JSON model file.
        """
        import json

        from .._files import write_text_atomic

        write_text_atomic(path, json.dumps(self.document, indent=1, allow_nan=False) + "\n")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (what ``fsnn fit --json`` prints)."""
        m = self.model
        return {
            "target": self.target,
            "inputs": self.inputs,
            "linear": dict(zip(self.linear, m.linear_coef_.tolist())),
            "method": m.method,
            "form": m.basis_.form,
            "n_harmonics": list(m.basis_.n_harmonics),
            "n_neurons": m.basis_.n_neurons,
            "phi_norm_sq": m.basis_.phi_norm_sq,
            "domain": [list(d) for d in m.basis_.domain],
            "base_frequency": list(m.basis_.base_frequency),
            "jump": [m.basis_.input_names[j] for j in m.basis_.jump],
            "n_estimation": self.n_estimation,
            "n_validation": self.n_validation,
            "n_excluded": self.n_excluded,
            "n_transitions": self.n_transitions,
            "n_excluded_transitions": self.n_excluded_transitions,
            "stick_velocity": self.stick_velocity,
            "stick_band": self.stick_band.to_dict() if self.stick_band is not None else None,
            "stages": dict(self.stages) or None,
            "identifiability": self.identifiability.to_dict() if self.identifiability else None,
            "metrics": {
                "estimation": self.estimation.to_dict(),
                "validation": self.validation.to_dict() if self.validation else None,
            },
            "residual_whiteness_fraction_outside": self.residual_acf["fraction_outside"],
            "learning_rate_bounds": self.lr_bounds.to_dict(float(m.learning_rate_fraction)),
            "learning_rate": m.learning_rate_,
            "epochs_run": m.n_iter_,
            "loss_history": list(m.loss_history_),
            "lstsq": m.lstsq_info_.to_dict() if m.lstsq_info_ else None,
            "jump_effect": m.jump_effect_,
            "data_sha256": self.data_sha256,
            "axis": self.document.get("axis"),
            "units": self.units(),
        }

    def units(self) -> dict[str, Any]:
        """Units of the target, the inputs and each linear coefficient (``''`` = unknown).

        Returns
        -------
        dict
            ``target``, ``inputs`` (name -> unit) and ``linear_coefficients`` (name -> unit
            of the coefficient: ``kg`` for a force over an acceleration in m/s^2, ...).
        """
        from ..data.units import ratio_unit

        u = self.dataset.units
        tu = u.get(self.target, "")
        return {
            "target": tu,
            "inputs": {c: u.get(c, "") for c in self.inputs},
            "linear_coefficients": {c: ratio_unit(tu, u.get(c, "")) for c in self.linear},
        }

    def to_frame(self) -> Any:
        """Metrics table (rows: estimation, validation) as a pandas DataFrame."""
        import pandas as pd

        rows = {"estimation": self.estimation.to_dict()}
        if self.validation is not None:
            rows["validation"] = self.validation.to_dict()
        return pd.DataFrame(rows).T


def _needed_source(names: Sequence[str], derived: bool) -> list[str]:
    return [c for c in names if not (derived and c in DERIVED_NAMES)]


def fit_log(
    path: str | os.PathLike[str],
    *,
    target: str,
    inputs: Sequence[str],
    linear: Sequence[str] = (),
    time: str | None = None,
    position: str | None = None,
    cutoff: float | None = None,
    edge: int | None = None,
    decimate: int = 1,
    units: dict[str, str] | None = None,
    valid_fraction: float = 0.2,
    exclude_below: float | None = None,
    exclude_column: str | None = None,
    exclude_transitions: float | None = None,
    stick_velocity: float | None = None,
    stick_band: str | None = None,
    min_stuck: float | None = None,
    curve_input: str | None = None,
    n_harmonics: int | Sequence[int] = 2,
    form: str = "product",
    method: str = "lstsq",
    jump: Sequence[str] = (),
    jump_kind: str = "sign",
    ridge: float = 0.0,
    learning_rate: float | None = None,
    learning_rate_fraction: float = DEFAULT_LEARNING_RATE_FRACTION,
    epochs: int = 100,
    random_state: int = 0,
    **estimator_params: Any,
) -> FitResult:
    """Load a CSV log, fit an FSNN to it and evaluate it on a held-back part.

    Parameters
    ----------
    path : path-like
        The CSV log.
    target : str
        Column to predict (force or torque, e.g. ``force_N``).
    inputs : sequence of str
        Basis inputs (e.g. ``["velocity"]``); ``velocity`` and ``acceleration`` are
        derived when ``time`` and ``position`` are given.
    linear : sequence of str
        Linear regressors beside the FSNN (e.g. ``["acceleration"]``).
    time, position, cutoff, edge, decimate, units
        How to load and derive signals (see :func:`fsnn_toolbox.data.load_log`).
    valid_fraction : float
        Last fraction of the log (time order) held back for validation.
    exclude_below : float, optional
        Drop samples with ``|exclude_column| < exclude_below`` (stuck samples).
    exclude_column : str, optional
        Column for ``exclude_below`` and for finding stick/slip transitions; default the
        first input.
    exclude_transitions : float, optional
        Drop the samples within ``+-exclude_transitions`` s of a stick/slip transition
        (needs ``time``; see :func:`fsnn_toolbox.data.exclude_transitions`): there the
        filtered acceleration is smeared while the friction jumps, which biases the
        inertia term.  Applied to the whole log before ``exclude_below`` and the split.
    stick_velocity : float, optional
        ``|exclude_column|`` below this counts as stuck when finding transitions and stuck
        intervals (default 2 % of its largest value).
    stick_band : {"events"}, optional
        The two-stage fit of a stick-slip log (needs ``time``, ``exclude_transitions`` and
        ``method="lstsq"``): stage 1 fits the linear terms (the inertia) on the sliding
        samples with the transitions out, as ``exclude_transitions`` alone does; stage 2
        fixes them and fits the friction curve on every sample but the stuck intervals
        (the Stribeck region included), with the curve's one-sided limits at rest pinned
        to ``F(0+)``, ``F(0-)`` estimated from the breakaway events
        (:func:`fsnn_toolbox.data.static_band_from_events`).  The static band is then the
        same in ``predict``, ``compare``, the model plant and the exported C.
    min_stuck : float, optional
        Shortest stuck interval of an event, s (default
        :data:`fsnn_toolbox.data.MIN_STUCK_S`).
    curve_input : str, optional
        With ``stick_band="events"`` and one basis input: the column stage 2 fits the
        friction curve on (a *measured* velocity, e.g. a drive's velocity signal), in place
        of the input stage 1 fits the inertia on.  A velocity derived from the position
        through the low-pass filter smears the Stribeck region over the filter's window: the
        zero-phase filter lets the velocity rise before the breakaway, while the axis still
        holds the static torque, so the curve's dip comes out too wide (errors in the
        variables).  Stage 1 keeps the derived velocity, whose filter matches the derived
        acceleration's.  The model's input is then ``curve_input``.
    n_harmonics, form, method, jump, jump_kind, ridge, learning_rate,
    learning_rate_fraction, epochs, random_state, **estimator_params
        :class:`FSNNRegressor` parameters (``jump`` names inputs).

    Returns
    -------
    FitResult

    Raises
    ------
    DatasetError
        The log cannot be used (names the file, column, line).
    ParameterError
        Bad options.
    DivergenceError
        The delta rule diverged.
    """
    inputs, linear = list(inputs), list(linear)
    _check_fit_columns(target, inputs, linear, jump)
    ds = load_fit_data(path, target=target, inputs=inputs, linear=linear, time=time,
                       position=position, cutoff=cutoff, edge=edge, decimate=decimate, units=units,
                       extra_columns=[curve_input] if curve_input else ())
    return _fit_loaded(
        ds, path, position, target=target, inputs=inputs, linear=linear, valid_fraction=valid_fraction,
        exclude_below=exclude_below, exclude_column=exclude_column,
        exclude_transitions=exclude_transitions, stick_velocity=stick_velocity,
        stick_band=stick_band, min_stuck=min_stuck, curve_input=curve_input,
        n_harmonics=n_harmonics, form=form, method=method, jump=jump, jump_kind=jump_kind,
        ridge=ridge, learning_rate=learning_rate, learning_rate_fraction=learning_rate_fraction,
        epochs=epochs, random_state=random_state, **estimator_params)


def _check_fit_columns(target: str, inputs: list[str], linear: list[str], jump: Sequence[str]) -> None:
    if not inputs:
        raise ParameterError("fit needs at least one basis input (--input)")
    dup = sorted({c for c in inputs + linear if (inputs + linear).count(c) > 1})
    if dup:
        raise ParameterError(f"column(s) {dup} given more than once among inputs and linear terms")
    if target in inputs + linear:
        raise ParameterError(f"target column {target!r} is also an input")
    for j in jump:
        if j not in inputs:
            raise ParameterError(f"jump column {j!r} is not one of the inputs {inputs}")


def load_fit_data(
    path: str | os.PathLike[str],
    *,
    target: str,
    inputs: Sequence[str],
    linear: Sequence[str] = (),
    time: str | None = None,
    position: str | None = None,
    cutoff: float | None = None,
    edge: int | None = None,
    decimate: int = 1,
    units: dict[str, str] | None = None,
    extra_columns: Sequence[str] = (),
) -> Dataset:
    """Load a log the way :func:`fit_log` does, once, for :func:`fit_dataset`.

    Parameters
    ----------
    path : path-like
        The CSV log.
    target, inputs, linear
        The fit's columns (``velocity`` and ``acceleration`` are derived when ``time`` and
        ``position`` are given).
    time, position, cutoff, edge, decimate, units
        As :func:`fsnn_toolbox.data.load_log`.
    extra_columns : sequence of str
        Further columns loaded beside the fit's (a true-friction column for plots, a
        velocity axis); they may be constant and are not used by the fit.

    Returns
    -------
    Dataset
        The whole loaded log (nothing excluded yet); the fit's inputs and the position
        must vary (the inputs are checked again by :func:`fit_dataset`).

    Raises
    ------
    DatasetError
        The log cannot be used (names the file, column, line).
    """
    inputs, linear = list(inputs), list(linear)
    derived = time is not None and position is not None
    wanted = [c for c in DERIVED_NAMES if c in inputs + linear + [target]]
    if wanted and not derived:
        header = read_header(path)
        missing = [c for c in wanted if c not in header]
        if missing:
            raise DatasetError(
                f"{path}: column {missing[0]!r} is derived only when --time and --position are given"
            )
    need = _needed_source([target, *inputs, *linear], derived)
    extra = [c for c in _needed_source(list(extra_columns), derived) if c not in need]
    return load_log(
        path,
        columns=need + extra,
        time=time,
        position=position,
        cutoff=cutoff,
        edge=edge,
        decimate=decimate,
        units=units,
        must_vary=_needed_source(inputs, derived) + ([position] if position else []),
    )


def fit_dataset(
    dataset: Dataset,
    *,
    target: str,
    inputs: Sequence[str],
    linear: Sequence[str] = (),
    position: str | None = None,
    valid_fraction: float = 0.2,
    exclude_below: float | None = None,
    exclude_column: str | None = None,
    exclude_transitions: float | None = None,
    stick_velocity: float | None = None,
    stick_band: str | None = None,
    min_stuck: float | None = None,
    curve_input: str | None = None,
    n_harmonics: int | Sequence[int] = 2,
    form: str = "product",
    method: str = "lstsq",
    jump: Sequence[str] = (),
    jump_kind: str = "sign",
    ridge: float = 0.0,
    learning_rate: float | None = None,
    learning_rate_fraction: float = DEFAULT_LEARNING_RATE_FRACTION,
    epochs: int = 100,
    random_state: int = 0,
    holdout: tuple[float, float] | None = None,
    **estimator_params: Any,
) -> FitResult:
    """:func:`fit_log` on a log already loaded (by :func:`load_fit_data`): the exclusions,
    the split, the fit and its metrics, bit for bit what :func:`fit_log` gives.

    Parameters
    ----------
    dataset : Dataset
        The whole loaded log.  Columns beyond the fit's (target, inputs, linear terms,
        time, position) stay in
        ``FitResult.dataset`` and are left out of the model file.
    target, inputs, linear
        As :func:`fit_log`.
    position : str, optional
        The position column (it decides the axis kind from its unit); default the one the
        signals were derived from.
    valid_fraction, exclude_below, exclude_column, exclude_transitions, stick_velocity,
    stick_band, min_stuck, curve_input, n_harmonics, form, method, jump, jump_kind, ridge, learning_rate,
    learning_rate_fraction, epochs, random_state, **estimator_params
        As :func:`fit_log`.
    holdout : (float, float), optional
        A time interval ``[a, b]`` (s) of the estimation part left out of the fit, for
        cross-validation (:func:`fsnn_toolbox.ident.select_hyperparameters`): its rows are
        fitted by neither stage, and with ``stick_band="events"`` the slip onsets inside it
        leave the band.  The exclusions, the stick events and the split into estimation and
        validation are those of the whole log, as without it.  Needs a time column.

    Returns
    -------
    FitResult

    Raises
    ------
    DatasetError, ParameterError, DivergenceError
        As :func:`fit_log`.
    """
    inputs, linear = list(inputs), list(linear)
    _check_fit_columns(target, inputs, linear, jump)
    if holdout is not None:
        a, b = (float(x) for x in holdout)
        if dataset.time is None or not (math.isfinite(a) and math.isfinite(b) and a <= b):
            raise ParameterError(f"holdout must be a finite time interval (a <= b) of a log with a time "
                                 f"column, got {holdout!r}")
        estimator_params["_holdout"] = (a, b)
    return _fit_loaded(
        dataset, dataset.path, position if position is not None else dataset.position,
        keep_only_fit_columns=True, target=target, inputs=inputs, linear=linear,
        valid_fraction=valid_fraction, exclude_below=exclude_below, exclude_column=exclude_column,
        exclude_transitions=exclude_transitions, stick_velocity=stick_velocity,
        stick_band=stick_band, min_stuck=min_stuck, curve_input=curve_input,
        n_harmonics=n_harmonics, form=form, method=method, jump=jump, jump_kind=jump_kind,
        ridge=ridge, learning_rate=learning_rate, learning_rate_fraction=learning_rate_fraction,
        epochs=epochs, random_state=random_state, **estimator_params)


def _fit_loaded(
    ds: Dataset,
    path: str | os.PathLike[str],
    position: str | None,
    *,
    target: str,
    inputs: list[str],
    linear: list[str],
    valid_fraction: float,
    exclude_below: float | None,
    exclude_column: str | None,
    exclude_transitions: float | None,
    stick_velocity: float | None,
    n_harmonics: int | Sequence[int],
    form: str,
    method: str,
    jump: Sequence[str],
    jump_kind: str,
    ridge: float,
    learning_rate: float | None,
    learning_rate_fraction: float,
    epochs: int,
    random_state: int,
    keep_only_fit_columns: bool = False,
    stick_band: str | None = None,
    min_stuck: float | None = None,
    curve_input: str | None = None,
    **estimator_params: Any,
) -> FitResult:
    ds.require_variation(inputs)
    full = ds
    holdout = estimator_params.pop("_holdout", None)
    if stick_band is not None:
        if stick_band != "events":
            raise ParameterError(f"stick_band must be 'events' or None, got {stick_band!r}")
        if exclude_transitions is None or method != "lstsq":
            raise ParameterError("stick_band='events' is the two-stage least-squares fit: it needs "
                                 "exclude_transitions (stage 1, the inertia on sliding samples) and "
                                 "method='lstsq'")
        if not jump:
            raise ParameterError("stick_band='events' pins the jump's one-sided limits: it needs "
                                 "a jump input (jump=[...])")
    elif min_stuck is not None or curve_input is not None:
        raise ParameterError(f"{'min_stuck' if min_stuck is not None else 'curve_input'} is only used "
                             "with stick_band='events'")
    if curve_input is not None:
        if len(inputs) != 1:
            raise ParameterError("curve_input replaces the one basis input: the fit must have one input")
        if curve_input in [target, *linear]:
            raise ParameterError(f"curve_input {curve_input!r} is the target or a linear term")
        if curve_input not in ds.columns:
            raise DatasetError(f"{path}: no column {curve_input!r} (curve_input)")
        ds.require_variation([curve_input])
    n_trans, n_trans_drop, stick = 0, 0, None
    if exclude_transitions is not None:
        from ..data import exclude_transitions as _drop_transitions

        before = ds.n_excluded
        ds, tr = _drop_transitions(ds, exclude_transitions, column=exclude_column or inputs[0],
                                   stick_velocity=stick_velocity)
        n_trans, n_trans_drop, stick = len(tr), ds.n_excluded - before, tr.stick_velocity
    elif stick_velocity is not None:
        raise ParameterError("stick_velocity is only used with exclude_transitions")
    if exclude_below is not None:
        ds = ds.exclude_below(exclude_column or inputs[0], exclude_below)
    est, val = ds.split(valid_fraction)
    stuck_rows = None
    if stick_band is not None:
        # both stages end their estimation part at one time stamp, the earlier of their own
        # 80 % boundaries: neither the inertia (stage 1) nor the curve (stage 2) sees a row
        # of the validation part the verdict judges
        # the stuck intervals on the velocity the curve is fitted on
        stuck_rows = _stuck_rows(full, path, target=target, column=curve_input or exclude_column or inputs[0],
                                 stick_velocity=stick_velocity, min_stuck=min_stuck)
        t_cut = min(_est_end(est), _est_end(stuck_rows[3].split(valid_fraction)[0]))
        est, val = _split_at(ds, t_cut)
    t_end = _est_end(est) if est.time is not None else math.nan
    if holdout is not None:
        est = _without(est, holdout)
    cols = inputs + linear
    model = FSNNRegressor(
        n_harmonics,
        form=form,
        method=method,
        jump=list(jump),
        jump_kind=jump_kind,
        ridge=ridge,
        learning_rate=learning_rate,
        learning_rate_fraction=learning_rate_fraction,
        epochs=epochs,
        random_state=random_state,
        n_linear=len(linear),
        input_names=cols,
        **estimator_params,
    )
    n_min = 2
    if len(est) < n_min:
        raise DatasetError(f"{path}: only {len(est)} estimation rows left, need at least {n_min}")
    Xe, ye = est.matrix(cols), est.column(target)
    import warnings

    from ..errors import IllConditionedWarning

    with warnings.catch_warnings():
        # stated once in the result (identifiability) instead of warned about
        warnings.simplefilter("ignore", IllConditionedWarning)
        model.fit(Xe, ye)
    band = None
    stages: dict[str, Any] = {}
    if stick_band is not None:
        assert stuck_rows is not None
        ds, est, val, model, band, stages = _friction_stage(
            stuck_rows, model, path, target=target, inputs=inputs, linear=linear,
            column=curve_input or exclude_column or inputs[0], t_cut=t_end, n_stage1=len(est), holdout=holdout,
            curve_input=curve_input)
        if curve_input is not None:
            inputs = [curve_input]
            cols = inputs + linear
        Xe, ye = est.matrix(cols), est.column(target)
    n_in = len(inputs)
    gram = model._ne.full_gram() if getattr(model, "_ne", None) is not None else None
    ident = identifiability(model.basis_, Xe[:, :n_in], Xe[:, n_in:] if linear else None, gram=gram)
    res_e = ye - model.predict(Xe)
    m_est = fit_metrics(ye, ye - res_e)
    m_val = None
    if len(val):
        yv = val.column(target)
        m_val = fit_metrics(yv, model.predict(val.matrix(cols)))
    sha = ds.sha256([target, *cols])
    # the model file records the fit's columns only (a dataset may carry others, for plots)
    own = {target, *cols, ds.time, position, *ds.derived} if keep_only_fit_columns else set(ds.columns)
    units = {k: v for k, v in ds.units.items() if k in own}
    spec = ds.spec()
    spec["columns"] = [c for c in spec["columns"] if c in own]
    spec["units"] = {k: v for k, v in spec["units"].items() if k in own}
    metrics = {"estimation": m_est.to_dict(), "validation": m_val.to_dict() if m_val else None,
               "identifiability": ident.to_dict()}
    data = {
        "sha256": sha,
        "path": Path(path).name,
        "spec": spec,
        "valid_fraction": float(valid_fraction),
        "exclude_below": exclude_below,
        "exclude_column": (exclude_column or inputs[0]) if exclude_below is not None else None,
        "n_rows": len(ds),
        "n_excluded": ds.n_excluded,
        "exclude_transitions": exclude_transitions,
        "stick_velocity": stick,
        "n_transitions": n_trans,
        "n_excluded_transitions": n_trans_drop,
    }
    if stages:
        data["stages"] = stages
    from ..data.units import axis_kind

    axis = axis_kind(ds.units, position, target, *cols)
    doc = model_to_dict(model, target=target, units=units, metrics=metrics, data=data, axis=axis,
                        stick_band=band.to_dict() if band is not None else None)
    return FitResult(
        model=model,
        target=target,
        inputs=inputs,
        linear=linear,
        estimation=m_est,
        validation=m_val,
        residual_acf=residual_autocorrelation(res_e),
        lr_bounds=model.lr_bounds_,
        dataset=ds,
        n_estimation=len(est),
        n_validation=len(val),
        n_excluded=ds.n_excluded,
        data_sha256=sha,
        document=doc,
        identifiability=ident,
        n_transitions=n_trans,
        n_excluded_transitions=n_trans_drop,
        stick_velocity=stick,
        stick_band=band,
        stages=stages,
    )


def _est_end(est: Dataset) -> float:
    """The last time stamp of an estimation part (its time column)."""
    assert est.time is not None
    return float(est.column(est.time)[-1]) if len(est) else -math.inf


def _without(est: Dataset, holdout: tuple[float, float]) -> Dataset:
    """``est`` without its rows at times in ``holdout`` (a cross-validation block)."""
    assert est.time is not None
    t = est.column(est.time)
    keep = ~((t >= holdout[0]) & (t <= holdout[1]))
    return est._replace(est.frame.loc[keep], n_excluded=est.n_excluded + int(np.count_nonzero(~keep)))


def _split_at(ds: Dataset, t_cut: float) -> tuple[Dataset, Dataset]:
    """``ds`` split in time order at ``t_cut``: estimation the rows at or before it."""
    assert ds.time is not None
    n_est = int(np.searchsorted(ds.column(ds.time), t_cut, side="right"))
    if n_est < 1:
        raise DatasetError(f"no estimation rows at or before t = {t_cut:g} s")
    return (ds._replace(ds.frame.iloc[:n_est], part="estimation"),
            ds._replace(ds.frame.iloc[n_est:], part="validation", row_offset=ds.row_offset + n_est))


def _stuck_rows(full: Dataset, path: Any, *, target: str, column: str, stick_velocity: float | None,
                min_stuck: float | None) -> tuple[Any, np.ndarray, np.ndarray, Dataset]:
    """The stick events of ``full``, its time column, its stuck-row mask and ``full`` without
    those rows (stage 2's dataset)."""
    from ..data.stick import MIN_STUCK_S, stick_events

    if full.time is None:
        raise DatasetError(f"{path}: stick_band='events' needs a time column (--time)")
    t_full = full.column(full.time)
    ev = stick_events(t_full, full.column(column), full.column(target),
                      stick_velocity=stick_velocity,
                      min_stuck=MIN_STUCK_S if min_stuck is None else min_stuck)
    stuck = ev.stuck_mask(len(full))
    ds = full._replace(full.frame.loc[~stuck], n_excluded=full.n_excluded + int(np.count_nonzero(stuck)))
    return ev, t_full, stuck, ds


def _friction_stage(stuck_rows: tuple[Any, np.ndarray, np.ndarray, Dataset], stage1: FSNNRegressor,
                    path: Any, *,
                    target: str, inputs: list[str], linear: list[str], column: str,
                    t_cut: float, n_stage1: int,
                    holdout: tuple[float, float] | None = None,
                    curve_input: str | None = None) -> tuple[Any, ...]:
    """Stage 2 of ``stick_band="events"``: the linear terms of ``stage1`` fixed, the friction
    curve fitted on every row outside the stuck intervals (``stuck_rows``, from
    :func:`_stuck_rows`) up to ``t_cut`` (stage 1's boundary too), its one-sided limits at
    rest pinned to the breakaway events' ``F(0+)``, ``F(0-)``."""
    from ..data.stick import static_band_from_events

    ev, t_full, stuck, ds = stuck_rows
    est, val = _split_at(ds, t_cut)
    # the band from the estimation part's events only: the validation part's judge it
    onset = t_full[ev.stop]
    use = onset <= t_cut
    if holdout is not None:
        est = _without(est, holdout)
        use &= ~((onset >= holdout[0]) & (onset <= holdout[1]))
    band = static_band_from_events(ev.select(use))
    if not band.complete:
        raise DatasetError(
            f"{path}: stick_band='events' needs at least two slip onsets in each direction in the "
            f"estimation part; found {band.n_plus} positive and {band.n_minus} negative (stuck: "
            f"|{column}| < {ev.stick_velocity:.4g} for at least {ev.min_stuck:g} s)")
    params = stage1.get_params()
    stage1_input = inputs[0]
    if curve_input is not None:
        # the curve on the measured velocity; the inertia as stage 1 found it on the derived one
        inputs = [curve_input]
        params.update(input_names=[curve_input, *linear], jump=[curve_input])
    cols = inputs + linear
    n_in = len(inputs)
    coef = np.asarray(stage1.linear_coef_, dtype=float)
    Xe, ye = est.matrix(cols), est.column(target)
    y_fric = ye - (Xe[:, n_in:] @ coef if linear else 0.0)
    # the Stribeck velocity of the jump neuron, searched on the friction curve (linear terms fixed)
    probe = FSNNRegressor(**{**params, "n_linear": 0, "input_names": inputs})
    probe.fit(Xe[:, :n_in], y_fric)
    vs = probe.basis_.stribeck_velocity
    model = FSNNRegressor(**{**params, "stribeck_velocity": vs[0] if vs else None})
    model.fit(Xe, ye)
    basis = model.basis_
    nb = basis.n_neurons
    # equality constraints: each linear coefficient as stage 1 found it; phi(0+-) . w = F(0+-)
    rows, rhs = [], []
    for k, c in enumerate(coef):
        e = np.zeros(nb + coef.size)
        e[nb + k] = 1.0
        rows.append(e)
        rhs.append(float(c))
    ji = basis.jump[0]
    for sgn, f0 in ((1.0, band.f0_plus), (-1.0, band.f0_minus)):
        x0 = np.zeros((1, n_in))
        x0[0, ji] = sgn * 1e-12 * max(1.0, abs(basis.domain[ji][1] - basis.domain[ji][0]))
        phi = np.concatenate([basis.features(x0)[0], np.zeros(coef.size)])
        rows.append(phi)
        rhs.append(float(f0))
    A, b = np.array(rows), np.array(rhs)
    ne = model._ne
    cons = getattr(model, "constraints_", None)
    pen = getattr(model, "_penalty", None)
    if cons is not None or pen is not None:
        # the shaped fit: the pins join the shape's constraints in its QP
        from .shape import ShapeConstraints, solve_shaped_normal

        n = nb + coef.size
        pins = ShapeConstraints(np.zeros((0, n)), np.zeros(0), A, b, eq_labels=("stick_band",) * len(b))
        cons = pins if cons is None else cons.stack(pins)
        w, model.shape_info_ = solve_shaped_normal(
            ne.full_gram(), ne.rhs, cons, ridge=float(model.ridge),
            penalty=None if pen is None else float(model.smoothness) * ne.n_samples * pen,
            smoothness=float(model.smoothness))
        model.constraints_ = cons
        model.weights_ = np.ascontiguousarray(w)
    else:
        import scipy.linalg

        G = ne.full_gram() + model.ridge * np.eye(nb + coef.size)
        kkt = np.block([[G, A.T], [A, np.zeros((A.shape[0], A.shape[0]))]])
        sol = scipy.linalg.lstsq(kkt, np.concatenate([ne.rhs, b]), lapack_driver="gelsy")[0]
        model.weights_ = np.ascontiguousarray(sol[: nb + coef.size])
    model.jump_effect_ = None  # the unconstrained fit's figure: not this solution's
    stages = {
        "inertia": {"rows": n_stage1, "input": stage1_input,
                    "what": "linear terms, least squares on the sliding samples "
                    "(the transitions' windows out)", "coefficients": dict(zip(linear, coef.tolist())),
                    "estimation_end_s": t_cut},
        "friction": {"rows": len(est), "input": inputs[0],
                     "what": "friction curve on every estimation sample but the "
                     f"{len(ev)} stuck intervals (|{column}| < {ev.stick_velocity:.4g} for >= "
                     f"{ev.min_stuck:g} s), linear terms fixed, one-sided limits at rest pinned "
                     "to the breakaway events", "n_stuck_rows": int(np.count_nonzero(stuck)),
                     "estimation_end_s": t_cut},
    }
    return ds, est, val, model, band, stages


@short_repr("model.target", "metrics.relative_error_percent", "outside_domain_fraction")
@dataclass
class PredictResult:
    """Predictions of a saved model on a log.

    Attributes
    ----------
    frame : pandas.DataFrame
        The loaded log (derived signals included, edges dropped) with a ``prediction``
        column.
    metrics : FitMetrics or None
        Against the model's target column, when the log has it.
    outside_domain_fraction : float
        Share of samples with a basis input outside the model's domain (clipped there).
    model : SavedModel
        The model used.
    """

    frame: Any
    metrics: FitMetrics | None
    outside_domain_fraction: float
    model: SavedModel

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (what ``fsnn predict --json`` prints)."""
        return {
            "n_rows": int(len(self.frame)),
            "target": self.model.target,
            "metrics": self.metrics.to_dict() if self.metrics else None,
            "outside_domain_fraction": self.outside_domain_fraction,
        }


def _require_finite(pred: np.ndarray, model: Any, path: Any, ds: Any, tcol: Any) -> None:
    """A finite model on a finite log predicts finite values; else bad input naming the first row."""
    from ..errors import ModelFileError

    bad = np.flatnonzero(~np.isfinite(pred))
    if not bad.size:
        return
    i = int(bad[0])
    at = ""
    if isinstance(tcol, str) and tcol in ds.frame:
        at = f", t = {float(ds.frame[tcol].iloc[i]):.6g} s"
    label = os.fspath(model) if isinstance(model, (str, os.PathLike)) else "the model"
    raise ModelFileError(f"{label}: its prediction on {os.fspath(path)} is not finite ({float(pred[i])!r}) from "
                         f"row {i + 1} of {pred.size}{at} on ({bad.size} rows): the model's weights or "
                         "coefficients overflow on this log")


def predict_log(model: str | os.PathLike[str] | SavedModel, path: str | os.PathLike[str]) -> PredictResult:
    """Apply a saved model to another log, deriving signals the way the model's data was.

    Parameters
    ----------
    model : path-like or SavedModel
        A model file written by ``fsnn fit`` / :func:`fit_log`.
    path : path-like
        The CSV log.

    Returns
    -------
    PredictResult
    """
    saved = model if isinstance(model, SavedModel) else load_model(model)
    spec = dict(saved.data.get("spec") or {})
    derived = spec.get("time") is not None and spec.get("position") is not None
    cols = saved.columns
    need = _needed_source(cols, derived)
    header = read_header(path)
    has_target = bool(saved.target) and saved.target in header
    if has_target:
        need.append(str(saved.target))
    spec.pop("units", None)
    spec["columns"] = need
    ds = Dataset.load_like(spec, path, must_vary=())
    X = ds.matrix(cols)
    with np.errstate(over="ignore", invalid="ignore"):
        pred = saved.estimator.predict(X)
    _require_finite(pred, model, path, ds, spec.get("time"))
    basis = saved.estimator.basis_
    Xb = X[:, : basis.n_inputs]
    lo = np.array([d[0] for d in basis.domain])
    hi = np.array([d[1] for d in basis.domain])
    outside = float(np.mean(np.any((Xb < lo) | (Xb > hi), axis=1))) if len(X) else 0.0
    frame = ds.to_frame()
    frame["prediction"] = pred
    metrics = fit_metrics(ds.column(str(saved.target)), pred) if has_target else None
    return PredictResult(frame=frame, metrics=metrics, outside_domain_fraction=outside, model=saved)


