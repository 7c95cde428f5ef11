"""Recipe validation: unknown keys and bad values are ConfigErrors naming the file and key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from fsnn_toolbox.errors import ConfigError, FSNNInputError
from fsnn_toolbox.report import load_recipe

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "reports").glob("*.toml"))

BASE = """
[report]
name = "t"
title = "T"

[data]
path = "{csv}"
time = "t"

[fit]
target = "f"
inputs = ["v"]

[checks]
inertia = 0.003164
kv = 2.0
lam = 15.0
"""


@pytest.fixture()
def csv(tmp_path: Path) -> Path:
    p = tmp_path / "log.csv"
    p.write_text("t,v,f\n0,0.1,1\n0.01,0.2,1\n0.02,-0.1,-1\n0.03,-0.2,-1\n", encoding="utf-8")
    return p


def _write(tmp_path: Path, csv: Path, extra: str = "", base: str = BASE) -> Path:
    p = tmp_path / "r.toml"
    p.write_text(base.format(csv=csv.name) + extra, encoding="utf-8")
    return p


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_recipes_validate(path: Path) -> None:
    r = load_recipe(path)
    assert r.name == path.stem
    assert len(r.sha256) == 64
    if r.data.path is not None:
        assert r.data.path.is_file()


def test_shipped_recipes_cover_the_issue() -> None:
    names = {p.stem for p in SHIPPED}
    assert {"paper_wheel", "brake_wheel", "emps"} <= names
    paper = load_recipe(ROOT / "reports" / "paper_wheel.toml")
    labels = [r.label for r in paper.closed_loop.runs]
    assert len(labels) == 5
    assert {r.scenario for r in paper.closed_loop.runs} >= {"paper_pd", "paper_n2", "paper_n5",
                                                           "paper_exact"}
    assert any(r.overrides.get("controller.kind") == "regressor" for r in paper.closed_loop.runs)


def test_minimal_recipe_defaults(tmp_path: Path, csv: Path) -> None:
    r = load_recipe(_write(tmp_path, csv))
    assert r.data.path == tmp_path / "log.csv"  # relative to the recipe file
    assert r.fit.form == "product" and r.fit.method == "lstsq"
    assert r.checks.eps_bound == "fit"
    assert r.closed_loop.runs == []
    assert math.isclose(r.closed_loop.window, 2 * math.pi)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ('form = "radial"\n', "[fit].form must be one of 'product', 'tensor'; got 'radial'"),
        ('method = "newton"\n', "[fit].method must be one of 'lstsq', 'delta'; got 'newton'"),
        ("n_harmonics = 0\n", "[fit].n_harmonics must be an integer in [1, 50]; got 0"),
        ("n_harmonics = [2, 3]\n", "[fit].n_harmonics must be an integer or a list of 1"),
        ("valid_fraction = 1.5\n", "[fit].valid_fraction must be a finite number >= 0 and <= 0.9; got 1.5"),
        ('inputs = "v"\n', "[fit].inputs must be a list of column names"),
        ('jump = ["w"]\n', "[fit].jump must be a list of names from 'v'; got 'w'"),
        ('baselines = ["lugre"]\n', "[fit].baselines must be a list of names from 'coulomb'"),
        ("colour = 1\n", "unknown key [fit].colour; allowed in [fit]: target, inputs"),
        ("delta_epochs = true\n", "[fit].delta_epochs must be an integer in [1, 10000]; got True"),
    ],
)
def test_bad_fit_values(tmp_path: Path, csv: Path, extra: str, message: str) -> None:
    base = BASE.replace('inputs = ["v"]\n', "") if extra.startswith("inputs") else BASE
    text = base.replace("[checks]", extra + "\n[checks]")
    p = tmp_path / "r.toml"
    p.write_text(text.format(csv=csv.name), encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        load_recipe(p)
    assert str(err.value).startswith(f"{p}: ")
    assert message in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("\n[closed_loop]\nspeed = 2\n", "unknown key [closed_loop].speed"),
        ('\n[[closed_loop.run]]\nscenario = "paper_n7"\n',
         "[closed_loop.run.0].scenario must be a scenario file (.toml) or a built-in name, one of"),
        ('\n[[closed_loop.run]]\nscenario = "nowhere/x.toml"\n', "[closed_loop.run.0].scenario 'nowhere/x.toml': no such file"),
        ("\n[closed_loop]\nmoments = []\n", "[closed_loop].moments must be a non-empty list of times"),
        ("\n[closed_loop]\nduration = -1\n", "[closed_loop].duration must be a finite number > 0"),
        ('\n[extra]\nx = 1\n', "unknown key [top level].extra"),
    ],
)
def test_bad_closed_loop_values(tmp_path: Path, csv: Path, extra: str, message: str) -> None:
    with pytest.raises(ConfigError, match=None) as err:
        load_recipe(_write(tmp_path, csv, extra))
    assert message in str(err.value)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("kv = 2.0", "kv = -2.0", "[checks].kv must be a finite number > 0; got -2.0"),
        ("kv = 2.0", 'kv = "2"', "[checks].kv must be a finite number > 0; got '2'"),
        ("kv = 2.0", 'kv = 2.0\nlaw = "fuzzy"',
         "[checks].law must be one of 'gradient', 'sigma', 'emod', 'projection', 'deadzone'; got 'fuzzy'"),
        ("kv = 2.0", 'kv = 2.0\neps_bound = "max"', "[checks].eps_bound must be a number >= 0 (N m) or \"fit\""),
        ("kv = 2.0\n", "", "[checks].kv is required"),
        ('name = "t"', 'name = "../evil"', "[report].name must be a file stem"),
        ('path = "{csv}"', 'path = "missing.csv"', "[data].path 'missing.csv': no such file"),
        ('path = "{csv}"', 'path = "{csv}"\nscenario = "paper_pd"', "[data] needs exactly one of path"),
        ('time = "t"', 'time = "t"\ndecimate = 0', "[data].decimate must be an integer in [1, 100000]; got 0"),
        ('time = "t"', 'time = "t"\nunits = ["s"]', "[data].units must be a table"),
    ],
)
def test_bad_values_elsewhere(tmp_path: Path, csv: Path, old: str, new: str, message: str) -> None:
    base = BASE.replace(old, new, 1)
    with pytest.raises(ConfigError) as err:
        load_recipe(_write(tmp_path, csv, base=base))
    assert message in str(err.value)


def test_missing_table_and_bad_toml(tmp_path: Path, csv: Path) -> None:
    p = _write(tmp_path, csv, base=BASE.split("[checks]")[0])
    # no [checks] and no closed loop: an identification-only recipe (issue 24 part 4)
    assert load_recipe(p).checks is None
    # a closed loop without [checks]: the design values come from its scenario
    r = load_recipe(_write(tmp_path, csv, '\n[[closed_loop.run]]\nscenario = "paper_n2"\n',
                           base=BASE.split("[checks]")[0]))
    assert r.checks is not None and r.checks.scenario == "paper_n2"
    p = _write(tmp_path, csv, base=BASE.split("[checks]")[0])
    p.write_text("[report\nname = 1", encoding="utf-8")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_recipe(p)
    p.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ConfigError, match="not a UTF-8 text file"):
        load_recipe(p)
    with pytest.raises(FSNNInputError, match="no such recipe file"):
        load_recipe(tmp_path / "nope.toml")


def test_overrides_flatten_nested_tables(tmp_path: Path, csv: Path) -> None:
    extra = ('\n[[closed_loop.run]]\nscenario = "paper_n2"\n[closed_loop.run.overrides]\n'
             'controller.kind = "regressor"\n"law.sigma" = 0.1\n')
    r = load_recipe(_write(tmp_path, csv, extra))
    assert r.closed_loop.runs[0].overrides == {"controller.kind": "regressor", "law.sigma": 0.1}
