"""The configuration layer of the three TOML formats (scenario, sweep spec, study recipe).

Each format declares its tables as pydantic v2 models (:class:`Table`: strict types, no
unknown keys; a field's ``description`` is the text "must be ..." of its messages).  A
document is checked by :func:`validate`, the one place that turns a pydantic
``ValidationError`` into the toolbox's one-line :class:`~fsnn_toolbox.errors.ConfigError`,
worded by the format's :class:`Dialect` (the messages each format has always printed).
The same models give the JSON Schemas for editors (``fsnn schema``).

Only keys and types live here; what needs another key, a file or the physics (a time step
that divides the duration, a basis that matches the weights) stays with the loader.
"""

from __future__ import annotations

import types
import typing
from typing import Any

from pydantic import BaseModel, ConfigDict, GetCoreSchemaHandler, GetJsonSchemaHandler, ValidationError
from pydantic.json_schema import GenerateJsonSchema
from pydantic_core import core_schema

from .errors import ConfigError

__all__ = ["Table", "OpenTable", "OneOf", "Dialect", "validate", "validate_table", "json_schema"]


class Table(BaseModel):
    """A TOML table: strict types (``"1"`` is not a number, ``true`` is not 1), unknown keys
    refused.  Every field is optional with default None unless the format requires it, so
    ``model_fields_set`` tells which keys the file gave."""

    model_config = ConfigDict(strict=True, extra="forbid")

    def given(self) -> dict[str, Any]:
        """The keys the document gave, with their validated values.

        Returns
        -------
        dict
        """
        return {k: getattr(self, k) for k in type(self).model_fields if k in self.model_fields_set}


class OpenTable(Table):
    """A table whose keys its own parser checks (friction models, signals, the sweep's
    dotted keys)."""

    model_config = ConfigDict(strict=True, extra="allow")

    def given(self) -> dict[str, Any]:
        """The table's keys and values, as given.

        Returns
        -------
        dict
        """
        return dict(self.model_extra or {})


class OneOf:
    """``Annotated[str, OneOf(choices)]``: a string from a list that lives in code (the
    JSON Schema lists it as an ``enum``).

    Parameters
    ----------
    choices : iterable of str
    """

    def __init__(self, choices: Any) -> None:
        self.choices = tuple(choices)

    def _check(self, value: str) -> str:
        if value not in self.choices:
            raise ValueError(f"not one of {list(self.choices)}")
        return value

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> Any:
        return core_schema.no_info_after_validator_function(self._check, handler(source))

    def __get_pydantic_json_schema__(self, schema: Any, handler: GetJsonSchemaHandler) -> Any:
        out = handler(schema)
        out["enum"] = list(self.choices)
        return out


class Dialect:
    """How one format words its messages (subclassed per format).

    Parameters
    ----------
    src : str
        The file (or other source) named at the start of every message.
    """

    def __init__(self, src: str) -> None:
        self.src = src

    def table_name(self, path: tuple[Any, ...]) -> str:
        """Dotted name of a table (``closed_loop.run.0``)."""
        return ".".join(str(p) for p in path)

    def unknown(self, table: str, keys: list[str], allowed: list[str]) -> str:
        """Unknown keys of a table (``table`` is "" at the top level)."""
        if not table:
            return f"{self.src}: unknown key(s) {sorted(keys)}; allowed: {allowed}"
        return (f"{self.src}: unknown key(s) {sorted(f'{table}.{k}' for k in keys)}; "
                f"allowed in [{table}]: {allowed}")

    def bad(self, table: str, key: str, expected: str, got: Any) -> str:
        """A value of the wrong type or out of range."""
        where = f"{table}.{key}" if table else key
        return f"{self.src}: {where} must be {expected}, got {got!r}"

    def missing(self, table: str, key: str, is_table: bool) -> str:
        """A required key (or table) that is absent."""
        if is_table:
            return f"{self.src}: the [{key}] table is required"
        return f"{self.src}: {table}.{key} is required"

    def not_table(self, table: str, got: Any) -> str:
        """A table given as another type."""
        return f"{self.src}: [{table}] must be a table"


def _unwrap(annotation: Any) -> tuple[type[BaseModel] | None, bool]:
    """``(model, is_list)`` when a field holds a table or an array of tables."""
    args = typing.get_args(annotation)
    origin = typing.get_origin(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    if origin is list and args and isinstance(args[0], type) and issubclass(args[0], BaseModel):
        return args[0], True
    if origin in (typing.Union, types.UnionType):
        for a in args:
            m, lst = _unwrap(a)
            if m is not None:
                return m, lst
    return None, False


def _locate(model: type[BaseModel], loc: tuple[Any, ...]) -> tuple[tuple[Any, ...], str, Any]:
    """The error's place in the document: ``(path, kind, info)``.

    ``kind`` is ``"table"`` (the field is a table; ``info`` its model), ``"field"`` (a key
    of a table; ``info`` its FieldInfo) or ``"extra"`` (a key the table does not have;
    ``info`` the table's model).
    """
    cls: type[BaseModel] = model
    path: list[Any] = []
    k = 0
    while k < len(loc):
        x = loc[k]
        if x not in cls.model_fields:
            return tuple(path) + (x,), "extra", cls
        info = cls.model_fields[x]
        path.append(x)
        sub, is_list = _unwrap(info.annotation)
        if sub is None:
            return tuple(path), "field", info
        if is_list and k + 1 < len(loc) and isinstance(loc[k + 1], int):
            path.append(loc[k + 1])
            k += 1
        elif is_list:  # the array itself is wrong
            return tuple(path), "field", info
        elif k + 1 == len(loc):
            return tuple(path), "table", sub
        cls = sub
        k += 1
    return tuple(path), "table", cls


def _value(doc: Any, path: tuple[Any, ...]) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def _message(model: type[BaseModel], doc: Any, errors: list[Any], dialect: Dialect,
             prefix: tuple[Any, ...] = ()) -> str:
    found = []
    for n, err in enumerate(errors):
        path, kind, info = _locate(model, prefix + tuple(err["loc"]))
        top = path[0] if path else ""
        order = list(model.model_fields).index(top) if top in model.model_fields else -1
        # the old loaders' order: unknown top-level keys first, then table by table, a
        # table's unknown keys before its values
        found.append(((order, 0 if kind == "extra" else 1, n), path, kind, info, err))
    _, path, kind, info, err = min(found, key=lambda f: f[0])
    table = dialect.table_name(path[:-1])
    if kind == "extra":
        keys = [str(f[1][-1]) for f in found if f[2] == "extra" and f[1][:-1] == path[:-1]]
        return dialect.unknown(table, keys, list(info.model_fields))
    if err["type"] == "missing":
        return dialect.missing(table, str(path[-1]), kind == "table")
    got = _value(doc, path)
    if kind == "table":
        return dialect.not_table(dialect.table_name(path), got)
    return dialect.bad(table, str(path[-1]), info.description or "valid", got)


def validate(model: type[Table], doc: Any, dialect: Dialect) -> Any:
    """Validate a parsed document (or one table) against ``model``.

    Parameters
    ----------
    model : type of Table
        The document's (or the table's) model.
    doc : dict
        The parsed TOML.
    dialect : Dialect
        The format's wording, with the source named in messages.

    Returns
    -------
    Table
        The validated document.

    Raises
    ------
    ConfigError
        One line naming the source and the first bad key, what it must be and what it is.
    """
    try:
        return model.model_validate(doc)
    except ValidationError as exc:
        raise ConfigError(_message(model, doc, exc.errors(include_url=False), dialect)) from None


def validate_table(model: type[Table], name: str, value: Any, dialect: Dialect) -> Any:
    """Validate one table ``name`` of a document whose model is ``model``.

    Parameters
    ----------
    model : type of Table
        The document's model (``name`` is one of its fields, holding a table).
    name : str
        The table.
    value : dict
        Its parsed content.
    dialect : Dialect
        As in :func:`validate`.

    Returns
    -------
    Table
        The validated table.

    Raises
    ------
    ConfigError
        As :func:`validate` would for a document holding only this table.
    """
    sub, _ = _unwrap(model.model_fields[name].annotation)
    assert sub is not None
    try:
        return sub.model_validate(value)
    except ValidationError as exc:
        raise ConfigError(_message(model, {name: value}, exc.errors(include_url=False), dialect,
                                   (name,))) from None


class _TomlSchema(GenerateJsonSchema):
    """JSON Schema of a TOML format: TOML has no null, so an optional key is just absent."""

    def nullable_schema(self, schema: Any) -> Any:
        return self.generate_inner(schema["schema"])

    def default_schema(self, schema: Any) -> Any:
        out = super().default_schema(schema)
        if "default" in out and out["default"] is None:
            del out["default"]
        return out


def json_schema(model: type[BaseModel], title: str, *, toml: bool = True) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a format, for editors.

    Parameters
    ----------
    model : type of BaseModel
        The document's model.
    title : str
        The schema's title.
    toml : bool
        A TOML format (optional keys are absent, never null); False for JSON formats.

    Returns
    -------
    dict
    """
    schema = model.model_json_schema(schema_generator=_TomlSchema if toml else GenerateJsonSchema)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema, "title": title}
