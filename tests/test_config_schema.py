"""The configuration layer: the JSON Schemas for editors (shipped in docs/schemas/, printed
by ``fsnn schema``), the one ValidationError -> one-line message converter, and
``Scenario.with_overrides`` rebuilding only what the overrides touch."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from fsnn_toolbox.cli import main
from fsnn_toolbox.cli.schema import FORMATS, json_schema, schema_text
from fsnn_toolbox.errors import ConfigError
from tests._support import require_module

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "fsnn_toolbox" / "sim" / "scenarios").glob("*.toml")) + sorted(
    (ROOT / "reports" / "scenarios").glob("*.toml"))
FILES = {"scenario": SCENARIOS, "sweep": sorted((ROOT / "reports" / "sweeps").glob("*.toml")),
         "recipe": sorted((ROOT / "reports").glob("*.toml"))}


@pytest.mark.parametrize("name", sorted(FORMATS))
def test_the_shipped_schema_files_are_current(name):
    shipped = (ROOT / "docs" / "schemas" / f"{name}.schema.json").read_text(encoding="utf-8")
    assert shipped == schema_text(name), f"regenerate: fsnn schema {name} > docs/schemas/{name}.schema.json"


@pytest.mark.parametrize("name", sorted(FILES))
def test_every_shipped_file_validates_against_its_schema_and_a_bad_one_does_not(name):
    require_module("jsonschema", "test")
    import jsonschema
    validator = jsonschema.Draft202012Validator(json_schema(name))
    assert FILES[name]
    for path in FILES[name]:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
        errors = [e.message for e in validator.iter_errors(doc)]
        assert errors == [], (path.name, errors)
    bad = tomllib.loads(FILES[name][0].read_text(encoding="utf-8"))
    bad["colour"] = 1
    assert not validator.is_valid(bad)
    table = {"scenario": "time", "sweep": "summary", "recipe": "fit"}[name]
    bad = tomllib.loads(FILES[name][0].read_text(encoding="utf-8"))
    bad.setdefault(table, {})["bins" if name == "sweep" else "form" if name == "recipe" else "step"] = "x"
    assert not validator.is_valid(bad)


def test_fsnn_schema_prints_the_schema(capsys):
    assert main(["schema", "scenario"]) == 0
    assert capsys.readouterr().out == schema_text("scenario")
    assert main(["schema", "yaml"]) == 2
    assert "invalid choice: 'yaml'" in capsys.readouterr().err


def test_the_schema_command_keeps_fsnn_help_light():
    import subprocess
    import sys

    code = ("import sys; import fsnn_toolbox.cli as c; c.build_parser(); "
            "print(sorted(m for m in ('pydantic', 'numpy', 'pandas') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("doc, message", [
    ({"plant": {"inertia": 1, "mass": 2, "colour": 3}},
     "s.toml: unknown key(s) ['plant.colour', 'plant.mass']; allowed in [plant]: ['inertia', 'damping', "
     "'normal_force', 'torque_limit', 'model']"),
    ({"plant": {"inertia": True}}, "s.toml: plant.inertia must be a number, got True"),
    ({"plant": {"inertia": 1}, "controller": {"inputs": ["q", 3]}},
     "s.toml: controller.inputs must be a list of names, got ['q', 3]"),
    ({"plant": {"inertia": 1}, "controller": {"kind": "pdd"}},
     "s.toml: controller.kind must be one of ['open_loop', 'pd', 'inverse_dynamics'"),
    ({"plant": {"inertia": 1}, "time": 5}, "s.toml: [time] must be a table"),
    ({"plant": {"inertia": 1}, "zz": 1, "controller": {"kv": "x"}}, "s.toml: unknown key(s) ['zz']; allowed: ['name'"),
    ({"time": {}}, "s.toml: the [plant] table is required"),
])
def test_one_line_messages_name_the_key(doc, message):
    from fsnn_toolbox.sim import scenario_from_dict

    with pytest.raises(ConfigError) as exc:
        scenario_from_dict(doc, source="s.toml")
    assert str(exc.value).startswith(message) and "\n" not in str(exc.value)


OVERRIDES = [{"controller.kv": 3.0}, {"controller.lam": 9.0, "law.sigma": 0.01}, {"friction.fc": 5.0},
             {"plant.inertia": 0.01}, {"time.step": 1e-3}, {"metrics.last_window": 1.0},
             {"friction": {"model": "none"}}, {"name": "x2", "initial.q": 0.1},
             {"controller.n_harmonics": 3}, {"controller.kind": "pd"}]


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_with_overrides_equals_a_fresh_parse_of_the_overridden_file(path):
    import copy

    from fsnn_toolbox.sim import load_scenario, scenario_from_dict

    sc = load_scenario(path)
    for ov in OVERRIDES:
        d = copy.deepcopy(sc.to_dict())
        try:
            for key, value in ov.items():
                node = d
                *tables, last = key.split(".")
                for t in tables:
                    node = node[t]
                node[last] = value
            want: object = scenario_from_dict(d, source=f"{sc.name} (overridden)").to_dict()
        except (KeyError, ConfigError) as exc:
            want = type(exc)
        try:
            got: object = sc.with_overrides(ov).to_dict()
        except ConfigError as exc:
            got = KeyError if "no table" in str(exc) else type(exc)
        assert got == want, (path.name, ov)


def test_with_overrides_rebuilds_only_the_tables_it_changes(monkeypatch):
    from fsnn_toolbox.sim import load_scenario, signals

    sc = load_scenario(ROOT / "reports" / "scenarios" / "brake_wheel_replay_fsnn.toml")

    def refuse(*a, **k):
        raise AssertionError("the log signal was parsed again")

    monkeypatch.setattr(signals.Signal, "from_dict", classmethod(refuse))
    out = sc.with_overrides({"controller.kv": 3.0})
    assert out.controller.kv == 3.0 and out.reference is sc.reference and out.plant is sc.plant
    with pytest.raises(AssertionError, match="parsed again"):
        sc.with_overrides({"reference.interpolation": "linear"})


def test_a_basis_change_is_checked_against_the_initial_weights():
    from fsnn_toolbox.sim import load_scenario

    base = load_scenario("paper_n2")
    n = base.controller.build_basis(base.reference.bounds()).n_neurons
    sc = base.with_overrides({"controller.initial_weights": [0.0] * n})
    assert sc.with_overrides({"controller.kv": 2.5}).controller.initial_weights == (0.0,) * n
    with pytest.raises(ConfigError, match=rf"controller.initial_weights has {n} values but the basis has 101"):
        sc.with_overrides({"controller.n_harmonics": 5})


@pytest.mark.parametrize("ov, message", [
    ({"controller.kv": "x"}, "paper_n2 (overridden): controller.kv must be a number, got 'x'"),
    ({"controller.kvv": 1}, "paper_n2 (overridden): unknown key(s) ['controller.kvv']; allowed in [controller]"),
    ({"zz.kv": 1}, "override 'zz.kv': no table 'zz' (tables: ['controller', 'disturbance'"),
    ({"time.step": 0.3}, "paper_n2 (overridden): time.log_interval = 0.01 must be a whole multiple of 0.3 s"),
])
def test_with_overrides_refuses_as_the_file_would(ov, message):
    from fsnn_toolbox.sim import load_scenario

    with pytest.raises(ConfigError) as exc:
        load_scenario("paper_n2").with_overrides(ov)
    assert str(exc.value).startswith(message)


def test_the_taplo_rules_name_shipped_schemas_that_the_files_they_match_satisfy():
    require_module("jsonschema", "test")
    import jsonschema
    rules = tomllib.loads((ROOT / ".taplo.toml").read_text(encoding="utf-8"))["rule"]
    assert len(rules) == 3
    for rule in rules:
        schema = (ROOT / rule["schema"]["path"]).resolve()
        validator = jsonschema.Draft202012Validator(__import__("json").loads(schema.read_text(encoding="utf-8")))
        files = [p for pattern in rule["include"] for p in ROOT.glob(pattern)]
        assert files, rule
        for p in files:
            assert validator.is_valid(tomllib.loads(p.read_text(encoding="utf-8"))), (p, schema.name)
