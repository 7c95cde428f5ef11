"""The model file's schema: types of every key, finite weights, consistent lengths.

The content hash catches edits; the schema catches lies.  A model document whose hash was
recomputed after changing ``weights`` to strings, ``schema_version`` to ``1.0`` or
``n_harmonics`` to ``[2.5]`` passes the hash and is refused here, naming the key.

Written with pydantic v2 in strict mode (no coercion: ``"1"`` is not an int, ``true`` is
not a number), so the schema is declarative, reusable by other loaders and exportable as
JSON Schema (:func:`model_json_schema`).  Sections that other stages extend with their own
information (``fit``, ``metrics``, ``data``) type the keys the toolbox writes today and
accept further keys; the top level and ``basis``/``estimator`` accept only known keys
(:data:`EXTRA_TOP_KEYS` lists top-level keys added by later versions of the writer).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
    model_validator,
)

from .lr import DEFAULT_LEARNING_RATE_FRACTION

__all__ = ["ModelDocument", "validate_model_document", "model_json_schema", "EXTRA_TOP_KEYS",
           "RESERVED_TARGET_NAMES"]

#: top-level keys a newer writer may add (accepted, any JSON value)
EXTRA_TOP_KEYS: tuple[str, ...] = ("stick_band",)
#: column names a model's target cannot have: ``fsnn predict`` writes a column of that name
RESERVED_TARGET_NAMES = ("prediction",)

Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
Count = Annotated[int, Field(strict=True, ge=0)]
Harmonics = Annotated[int, Field(strict=True, ge=1, le=100_000)]
Name = Annotated[str, Field(strict=True, min_length=1, max_length=10_000)]
Number = Finite | StrictInt | None
#: [lo, hi] (JSON has no tuples; strict mode would refuse a list for a tuple)
Pair = Annotated[list[Finite], Field(min_length=2, max_length=2)]


class _Strict(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)


class _Open(BaseModel):
    model_config = ConfigDict(strict=True, extra="allow", frozen=True)


class BasisDoc(_Strict):
    """The ``basis`` block."""

    form: Literal["product", "tensor"]
    inputs: list[Name] = Field(min_length=1, max_length=64)
    n_harmonics: list[Harmonics] = Field(min_length=1, max_length=64)
    domain: list[Pair]
    base_frequency: list[Positive]
    jump: list[Name] = []
    jump_kind: Literal["sign", "stribeck"] = "sign"
    stribeck_velocity: list[Positive] = []
    n_neurons: Count
    phi_norm_sq: Positive

    @model_validator(mode="after")
    def _lengths(self) -> BasisDoc:
        m = len(self.inputs)
        for key in ("n_harmonics", "domain", "base_frequency"):
            if len(getattr(self, key)) != m:
                raise ValueError(f"basis.{key} has {len(getattr(self, key))} entries, basis.inputs {m}")
        for k, (lo, hi) in enumerate(self.domain):
            if not hi > lo:
                raise ValueError(f"basis.domain[{k}] = [{lo}, {hi}] is empty (needs hi > lo)")
        if len(set(self.inputs)) != m:
            raise ValueError("basis.inputs has a repeated name")
        for j in self.jump:
            if j not in self.inputs:
                raise ValueError(f"basis.jump names {j!r}, which is not one of basis.inputs")
        if self.jump_kind == "stribeck" and self.jump and len(self.stribeck_velocity) != len(self.jump):
            raise ValueError(f"basis.stribeck_velocity has {len(self.stribeck_velocity)} entries, "
                             f"basis.jump {len(self.jump)}")
        from .basis import n_neurons

        n_jump = len(self.jump) * (2 if self.jump_kind == "stribeck" else 1)
        expect = n_neurons(self.n_harmonics, self.form) + n_jump
        if self.n_neurons != expect:
            raise ValueError(f"basis.n_neurons is {self.n_neurons}, but {self.form} form with "
                             f"n_harmonics {self.n_harmonics} and {n_jump} jump neuron(s) has {expect}")
        return self


class ShapeDoc(_Strict):
    """The ``estimator.shape`` block: a :class:`~fsnn_toolbox.model.shape.ShapeSpec`."""

    dissipative: StrictBool = False
    stick_band: NonNegative = 0.0
    monotone_from: NonNegative | None = None
    max_negative_slope: NonNegative | None = None
    edge_slope: Finite | None = None
    edge_fraction: Positive = 0.1
    symmetry: Literal["none", "odd"] = "none"
    bias: StrictBool = False
    grid: Annotated[int, Field(strict=True, ge=11, le=100_000)] = 1001


class EstimatorDoc(_Strict):
    """The ``estimator`` block: the parameters of :class:`~fsnn_toolbox.model.FSNNRegressor`."""

    n_harmonics: Harmonics | list[Harmonics] = 2
    form: Literal["product", "tensor"] = "product"
    domain: list[Pair] | None = None
    margin: NonNegative = 0.05
    base_frequency: Positive | list[Positive] | None = None
    period_fraction: Positive = 0.9
    jump: list[Name | Count] = []
    jump_kind: Literal["sign", "stribeck"] = "sign"
    stribeck_velocity: Positive | None = None
    n_linear: Count = 0
    method: Literal["lstsq", "delta"] = "lstsq"
    ridge: NonNegative = 0.0
    learning_rate: Positive | None = None
    learning_rate_fraction: Positive = DEFAULT_LEARNING_RATE_FRACTION
    epochs: Count = 100
    shuffle: StrictBool = True
    random_state: Count = 0
    tol: NonNegative = 1e-6
    patience: Count = 3
    input_names: list[Name] | None = None
    shape: ShapeDoc | None = None
    smoothness: NonNegative = 0.0


class FitDoc(_Open):
    """The ``fit`` block (further keys allowed)."""

    method: Literal["lstsq", "delta"] | None = None
    n_samples: Count | None = None
    learning_rate: Positive | None = None
    loss_history: list[Finite | None] = []
    n_epochs: Count = 0
    lstsq: dict[StrictStr, Number | StrictStr] | None = None
    jump_effect: dict[StrictStr, Finite | None] | None = None
    learning_rate_bounds: dict[StrictStr, Number | StrictStr] | None = None


class ModelDocument(_Strict):
    """A whole model file (``schema_version`` 1)."""

    model_config = ConfigDict(strict=True, extra="allow", frozen=True)

    schema_version: Annotated[int, Field(strict=True, ge=1, le=1)]
    kind: Literal["fsnn_toolbox.fsnn_model"]
    toolbox_version: StrictStr = ""
    target: Name | None = None
    inputs: list[Name] = Field(min_length=1, max_length=64)
    linear: list[Name] = []
    units: dict[StrictStr, StrictStr] = {}
    basis: BasisDoc
    feature_names: list[StrictStr] | None = None
    weights: list[Finite] = Field(min_length=1)
    linear_coefficients: list[Finite] = []
    estimator: EstimatorDoc
    fit: FitDoc | None = None
    # the parts' figures, and facts of the fit such as metrics.identifiability (booleans, text)
    metrics: dict[StrictStr, dict[StrictStr, Any] | None] = {}
    data: dict[StrictStr, Any] = {}
    axis: Literal["translational", "rotational"] | None = None
    identification: dict[StrictStr, Any] = {}
    content_sha256: Annotated[str, Field(strict=True, pattern=r"^[0-9a-f]{64}$")]

    @model_validator(mode="after")
    def _consistent(self) -> ModelDocument:
        extra = sorted(set(self.model_extra or {}) - set(EXTRA_TOP_KEYS))
        if extra:
            raise ValueError(f"unknown key(s) {extra}")
        for part in ("estimation", "validation"):  # the fit figures are numbers
            for k, v in (self.metrics.get(part) or {}).items():
                if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                    raise ValueError(f"key 'metrics.{part}.{k}': input should be a valid number, got {_short(v)}")
        if self.inputs != self.basis.inputs:
            raise ValueError(f"inputs {self.inputs} differ from basis.inputs {self.basis.inputs}")
        if len(self.weights) != self.basis.n_neurons:
            raise ValueError(f"weights has {len(self.weights)} numbers, basis.n_neurons is {self.basis.n_neurons}")
        if len(self.linear_coefficients) != len(self.linear):
            raise ValueError(f"linear_coefficients has {len(self.linear_coefficients)} numbers, "
                             f"linear lists {len(self.linear)} term(s)")
        if self.feature_names is not None and len(self.feature_names) != self.basis.n_neurons:
            raise ValueError(f"feature_names has {len(self.feature_names)} names, basis.n_neurons is "
                             f"{self.basis.n_neurons}")
        if self.estimator.n_linear != len(self.linear):
            raise ValueError(f"estimator.n_linear is {self.estimator.n_linear}, linear lists "
                             f"{len(self.linear)} term(s)")
        names = [*self.inputs, *self.linear]
        if len(set(names)) != len(names):
            raise ValueError(f"inputs and linear repeat a name: {names}")
        if self.target is not None:
            if self.target in RESERVED_TARGET_NAMES:
                raise ValueError(f"target {self.target!r} is reserved (fsnn predict writes a column of that name)")
            if self.target in names:
                raise ValueError(f"target {self.target!r} is also a regressor")
        return self


_TYPE_NAMES = frozenset({"float", "int", "str", "bool", "none", "dict", "list", "constrained-float",
                         "constrained-int", "constrained-str"})


def _where(loc: tuple[Any, ...]) -> str:
    parts: list[str] = []
    for x in loc:
        if isinstance(x, int):
            parts.append(f"[{x}]")
        elif x in ("function-after", "union_tag") or str(x).startswith(("function-", "tagged-union")):
            continue
        else:
            # pydantic names a union member by its type ("float", "list[...]"): skip those
            if parts and (not str(x).isidentifier() or str(x) in _TYPE_NAMES):
                continue
            parts.append(("." if parts else "") + str(x))
    return "".join(parts)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def validate_model_document(doc: Any, source: str) -> ModelDocument:
    """Validate a model document against :class:`ModelDocument`.

    Parameters
    ----------
    doc : object
        The parsed JSON (after its content hash was checked).
    source : str
        The file, for the message.

    Returns
    -------
    ModelDocument

    Raises
    ------
    ModelFileError
        Naming the first key that is of the wrong type, missing, unknown, non-finite or
        inconsistent with another, and the value found.
    """
    from ..errors import ModelFileError

    try:
        return ModelDocument.model_validate(doc)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        where = _where(tuple(err.get("loc", ())))
        msg = str(err.get("msg", "invalid"))
        if err.get("type") in ("value_error", "assertion_error"):
            msg = msg.removeprefix("Value error, ")
            raise ModelFileError(f"{source}: {msg}" + (f" (at {where})" if where else "")) from None
        got = err.get("input")
        shown = "" if err.get("type") == "missing" else f", got {_short(got)}"
        if isinstance(got, float) and not math.isfinite(got):
            shown = f", got {got}"
        raise ModelFileError(f"{source}: key {where!r}: {msg.lower()}{shown}") from None


def model_json_schema() -> dict[str, Any]:
    """The model file's JSON Schema (draft 2020-12), generated from :class:`ModelDocument`.

    Returns
    -------
    dict
    """
    return ModelDocument.model_json_schema()
