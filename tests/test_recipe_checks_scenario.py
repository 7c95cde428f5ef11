"""[checks] takes K_v, lambda, the inertia and the damping from the scenario it checks; a
hand-typed value that disagrees is reported (a warning in the report and on stderr)."""

from __future__ import annotations

from pathlib import Path

import pytest

from fsnn_toolbox.errors import ConfigError
from fsnn_toolbox.report import load_recipe

HEAD = """
[report]
name = "t"

[data]
path = "log.csv"
time = "t"

[fit]
target = "f"
inputs = ["v"]

"""


def _recipe(tmp_path: Path, body: str) -> Path:
    (tmp_path / "log.csv").write_text("t,v,f\n0,0.1,1\n0.01,0.2,1\n0.02,-0.1,-1\n", encoding="utf-8")
    p = tmp_path / "r.toml"
    p.write_text(HEAD + body, encoding="utf-8")
    return p


def test_the_checks_default_to_the_first_closed_loop_run(tmp_path):
    r = load_recipe(_recipe(tmp_path, '[checks]\ne_max = 0.01\n\n[[closed_loop.run]]\nscenario = "paper_n2"\n'
                                      'overrides = { "controller.kv" = 3.0 }\n'))
    c = r.checks
    assert (c.inertia, c.kv, c.lam, c.options["damping"]) == (0.003164, 3.0, 15.0, 0.0)
    assert c.scenario == "paper_n2" and c.notices == ()


def test_checks_scenario_names_the_scenario_explicitly(tmp_path):
    r = load_recipe(_recipe(tmp_path, '[checks]\nscenario = "paper_pd"\nlam = 15.0\n'))
    assert (r.checks.kv, r.checks.lam, r.checks.scenario) == (2.0, 15.0, "paper_pd")


def test_a_hand_typed_value_that_disagrees_is_a_notice(tmp_path):
    r = load_recipe(_recipe(tmp_path, '[checks]\nkv = 2.5\ninertia = 0.003164\n\n'
                                      '[[closed_loop.run]]\nscenario = "paper_n2"\n'))
    assert r.checks.kv == 2.5  # the typed value is checked, and said to disagree
    assert r.checks.notices == ("[checks].kv = 2.5 differs from controller.kv = 2 of the scenario "
                                "'paper_n2' the checks describe; the checks use 2.5",)


def test_the_study_reports_the_notice_as_a_warning(tmp_path):
    import warnings

    from fsnn_toolbox.report import study

    r = load_recipe(_recipe(tmp_path, '[checks]\nkv = 2.5\n\n[[closed_loop.run]]\nscenario = "paper_n2"\n'))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(AttributeError):  # the notices come first; then it needs a fit (None here)
            study._gains(r, None)  # type: ignore[arg-type]
    assert [str(w.message) for w in caught] == list(r.checks.notices)


def test_without_a_scenario_the_design_values_are_required(tmp_path):
    with pytest.raises(ConfigError, match=r"r.toml: \[checks\].kv is required \(or \[checks\].scenario"):
        load_recipe(_recipe(tmp_path, "[checks]\ninertia = 1.0\nlam = 15.0\n"))


def test_a_cascade_scenario_gives_no_kv_or_lambda(tmp_path):
    # the drive's velocity gain is not the r-loop's K_v: only the plant's values are taken
    sc = tmp_path / "casc.toml"
    sc.write_text('[plant]\ninertia = 2.0\ndamping = 0.5\n[controller]\nkind = "cascade"\nkv = 300.0\n'
                  'kp = 20.0\ngain = 1.0\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"\[checks\].kv is required"):
        load_recipe(_recipe(tmp_path, '[checks]\nscenario = "casc.toml"\n'))
    r = load_recipe(_recipe(tmp_path, '[checks]\nscenario = "casc.toml"\nkv = 3.0\nlam = 10.0\n'))
    assert (r.checks.inertia, r.checks.options["damping"], r.checks.notices) == (2.0, 0.5, ())
