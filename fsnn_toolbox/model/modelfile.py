"""FSNN model files: JSON with a schema version and a content hash. Never pickle.

Layout (``schema_version`` 1)::

    {
      "schema_version": 1,
      "kind": "fsnn_toolbox.fsnn_model",
      "toolbox_version": "...",
      "target": "force_N",                      # or null
      "inputs": ["velocity"],                   # basis inputs, in order
      "linear": ["acceleration"],               # linear regressors, in order
      "units": {"force_N": "N", ...},
      "axis": "translational",                  # or "rotational" or null; optional (files
                                                # without it: inferred from "units")
      "basis": {...},                           # FourierBasis.to_dict()
      "feature_names": [...],
      "weights": [...],                         # basis neurons
      "linear_coefficients": [...],
      "estimator": {...},                       # FSNNRegressor parameters
      "fit": {...},                             # method, learning rate, loss history, conditioning
      "metrics": {"estimation": {...}, "validation": {...}},
      "data": {"sha256": "...", "spec": {...}}, # how the training log was loaded
      "identification": {...},                  # optional: criterion, simulation figures,
                                                # parametric baselines (fsnn_toolbox.ident)
      "content_sha256": "..."                   # SHA-256 of everything above, canonical JSON
    }

Floats are written with ``repr`` precision, so a save/load round trip gives
bit-identical predictions.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._files import write_text_atomic
from .._inputs import CONFIG_MAX_BYTES, regular_input
from .._json import dumps, to_jsonable
from .._parse import loads_json
from .._repr import short_repr
from .._version import __version__
from ..errors import ModelFileError, ParameterError
from .basis import FourierBasis
from .fsnn import FSNNRegressor

__all__ = ["SCHEMA_VERSION", "SavedModel", "save_model", "load_model", "model_to_dict", "model_from_dict"]

SCHEMA_VERSION = 1
_KIND = "fsnn_toolbox.fsnn_model"
_REQUIRED = (
    "schema_version",
    "kind",
    "inputs",
    "linear",
    "basis",
    "weights",
    "linear_coefficients",
    "estimator",
    "content_sha256",
)


def _digest(doc: dict[str, Any]) -> str:
    body = {k: v for k, v in doc.items() if k != "content_sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


@short_repr("target", "inputs", "linear", "path")
@dataclass
class SavedModel:
    """A model file's content: the fitted estimator and what was recorded with it.

    Attributes
    ----------
    estimator : FSNNRegressor
        Fitted; predicts exactly as the saved one did.
    target : str or None
        Target column name.
    inputs, linear : list of str
        Basis inputs and linear regressors (columns of ``X`` in this order).
    units : dict
        Column -> unit.
    metrics : dict
        ``{"estimation": {...}, "validation": {...}}`` as recorded.
    data : dict
        ``sha256`` of the training data and the ``spec`` of how it was loaded.
    fit : dict
        Method, learning rate, loss history, conditioning.
    toolbox_version : str
        Version that wrote the file.
    axis : str or None
        ``"translational"``, ``"rotational"`` or None (unknown): recorded by the fit, or
        inferred from :attr:`units` for files written before the key existed.
    identification : dict
        Fit criterion, both criteria's figures and the parametric baselines, when the
        model was fitted through :func:`fsnn_toolbox.ident.identify_log` (else empty).
    path : str or None
        Where it was loaded from.
    """

    estimator: FSNNRegressor
    target: str | None
    inputs: list[str]
    linear: list[str]
    units: dict[str, str] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)
    fit: dict[str, Any] = field(default_factory=dict)
    toolbox_version: str = __version__
    axis: str | None = None
    identification: dict[str, Any] = field(default_factory=dict)
    path: str | None = None

    @property
    def columns(self) -> list[str]:
        """Columns of ``X`` the estimator expects: inputs, then linear."""
        return self.inputs + self.linear

    def predict(self, X: Any) -> np.ndarray:
        """Shortcut for ``estimator.predict``.

        Parameters
        ----------
        X : array_like, shape (n_samples, len(columns))
            Inputs, then linear regressors, in :attr:`columns` order.

        Returns
        -------
        ndarray, shape (n_samples,)
        """
        return self.estimator.predict(X)


def model_to_dict(
    model: FSNNRegressor,
    *,
    target: str | None = None,
    units: dict[str, str] | None = None,
    metrics: dict[str, Any] | None = None,
    data: dict[str, Any] | None = None,
    axis: str | None = None,
    identification: dict[str, Any] | None = None,
    stick_band: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The JSON document of a fitted model (see the module docstring); ``stick_band`` is the
    static band from the breakaway events (:meth:`fsnn_toolbox.data.StaticBand.to_dict`)."""
    model._check_fitted()
    basis = model.basis_
    nb = basis.n_neurons
    names = model.input_names_
    params = {k: v for k, v in model.get_params().items()}
    if params.get("shape") is not None:
        from .shape import ShapeSpec

        params["shape"] = ShapeSpec.coerce(params["shape"]).to_dict()  # type: ignore[union-attr]
    fit_info: dict[str, Any] = {
        "method": model.method,
        "n_samples": model.lr_bounds_.n_samples,
        "learning_rate": model.learning_rate_,
        "loss_history": list(model.loss_history_),
        "n_epochs": model.n_iter_,
        "lstsq": model.lstsq_info_.to_dict() if model.lstsq_info_ is not None else None,
        "jump_effect": model.jump_effect_,
        "shape": model.shape_info_.to_dict() if getattr(model, "shape_info_", None) is not None else None,
        "learning_rate_bounds": model.lr_bounds_.to_dict(float(model.learning_rate_fraction)),
    }
    doc: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "kind": _KIND,
        "toolbox_version": __version__,
        "target": target,
        "inputs": names[: basis.n_inputs],
        "linear": names[basis.n_inputs :],
        "units": dict(units or {}),
        "axis": axis,
        "basis": basis.to_dict(),
        "feature_names": basis.feature_names(),
        "weights": model.weights_[:nb],
        "linear_coefficients": model.weights_[nb:],
        "estimator": params,
        "fit": fit_info,
        "metrics": metrics or {},
        "data": data or {},
    }
    if identification:
        doc["identification"] = identification
    if stick_band:
        doc["stick_band"] = stick_band
    doc = to_jsonable(doc)
    doc["content_sha256"] = _digest(doc)
    return doc


def save_model(model: FSNNRegressor, path: str | os.PathLike[str], **info: Any) -> dict[str, Any]:
    """Write a fitted model to a JSON model file (atomically).

    Parameters
    ----------
    model : FSNNRegressor
        A fitted estimator.
    path : path-like
        Destination.
    **info
        ``target``, ``units``, ``metrics``, ``data``, ``axis``, ``identification`` (see
        :func:`model_to_dict`).

    Returns
    -------
    dict
        The document written.
    """
    doc = model_to_dict(model, **info)
    write_text_atomic(path, dumps(doc, indent=1) + "\n")
    return doc


def model_from_dict(doc: Any, *, source: str = "model file") -> SavedModel:
    """Rebuild a :class:`SavedModel` from a model document, validating it.

    Raises
    ------
    ModelFileError
        Unknown schema version, wrong kind, a missing or malformed key, or a content
        hash that does not match (the file was edited).
    """
    if not isinstance(doc, dict):
        raise ModelFileError(f"{source}: expected a JSON object, got {type(doc).__name__}")
    ver = doc.get("schema_version")
    if ver != SCHEMA_VERSION:
        raise ModelFileError(
            f"{source}: schema_version {ver!r} is not supported (this toolbox reads {SCHEMA_VERSION})"
        )
    if doc.get("kind") != _KIND:
        raise ModelFileError(f"{source}: key 'kind' is {doc.get('kind')!r}, expected {_KIND!r}")
    for key in _REQUIRED:
        if key not in doc:
            raise ModelFileError(f"{source}: missing key {key!r}")
    if doc["content_sha256"] != _digest(doc):
        raise ModelFileError(
            f"{source}: content hash does not match: the file was modified after it was written"
        )
    from .schema import validate_model_document

    validate_model_document(doc, source)  # the hash catches edits; the schema catches lies
    try:
        basis = FourierBasis.from_dict(doc["basis"])
    except ParameterError as exc:
        raise ModelFileError(f"{source}: {exc}") from None
    try:
        w = np.asarray(doc["weights"], dtype=float)
        c = np.asarray(doc["linear_coefficients"], dtype=float)
    except (TypeError, ValueError):
        raise ModelFileError(
            f"{source}: key 'weights' or 'linear_coefficients' is not a list of numbers"
        ) from None
    if w.ndim != 1 or w.shape[0] != basis.n_neurons or not np.all(np.isfinite(w)):
        raise ModelFileError(
            f"{source}: key 'weights' must hold {basis.n_neurons} finite numbers, got {w.size}"
        )
    inputs, linear = doc["inputs"], doc["linear"]
    if not (isinstance(inputs, list) and isinstance(linear, list)) or list(inputs) != list(basis.input_names):
        raise ModelFileError(f"{source}: key 'inputs' must list the basis inputs {list(basis.input_names)}")
    if c.ndim != 1 or c.shape[0] != len(linear) or not np.all(np.isfinite(c)):
        raise ModelFileError(f"{source}: key 'linear_coefficients' must hold {len(linear)} finite numbers")
    params = doc["estimator"]
    if not isinstance(params, dict):
        raise ModelFileError(f"{source}: key 'estimator' must be an object")
    known = set(FSNNRegressor._param_names())
    unknown = sorted(set(params) - known)
    if unknown:
        raise ModelFileError(f"{source}: key 'estimator' has unknown parameter(s) {unknown}")
    if params.get("n_linear", 0) != len(linear):
        raise ModelFileError(
            f"{source}: key 'estimator.n_linear' is {params.get('n_linear', 0)!r} but the file lists "
            f"{len(linear)} linear term(s)"
        )
    est = FSNNRegressor(**params)
    est._reset()
    names = [str(n) for n in inputs] + [str(n) for n in linear]
    est._set_shape(np.zeros((1, len(names))), names, basis, len(linear))
    est.weights_ = np.concatenate([w, c])
    fit = doc.get("fit") or {}
    if not isinstance(fit, dict):
        raise ModelFileError(f"{source}: key 'fit' must be an object")
    try:
        lr = fit.get("learning_rate")
        est.learning_rate_ = None if lr is None else float(lr)
        est.loss_history_ = [float(v) for v in (fit.get("loss_history") or [])]
        est.n_iter_ = int(fit.get("n_epochs") or 0)
        jump_effect = fit.get("jump_effect")
        est.jump_effect_ = (
            None if jump_effect is None else {str(k): float(v) for k, v in dict(jump_effect).items()}
        )
        from .lr import learning_rate_bounds

        est.lr_bounds_ = (
            _bounds_from_doc(fit, basis) if fit.get("learning_rate_bounds") else learning_rate_bounds(basis)
        )
    except (TypeError, ValueError, AttributeError) as exc:
        raise ModelFileError(f"{source}: key 'fit' is malformed: {exc}") from None
    for key in ("units", "metrics", "data"):
        if doc.get(key) is not None and not isinstance(doc[key], dict):
            raise ModelFileError(f"{source}: key {key!r} must be an object, got {type(doc[key]).__name__}")
    spec_doc = (doc.get("data") or {}).get("spec")
    if spec_doc is not None and not isinstance(spec_doc, dict):
        raise ModelFileError(f"{source}: key 'data.spec' (how the training log was loaded) must be an "
                             f"object, got {type(spec_doc).__name__}")
    units = dict(doc.get("units") or {})
    axis = doc.get("axis")
    if axis is None and "axis" not in doc:  # a file from before the key: infer it
        from ..data.units import axis_kind

        data = doc.get("data")
        spec = data.get("spec") if isinstance(data, dict) else None
        pos = spec.get("position") if isinstance(spec, dict) else None
        axis = axis_kind(units, pos if isinstance(pos, str) else None,
                         doc.get("target") if isinstance(doc.get("target"), str) else None,
                         *[str(n) for n in inputs])
    elif axis not in (None, "translational", "rotational"):
        raise ModelFileError(f"{source}: key 'axis' is {axis!r}, expected 'translational', "
                             "'rotational' or null")
    return SavedModel(
        estimator=est,
        target=doc.get("target"),
        inputs=[str(n) for n in inputs],
        linear=[str(n) for n in linear],
        units=units,
        axis=axis,
        identification=_identification(doc, source),
        metrics=dict(doc.get("metrics") or {}),
        data=dict(doc.get("data") or {}),
        fit=dict(fit),
        toolbox_version=str(doc.get("toolbox_version", "")),
    )


def _identification(doc: dict[str, Any], source: str) -> dict[str, Any]:
    ident = doc.get("identification", {})
    if not isinstance(ident, dict):
        raise ModelFileError(f"{source}: key 'identification' must be an object")
    return dict(ident)


def _bounds_from_doc(fit: dict[str, Any], basis: FourierBasis) -> Any:
    from .lr import LearningRateBounds

    lb = dict(fit.get("learning_rate_bounds") or {})
    fields: dict[str, Any] = {}
    for k in LearningRateBounds.__dataclass_fields__:
        v = lb.get(k)
        fields[k] = None if v is None else float(v)
    fields["n_neurons"] = int(fields.get("n_neurons") or basis.n_neurons)
    fields["phi_norm_sq"] = basis.phi_norm_sq
    fields["sup_phi_norm_sq"] = float(fields.get("sup_phi_norm_sq") or basis.sup_phi_norm_sq)
    fields["eta_max_sample"] = float(fields.get("eta_max_sample") or 2.0 / basis.sup_phi_norm_sq)
    fields["n_samples"] = int(fields.get("n_samples") or 0)
    return LearningRateBounds(**fields)


def load_model(path: str | os.PathLike[str]) -> SavedModel:
    """Load a model file written by :func:`save_model`.

    Parameters
    ----------
    path : path-like
        The JSON model file.

    Returns
    -------
    SavedModel

    Raises
    ------
    ModelFileError
        The file is missing, not JSON, of an unknown version, malformed or modified.
    """
    p = Path(path)
    try:
        raw = regular_input(p, max_bytes=CONFIG_MAX_BYTES).read_bytes()  # a stream: read once, capped
    except FileNotFoundError:
        raise ModelFileError(f"{p}: no such model file") from None
    except IsADirectoryError:
        raise ModelFileError(f"{p}: is a folder, expected a model file") from None
    try:
        doc = loads_json(raw.decode("utf-8"), parse_constant=_reject_constant)
    except UnicodeDecodeError:
        raise ModelFileError(f"{p}: not a model file (not UTF-8 text)") from None
    except json.JSONDecodeError as exc:
        raise ModelFileError(
            f"{p}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from None
    except ValueError as exc:
        raise ModelFileError(f"{p}: {exc}") from None
    saved = model_from_dict(doc, source=str(p))
    saved.path = str(p)
    return saved


def _reject_constant(name: str) -> None:
    raise ValueError(f"non-finite number {name} in model file")
