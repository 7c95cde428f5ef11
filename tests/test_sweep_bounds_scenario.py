"""[bounds].disturbance_bound defaults to sup |d(t)| of the scenario swept; a typed value
below it is reported (ScenarioMismatchWarning), and a swept disturbance needs one typed."""

from __future__ import annotations

import warnings

import pytest

from fsnn_toolbox.errors import ConfigError, ScenarioMismatchWarning
from fsnn_toolbox.sweep import sweep_from_dict

SCENARIO = """
[plant]
inertia = 0.003164
[friction]
model = "coulomb"
fc = 1.0
[reference]
kind = "sine"
amplitude = 0.5
frequency = 1.0
[disturbance]
kind = "sine"
amplitude = 0.3
frequency = 2.0
[controller]
kind = "pd"
kv = 2.0
lam = 15.0
[time]
duration = 1.0
step = 1e-3
log_interval = 0.01
[metrics]
first_window = 0.5
last_window = 0.5
"""


def _spec(tmp_path, bounds=None, grid=None):
    (tmp_path / "dist.toml").write_text(SCENARIO, encoding="utf-8")
    d = {"sweep": {"scenario": "dist.toml"}, "grid": grid or {"controller.kv": [1.0, 2.0]}}
    if bounds is not None:
        d["bounds"] = bounds
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = sweep_from_dict(d, source=str(tmp_path / "s.toml"), base_dir=tmp_path)
    return spec, [w for w in caught if issubclass(w.category, ScenarioMismatchWarning)]


def test_the_default_is_the_scenarios_disturbance_amplitude(tmp_path):
    spec, caught = _spec(tmp_path)
    assert spec.disturbance_bound == 0.3 and spec.notices == () and caught == []


def test_a_larger_typed_bound_is_conservative_and_silent(tmp_path):
    spec, caught = _spec(tmp_path, {"disturbance_bound": 0.5})
    assert spec.disturbance_bound == 0.5 and caught == []


def test_a_typed_bound_below_the_disturbance_is_reported(tmp_path):
    spec, caught = _spec(tmp_path, {"disturbance_bound": 0.1})
    assert spec.disturbance_bound == 0.1  # kept: the user's value is what is checked
    msg = ("bounds.disturbance_bound = 0.1 N m is below sup |d(t)| = 0.3 N m of the scenario's "
           "disturbance: the computed bound does not cover the simulated runs")
    assert spec.notices == (msg,) and [str(w.message) for w in caught] == [msg]


def test_a_swept_disturbance_needs_a_typed_bound(tmp_path):
    with pytest.raises(ConfigError, match=r"s.toml: bounds.disturbance_bound is required: \[grid\]/\[random\] "
                                          r"sweep disturbance.amplitude"):
        _spec(tmp_path, grid={"disturbance.amplitude": [0.1, 0.2]})
    spec, _ = _spec(tmp_path, {"disturbance_bound": 0.2}, grid={"disturbance.amplitude": [0.1, 0.2]})
    assert spec.disturbance_bound == 0.2


def test_without_a_disturbance_the_default_stays_zero():
    spec = sweep_from_dict({"sweep": {"scenario": "paper_n2"}, "overrides": {"time.step": 1e-3},
                            "grid": {"controller.kv": [1.0]}})
    assert spec.disturbance_bound == 0.0
