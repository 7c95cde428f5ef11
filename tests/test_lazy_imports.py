"""The stages' package faces are lazy (PEP 562, ``fsnn_toolbox._lazy``): importing a stage,
or one module of it, loads none of its other modules and none of the heavy libraries, and
every public name still resolves."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fsnn_toolbox._lazy import lazy_face, read_face

STAGES = ["data", "model", "sim", "ident", "design", "report", "sweep", "export", "robot"]
HEAVY = ("numba", "scipy", "sklearn", "pandas", "matplotlib", "casadi", "control", "jinja2")


def _fresh(code: str) -> dict:
    """Run ``code`` in a new interpreter; it prints one JSON object."""
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True, check=True)
    return json.loads(r.stdout)


def test_importing_a_stage_or_one_module_loads_nothing_else() -> None:
    out = _fresh(f"""
        import importlib, json, sys
        heavy = {HEAVY!r}
        res = {{}}
        for target in ["fsnn_toolbox", *["fsnn_toolbox." + s for s in {STAGES!r}],
                       "fsnn_toolbox.sim.laws"]:
            before = set(sys.modules)
            importlib.import_module(target)
            new = set(sys.modules) - before
            res[target] = sorted(m for m in new if m.split(".")[0] in heavy)
        res["stage modules"] = sorted(m for m in sys.modules if m.startswith("fsnn_toolbox.")
                                      and m.count(".") >= 2 and not m.endswith("._lazy"))
        print(json.dumps(res))
    """)
    # sim.laws needs the model stage's learning-rate module (numpy only), nothing else
    assert out.pop("stage modules") == [
        "fsnn_toolbox.model.basis", "fsnn_toolbox.model.lr", "fsnn_toolbox.sim.laws",
    ]
    assert all(v == [] for v in out.values()), out


def test_every_public_name_resolves_and_is_in_the_face() -> None:
    for stage in STAGES:
        mod = importlib.import_module(f"fsnn_toolbox.{stage}")
        table = read_face(mod.__file__)
        assert set(mod.__all__) <= set(table), (stage, set(mod.__all__) - set(table))
        for name in mod.__all__:
            value = getattr(mod, name)
            assert vars(mod)[name] is value  # kept after the first access
        assert set(mod.__all__) <= set(dir(mod))


def test_submodules_are_attributes_and_unknown_names_are_not() -> None:
    sim = importlib.import_module("fsnn_toolbox.sim")
    assert sim.paper is importlib.import_module("fsnn_toolbox.sim.paper")
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        sim.no_such_name  # noqa: B018
    with pytest.raises(AttributeError):
        sim.__wrapped__  # noqa: B018


def test_a_face_with_anything_but_relative_imports_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "__init__.py"
    for block in ("import numpy", "from numpy import *", "from .a import b as c",
                  "from os import path"):
        bad.write_text(f"from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    {block}\n")
        with pytest.raises(ValueError, match="line 3"):
            read_face(str(bad))
    bad.write_text("if TYPE_CHECKING:\n    from .a import b\n    from ..c import d, e\n")
    assert read_face(str(bad)) == {"b": ".a", "d": "..c", "e": "..c"}
    getattr_, dir_ = lazy_face("fsnn_toolbox.sim", str(bad))
    with pytest.raises(AttributeError):
        getattr_("zz_not_there")
