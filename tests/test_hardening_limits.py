"""Resource limits, determinism and physical properties across stages (hardening)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fsnn_toolbox.cli import main
from fsnn_toolbox.errors import ParameterError, ResourceLimitError
from fsnn_toolbox.sim import load_scenario, simulate


def test_long_simulation_needs_explicit_flag(monkeypatch):
    sc = load_scenario("paper_pd")
    monkeypatch.setenv("FSNN_MAX_STEPS", "1000")
    with pytest.raises(ResourceLimitError, match=r"400000 steps, over the limit of 1000.*allow_long"):
        simulate(sc)
    monkeypatch.setenv("FSNN_MAX_STEPS", "1e9")
    monkeypatch.setenv("FSNN_MAX_LOG_VALUES", "1000")
    with pytest.raises(ResourceLimitError, match="would log"):
        simulate(sc)
    short = sc.with_overrides({"time.duration": 0.05})
    assert simulate(short, allow_long=True).status == "ok"


def test_cli_simulate_limit_exit_2(monkeypatch, capsys):
    monkeypatch.setenv("FSNN_MAX_STEPS", "1000")
    assert main(["simulate", "paper_pd"]) == 2
    err = capsys.readouterr().err
    assert "--allow-long" in err and len(err.strip().splitlines()) == 1


def test_simulation_is_deterministic_to_the_byte():
    sc = load_scenario("paper_n2").with_overrides({"time.duration": 2.0})
    a, b = simulate(sc, log_weights=True), simulate(sc, log_weights=True)
    fa, fb = a.to_frame(), b.to_frame()
    assert fa.to_numpy().tobytes() == fb.to_numpy().tobytes()
    assert json.dumps(a.summary, sort_keys=True) == json.dumps(b.summary, sort_keys=True)


def test_fit_cli_is_deterministic_to_the_byte(tmp_path, capsys):
    from tests.conftest import DATASETS

    args = ["fit", str(DATASETS / "brake_wheel.csv"), "--target", "tau_Nm", "--input", "omega_rad_s",
            "--harmonics", "4", "--method", "delta", "--epochs", "3", "--seed", "5"]
    for name in ("a.json", "b.json"):
        assert main([*args, "-o", str(tmp_path / name)]) == 0
    capsys.readouterr()
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()


@settings(max_examples=15, deadline=None)
@given(inertia=st.floats(1e-3, 1.0), v0=st.floats(-5.0, 5.0), q0=st.floats(-1.0, 1.0))
def test_frictionless_free_wheel_keeps_its_energy(inertia, v0, q0):
    # no friction, no damping, no torque: the exact step keeps J v^2 / 2 to rounding
    import tomllib

    from fsnn_toolbox.sim import builtin_scenarios, scenario_from_dict

    d = tomllib.loads(builtin_scenarios()["paper_pd"].read_text())
    d["plant"]["inertia"] = inertia
    d["friction"] = {"model": "none"}
    d["controller"] = {"kind": "open_loop"}
    d["time"] = {"duration": 1.0, "step": 1e-3, "mode": "continuous", "log_interval": 0.01}
    d["initial"] = {"q": q0, "q_dot": v0}
    sc = scenario_from_dict(d, source="free wheel")
    f = simulate(sc).to_frame()
    energy = 0.5 * inertia * f["q_dot"].to_numpy() ** 2
    assert np.max(np.abs(energy - energy[0])) <= 1e-12 * max(energy[0], 1e-300) + 1e-300
    np.testing.assert_allclose(f["q"].to_numpy(), q0 + v0 * f["t"].to_numpy(), rtol=1e-12, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(kv=st.floats(0.1, 100.0), factor=st.floats(1.0, 10.0), eps=st.floats(0.01, 20.0),
       lam=st.floats(0.5, 50.0))
def test_bounds_are_monotone_in_kv(kv, factor, eps, lam):
    from fsnn_toolbox.design import kv_min, ultimate_bounds

    a = ultimate_bounds("gradient", kv=kv, lam=lam, eps_bound=eps)
    b = ultimate_bounds("gradient", kv=kv * factor, lam=lam, eps_bound=eps)
    assert b.r_radius <= a.r_radius and b.e_bound <= a.e_bound
    # the smallest K_v for the bound at kv is at most kv
    assert kv_min(a.e_bound, lam=lam, eps_bound=eps) <= kv * (1 + 1e-9)


@pytest.mark.parametrize("var", ["FSNN_MAX_STEPS", "FSNN_MAX_LOG_VALUES", "FSNN_MAX_NEURON_STEPS",
                                 "FSNN_SPECIALISE_NEURON_STEPS"])
def test_bad_limit_variable_is_one_line_exit_2(monkeypatch, capsys, var):
    monkeypatch.setenv(var, "abc")
    sc = load_scenario("paper_n2").with_overrides({"time.duration": 0.01})
    with pytest.raises(ParameterError, match=var):
        simulate(sc)
    if var.startswith("FSNN_MAX_"):  # read before the run starts: the CLI runs nothing
        assert main(["simulate", "paper_n2", "--quiet"]) == 2  # no first-run compile notice
        err = capsys.readouterr().err
        assert var in err and "abc" in err and len(err.strip().splitlines()) == 1, err


def test_bad_sweep_and_memory_limits_are_parameter_errors(monkeypatch, tmp_path, capsys):
    from pathlib import Path

    from fsnn_toolbox.model.basis import memory_limit_bytes

    monkeypatch.setenv("FSNN_MEMORY_LIMIT", "lots")
    with pytest.raises(ParameterError, match="FSNN_MEMORY_LIMIT"):
        memory_limit_bytes()
    monkeypatch.setenv("FSNN_MEMORY_LIMIT", str(64 << 20))
    assert memory_limit_bytes() == 64 << 20
    monkeypatch.delenv("FSNN_MEMORY_LIMIT")
    monkeypatch.setenv("FSNN_MAX_SWEEP_STEPS", "-1")
    sweep = Path(__file__).resolve().parents[1] / "reports" / "sweeps" / "quick_grid.toml"
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "FSNN_MAX_SWEEP_STEPS" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()
