"""The user's own machine in a scenario: logged reference and disturbance, the drive's cascade
controller, and the online FSNN started from (or frozen at) a fitted model file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp

from fsnn_toolbox.cli import main
from fsnn_toolbox.errors import ConfigError
from fsnn_toolbox.model import FSNNRegressor, save_model
from fsnn_toolbox.sim import Signal, scenario_from_dict, simulate

ROOT = Path(__file__).resolve().parents[1]
EMPS = ROOT / "datasets" / "DATA_EMPS.csv"
# the EMPS drive (datasets/DATA_EMPS_constants.csv) and the authors' IDIM model
KP, KV, GTAU = 160.18, 243.45, 35.15065188
M, FV, FC, OFFSET = 95.1089, 203.5034, 20.3935, -3.1648


def _log(tmp: Path, name: str, t: np.ndarray, **cols: np.ndarray) -> Path:
    p = tmp / name
    pd.DataFrame({"t_s": t, **cols}).to_csv(p, index=False)
    return p


def test_log_reference_interpolates_and_differentiates(tmp_path):
    t = np.arange(0.0, 4.0 + 1e-12, 1e-3)
    p = _log(tmp_path, "ref.csv", t + 2.0, q_rad=0.3 * np.sin(2.0 * t))  # the log starts at 2 s
    sig = Signal.from_dict({"kind": "log", "file": str(p), "time": "t_s", "column": "q_rad"})
    assert sig.duration == pytest.approx(4.0)
    tt = np.array([0.0, 1e-3, 1.5e-3, 1.0, 3.9995])
    out = sig.evaluate(tt)
    # linear interpolation between samples: exact at a sample, the chord between two
    assert out[0, 0] == 0.0 and out[0, 1] == pytest.approx(0.3 * math.sin(2e-3), abs=1e-15)
    assert out[0, 2] == pytest.approx(0.15 * (math.sin(2e-3) + math.sin(4e-3)), abs=1e-15)
    # derivatives by the loader's filter and differences, away from the ends
    mid = np.array([1.0, 2.0, 3.0])
    d = sig.evaluate(mid)
    assert np.allclose(d[1], 0.6 * np.cos(2 * mid), atol=2e-4)
    assert np.allclose(d[2], -1.2 * np.sin(2 * mid), atol=2e-3)
    # or from given columns
    p2 = _log(tmp_path, "ref2.csv", t, q_rad=0.3 * np.sin(2 * t), v=0.6 * np.cos(2 * t))
    s2 = Signal.from_dict({"kind": "log", "file": str(p2), "time": "t_s", "column": "q_rad", "velocity": "v"})
    assert s2.evaluate([1.0])[1, 0] == pytest.approx(0.6 * math.cos(2.0), abs=1e-12)


def test_log_disturbance_is_held_and_drives_a_free_mass(tmp_path):
    # a frictionless 2 kg mass pushed by a logged force of 4 N then -4 N: q = F t^2 / (2 m)
    t = np.arange(0.0, 2.0 + 1e-12, 1e-2)
    f = np.where(t < 1.0 - 1e-9, 4.0, -4.0)
    p = _log(tmp_path, "f.csv", t, force_N=f / 2.0)
    sc = scenario_from_dict({
        "plant": {"inertia": 2.0},
        "disturbance": {"kind": "log", "file": "f.csv", "time": "t_s", "column": "force_N", "gain": 2.0},
        "controller": {"kind": "open_loop"},
        "time": {"duration": 2.0, "step": 1e-3, "log_interval": 1e-2},
    }, source=str(tmp_path / "s.toml"))
    assert sc.disturbance.params["file"] == str(p.resolve())
    assert sc.disturbance.evaluate([0.999, 1.0, 1.005])[0].tolist() == [4.0, -4.0, -4.0]
    res = simulate(sc)
    tt = res["t"]
    exact = np.where(tt <= 1.0, tt**2, 1.0 + 2.0 * (tt - 1.0) - (tt - 1.0) ** 2)  # 4/(2*2) = 1
    assert np.max(np.abs(res["q"] - exact)) < 1e-12
    assert res["disturbance"][tt < 0.999].tolist() == [4.0] * int(np.sum(tt < 0.999))


def test_a_run_longer_than_the_log_names_both_spans(tmp_path):
    t = np.arange(0.0, 1.0 + 1e-12, 1e-2)
    _log(tmp_path, "r.csv", t, q=np.sin(t))
    d = {"plant": {"inertia": 1.0}, "reference": {"kind": "log", "file": "r.csv", "time": "t_s", "column": "q"},
         "time": {"duration": 2.0, "step": 1e-3}}
    with pytest.raises(ConfigError, match=r"time.duration = 2 s\) is longer than reference.file .*r.csv \(t_s from 0 to 1 s"):
        scenario_from_dict(d, source=str(tmp_path / "s.toml"))
    d["reference"]["column"] = "nope"
    with pytest.raises(ConfigError, match="nope"):
        scenario_from_dict(d, source=str(tmp_path / "s.toml"))


def test_cascade_matches_an_independent_ode_solution():
    # linear plant J q'' + B q' = G kv (kp (q_d - q) - q'), q_d = 0.01 sin(3 t)
    J, B, kp, kv, G = 2.0, 5.0, 40.0, 1.5, 10.0
    sc = scenario_from_dict({
        "plant": {"inertia": J, "damping": B},
        "reference": {"kind": "sine", "amplitude": 0.01, "frequency": 3.0},
        "controller": {"kind": "cascade", "kp": kp, "kv": kv, "gain": G},
        "time": {"duration": 2.0, "step": 1e-5, "log_interval": 1e-2},
    })
    res = simulate(sc)

    def rhs(t, x):
        q, v = x
        return [v, (G * kv * (kp * (0.01 * math.sin(3 * t) - q) - v) - B * v) / J]

    sol = solve_ivp(rhs, (0, 2), [0, 0], method="LSODA", rtol=1e-11, atol=1e-14, t_eval=res["t"])
    assert np.max(np.abs(res["q"] - sol.y[0])) < 2e-4 * 0.01
    assert res["tau"][50] == pytest.approx(G * kv * (kp * res["e"][50] - res["q_dot"][50]), rel=1e-12)


def test_emps_replay_of_the_idim_model_reproduces_the_logged_force():
    # the drive's own loop at 1 kHz around the authors' IDIM model, the logged reference
    sc = scenario_from_dict({
        "plant": {"inertia": M, "damping": FV},
        "friction": {"model": "coulomb", "fc": FC},
        "reference": {"kind": "log", "file": str(EMPS), "time": "t_s", "column": "qg_m"},
        "disturbance": {"kind": "ramp", "rate": 0.0, "offset": -OFFSET},
        "controller": {"kind": "cascade", "kp": KP, "kv": KV, "gain": GTAU},
        "time": {"duration": 24.8, "step": 1e-4, "mode": "sampled", "sample_period": 1e-3,
                 "log_interval": 1e-3},
        "initial": {"q": 7.45e-06},
        "metrics": {"first_window": 1.0, "last_window": 5.0},
    })
    res = simulate(sc)
    log = pd.read_csv(EMPS)
    n = res["t"].size
    f = log["force_N"].to_numpy()[:n]
    rel = 100 * np.linalg.norm(res["tau"] - f) / np.linalg.norm(f)
    # about 5.3 % (measured independently for the issue with the same controller and step)
    assert 5.0 < rel < 5.6
    assert np.sqrt(np.mean((res["q"] - log["qm_m"].to_numpy()[:n]) ** 2)) < 1e-4


def _friction(v: np.ndarray) -> np.ndarray:
    return 2.0 * np.tanh(v / 0.05) + 0.5 * v


def _warm_scenario(tmp_path: Path, model: str | None, frozen: bool = False) -> dict:
    ctrl: dict = {"kind": "cascade_fsnn", "kp": 20.0, "kv": 2.0, "gain": 1.0, "inputs": ["q_d_dot"]}
    if model is not None:
        ctrl["initial_model"] = model
    else:
        ctrl.update(n_harmonics=5, domains=[[-1.0, 1.0]])
    if frozen:
        ctrl["frozen"] = True
    return {
        "plant": {"inertia": 0.05},
        "friction": {"model": "tanh", "fc": 2.0, "vt": 0.05, "fv": 0.5},
        "reference": {"kind": "sine", "amplitude": 0.4, "frequency": 2.0},
        "controller": ctrl,
        "law": {"adaptation_gain": 20.0},
        "time": {"duration": 6.0, "step": 1e-4, "log_interval": 1e-2},
        "metrics": {"first_window": 1.0, "last_window": 1.0},
    }


@pytest.fixture(scope="module")
def friction_model(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("warm")
    v = np.linspace(-0.95, 0.95, 4001)
    m = FSNNRegressor(5, domain=[(-1.0, 1.0)], input_names=["q_d_dot"]).fit(v[:, None], _friction(v))
    save_model(m, tmp / "friction.json", target="friction_N")
    return tmp / "friction.json"


def test_warm_start_takes_the_model_basis_and_weights(friction_model, tmp_path):
    sc = scenario_from_dict(_warm_scenario(tmp_path, str(friction_model)), source=str(tmp_path / "s.toml"))
    basis = sc.controller.build_basis(sc.reference.bounds())
    from fsnn_toolbox.model import load_model

    saved = load_model(friction_model)
    assert basis.n_neurons == saved.estimator.basis_.n_neurons
    assert np.array(sc.controller.initial_weights).tolist() == saved.estimator.weights_[: basis.n_neurons].tolist()
    v = np.linspace(-1, 1, 101)[:, None]
    assert np.array_equal(basis.evaluate(v), saved.estimator.basis_.evaluate(v))
    # round trip through the scenario-file form
    again = scenario_from_dict(sc.to_dict(), source="again")
    assert again.controller.initial_weights == sc.controller.initial_weights


@pytest.mark.slow
def test_warm_start_converges_faster_and_frozen_stays_put(friction_model, tmp_path):
    src = str(tmp_path / "s.toml")
    cold = simulate(scenario_from_dict(_warm_scenario(tmp_path, None), source=src))
    warm = simulate(scenario_from_dict(_warm_scenario(tmp_path, str(friction_model)), source=src))
    frozen_sc = scenario_from_dict(_warm_scenario(tmp_path, str(friction_model), frozen=True), source=src)
    frozen = simulate(frozen_sc)
    plain = simulate(scenario_from_dict(
        {**_warm_scenario(tmp_path, None), "controller": {"kind": "cascade", "kp": 20.0, "kv": 2.0}}))
    first = lambda r: r.summary["rms_e_first"]  # noqa: E731
    assert first(warm) < 0.5 * first(cold)
    assert frozen.summary["rms_e_last"] < 0.5 * plain.summary["rms_e_last"]
    assert np.array_equal(frozen.weights, np.array(frozen_sc.controller.initial_weights))
    assert frozen.learning is not None and frozen.learning.bound_used.startswith("frozen")
    assert not frozen_sc.controller.is_adaptive


def test_basis_mismatch_and_bad_inputs_are_clear_errors(friction_model, tmp_path):
    d = _warm_scenario(tmp_path, str(friction_model))
    d["controller"]["n_harmonics"] = 3
    with pytest.raises(ConfigError, match=r"harmonics \[3\].*is not the basis of initial_model .*harmonics \[5\]"):
        scenario_from_dict(d, source=str(tmp_path / "s.toml"))
    d = _warm_scenario(tmp_path, str(friction_model))
    d["controller"]["inputs"] = ["q_d", "q_d_dot"]
    with pytest.raises(ConfigError, match="has 2 name"):
        scenario_from_dict(d, source=str(tmp_path / "s.toml"))
    d = _warm_scenario(tmp_path, str(tmp_path / "nope.json"))
    with pytest.raises(ConfigError, match="initial_model"):
        scenario_from_dict(d, source=str(tmp_path / "s.toml"))
    d = _warm_scenario(tmp_path, None, frozen=True)
    d["controller"]["kind"] = "cascade"
    with pytest.raises(ConfigError, match="frozen"):
        scenario_from_dict(d, source=str(tmp_path / "s.toml"))


@pytest.mark.parametrize(
    ("table", "needle"),
    [
        ({"reference": {"kind": "log", "file": "missing.csv", "time": "t_s", "column": "q"}}, "missing.csv"),
        ({"reference": {"kind": "log", "file": "r.csv", "time": "t_s", "column": "zz"}}, "zz"),
        ({"reference": {"kind": "log", "file": "r.csv", "time": "t_s", "column": "q", "cutoff": -1}}, "cutoff"),
        ({"time": {"duration": 9.0, "step": 1e-3}}, "longer than"),
        ({"controller": {"kind": "pd_fsnn", "inputs": ["q_d_dot"], "initial_model": "r.csv"}}, "initial_model"),
    ],
)
def test_cli_bad_scenario_input_exits_2_with_one_line(tmp_path, capsys, table, needle):
    t = np.arange(0.0, 1.0 + 1e-12, 1e-2)
    _log(tmp_path, "r.csv", t, q=np.sin(t))
    base = {"plant": {"inertia": 1.0},
            "reference": {"kind": "log", "file": "r.csv", "time": "t_s", "column": "q"},
            "time": {"duration": 1.0, "step": 1e-3}}
    base.update(table)
    text = "\n".join(f"[{k}]\n" + "\n".join(f"{kk} = {_toml(vv)}" for kk, vv in v.items()) for k, v in base.items())
    path = tmp_path / "s.toml"
    path.write_text(text + "\n")
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and "Traceback" not in err[0]
    assert not out.exists() or not list(out.iterdir())


def _toml(v: object) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(v)


# ------------------------------------------------------------------ check-gains for the cascade
def test_cascade_l1_gain_is_the_dc_gain_when_not_oscillating():
    from fsnn_toolbox.design.cascade import check_cascade

    # zeta = (K + B) / (2 sqrt(J K kp)) = 40 / (2 sqrt(1 * 10 * 10)) = 2: impulse response >= 0
    c = check_cascade(inertia=1.0, kp=10.0, kv=10.0, gain=1.0, damping=30.0, eps_bound=1.0)
    assert c.damping_ratio == pytest.approx(2.0)
    assert c.l1_gain == pytest.approx(1.0 / 100.0, rel=1e-4)
    assert c.e_bound == pytest.approx(0.01, rel=1e-4)


def test_cascade_bound_holds_and_is_not_vacuous_in_simulation():
    from fsnn_toolbox.design.cascade import check_cascade

    J, B, kp, kv, G, fc = 0.5, 0.2, 30.0, 4.0, 2.0, 1.5
    amp, w = 0.2, 3.0
    c = check_cascade(inertia=J, kp=kp, kv=kv, gain=G, damping=B, eps_bound=fc,
                      reference_velocity_max=amp * w, reference_accel_max=amp * w * w)
    assert c.damping_ratio < 1  # an under-damped loop: ||g||_1 > DC gain
    assert c.l1_gain > 1.05 * c.dc_gain
    res = simulate(scenario_from_dict({
        "plant": {"inertia": J, "damping": B}, "friction": {"model": "coulomb", "fc": fc},
        "reference": {"kind": "sine", "amplitude": amp, "frequency": w},
        "controller": {"kind": "cascade", "kp": kp, "kv": kv, "gain": G},
        "time": {"duration": 10.0, "step": 1e-4, "log_interval": 1e-3},
    }))
    sup_e = float(np.max(np.abs(res["e"])))
    assert sup_e <= c.e_bound
    assert sup_e > 0.3 * c.e_bound


def test_cascade_bound_holds_on_the_real_emps_log():
    from fsnn_toolbox.design.cascade import check_cascade

    log = pd.read_csv(EMPS)
    c = check_cascade(inertia=M, kp=KP, kv=KV, gain=GTAU, damping=FV, eps_bound=FC + abs(OFFSET),
                      reference_velocity_max=0.125, reference_accel_max=0.95, static_friction=FC,
                      sample_time=1e-3, e_max=2e-3, units={"position": "m", "force": "N"})
    measured = float(np.max(np.abs(log["qg_m"] - log["qm_m"])))  # 0.85 mm
    assert measured <= c.e_bound <= 3 * measured
    assert c.passed and c.sampled_radius is not None and c.sampled_radius < 1
    assert "m/N" in c.summary()


def test_cascade_sampled_check_says_no_where_the_sampled_loop_diverges():
    from fsnn_toolbox.design.cascade import check_cascade
    from fsnn_toolbox.errors import SimulationError

    J, kp, kv = 0.01, 50.0, 1.0  # K T / J = 100 T: unstable near T = 20 ms
    bad = check_cascade(inertia=J, kp=kp, kv=kv, eps_bound=0.0, sample_time=0.03)
    good = check_cascade(inertia=J, kp=kp, kv=kv, eps_bound=0.0, sample_time=0.005)
    assert not bad.passed and bad.sampled_radius is not None and bad.sampled_radius > 1
    assert good.passed
    d = {"plant": {"inertia": J}, "reference": {"kind": "sine", "amplitude": 0.1, "frequency": 1.0},
         "controller": {"kind": "cascade", "kp": kp, "kv": kv},
         "time": {"duration": 6.0, "step": 1e-3, "mode": "sampled", "sample_period": 0.03, "log_interval": 0.03}}
    with pytest.raises(SimulationError):
        simulate(scenario_from_dict(d))
    d["time"].update(sample_period=0.005, log_interval=0.005)
    assert simulate(scenario_from_dict(d)).status == "ok"


def test_cli_check_gains_cascade_exit_codes(capsys):
    args = ["check-gains", "--controller", "cascade", "--inertia", "95.1", "--kp", "160.18", "--kv", "243.45",
            "--gain", "35.15", "--eps-bound", "23.6", "--reference-velocity-max", "0.125",
            "--reference-accel-max", "0.95", "--json"]
    import json

    assert main([*args, "--e-max", "0.002"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["controller"] == "cascade" and d["passed"]
    assert main([*args, "--e-max", "0.001"]) == 3  # the spec the bound cannot meet
    assert "tracking_spec" in capsys.readouterr().err
    assert main(["check-gains", "--controller", "cascade", "--inertia", "1", "--kv", "1", "--eps-bound", "1"]) == 2
    assert "--kp" in capsys.readouterr().err
