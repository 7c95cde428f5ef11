"""The toolbox's one JSON sanitiser: numpy, paths and result objects to JSON types.

Every JSON the toolbox writes (model files, ``fsnn simulate`` JSON, the sweep summary,
``--json`` output) goes through :func:`to_jsonable`: numpy scalars and arrays become
Python numbers and lists, ``Path`` becomes ``str``, an object with ``to_dict()`` becomes
that dict, and NaN/inf become ``None`` (JSON has no non-finite numbers).  Importing this
module does not import numpy (``fsnn --help`` stays fast).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

__all__ = ["to_jsonable", "dumps"]


def to_jsonable(obj: Any) -> Any:
    """``obj`` with every part converted to a JSON type.

    Parameters
    ----------
    obj : object
        Dicts (keys become ``str``), lists and tuples (become lists), numpy arrays and
        scalars, floats, paths, objects with a ``to_dict()`` method, JSON scalars.

    Returns
    -------
    object
        Plain dicts, lists, ``str``, ``int``, ``bool``, finite ``float`` and ``None``.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    np = sys.modules.get("numpy")  # a numpy value implies numpy is imported already
    if np is not None:
        if isinstance(obj, np.ndarray):
            return to_jsonable(obj.tolist())
        if isinstance(obj, np.bool_):
            return bool(obj)
        if isinstance(obj, np.integer):
            return int(obj)
        if isinstance(obj, np.floating):
            obj = float(obj)
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "to_dict"):
        return to_jsonable(obj.to_dict())
    return obj


def dumps(obj: Any, *, indent: int | None = None) -> str:
    """``json.dumps(to_jsonable(obj))`` with non-finite numbers refused.

    Parameters
    ----------
    obj : object
        See :func:`to_jsonable`.
    indent : int, optional
        Indentation of the JSON text (None: one line).

    Returns
    -------
    str
        The JSON text (no trailing newline).
    """
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False)
