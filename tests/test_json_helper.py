"""The one JSON helper (fsnn_toolbox._json) that model files, simulate JSON, the sweep
summary and --json output all use."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox._json import dumps, to_jsonable


class _Obj:
    def to_dict(self):
        return {"a": np.float64(1.5), "b": (np.int64(2), np.bool_(True))}


def test_numpy_paths_results_and_nonfinite_become_json_types():
    got = to_jsonable({1: np.array([1.0, np.nan]), "p": Path("x/y"), "o": _Obj(),
                       "f": np.float32(0.5), "i": np.int32(-3), "b": np.bool_(False),
                       "inf": math.inf, "t": (1, "s", None, True)})
    assert got == {"1": [1.0, None], "p": "x/y", "o": {"a": 1.5, "b": [2, True]}, "f": 0.5,
                   "i": -3, "b": False, "inf": None, "t": [1, "s", None, True]}
    assert type(got["i"]) is int and type(got["b"]) is bool and type(got["f"]) is float
    json.dumps(got, allow_nan=False)  # plain JSON now


def test_dumps_matches_json_dumps_of_the_cleaned_object_and_refuses_what_json_cannot_hold():
    obj = {"w": np.linspace(0, 1, 7), "n": {"x": np.float64(1e-300)}}
    assert dumps(obj, indent=2) == json.dumps(to_jsonable(obj), indent=2, allow_nan=False)
    assert dumps(obj) == json.dumps(to_jsonable(obj), allow_nan=False)
    with pytest.raises(TypeError):
        dumps({"x": object()})


def test_the_cli_and_the_model_file_use_the_same_helper():
    from fsnn_toolbox.cli import _common
    from fsnn_toolbox.model import modelfile
    from fsnn_toolbox.sweep import runner

    assert _common.to_jsonable is to_jsonable
    assert modelfile.to_jsonable is to_jsonable and runner.to_jsonable is to_jsonable
    assert not hasattr(modelfile, "_clean") and not hasattr(runner, "_jsonable")
