"""Controller export: the compiled PD + FSNN law drives the sim stage's plant (its exact
stick-slip step) and must reproduce the Python simulator's closed-loop trajectory."""

from __future__ import annotations

import ctypes
import json

import numpy as np
import pytest

from fsnn_toolbox.errors import ConfigError, ParameterError
from fsnn_toolbox.export import (
    STRICT_FLAGS,
    compile_object,
    compile_shared,
    export_controller_c,
    find_c_compiler,
    load_controller_library,
)
from fsnn_toolbox.model import FSNNRegressor, save_model
from fsnn_toolbox.sim import _kernels as K
from fsnn_toolbox.sim import layout as LY
from fsnn_toolbox.sim import load_scenario, scenario_from_dict, simulate
from fsnn_toolbox.sim.simulator import pack_scenario, sampled_loop_factor
from tests._support import require


@pytest.fixture(scope="module")
def cc() -> str:
    comp = find_c_compiler()
    if comp is None:
        require(False, "a C compiler (cc, gcc or clang)", "apt-get install gcc libc6-dev")
    return comp


def run_compiled(sc, res, lib_path):  # noqa: ANN001, ANN201
    """The simulator's time loop (``closed_loop`` modes 0 and 2) with the compiled law in place
    of the Python controller: returns the log rows ``(t, q, q_dot, tau, tau_fsnn)`` and the
    weights after the same number of updates as the simulator (it stops before the last one)."""
    L = load_controller_library(lib_path, res)
    pk = pack_scenario(sc)
    h = float(pk.tf[LY.TF_H])
    n_steps, mode, sps, log_every, nsub = (int(pk.tb[i]) for i in (
        LY.TB_N_STEPS, LY.TB_MODE, LY.TB_STEPS_PER_SAMPLE, LY.TB_LOG_EVERY, LY.TB_N_SUB))
    J, B = float(pk.pp[LY.PP_J]), float(pk.pp[LY.PP_B])
    x = pk.x0.copy()
    tmp, rs, ds = np.empty(2), np.empty(3), np.empty(3)
    st, m, ref = L.State(), L.Measurement(), L.Reference()
    L.init(ctypes.byref(st))
    rows = []
    tau = k_held = a_held = 0.0
    w_final = None
    for step in range(n_steps + 1):
        t = step * h
        K.signal_eval(pk.rkind, pk.rp, t, rs)
        q, v = float(x[0]), float(x[1])
        sample = mode != LY.MODE_SAMPLED or step % sps == 0
        if sample:
            if step == n_steps and res.n_neurons:
                w_final = np.array(st.w[:])
            m.q, m.q_dot = q, v
            ref.q_d, ref.q_d_dot, ref.q_d_ddot = (float(r) for r in rs)
            tau = L.step(ctypes.byref(st), ctypes.byref(m), ctypes.byref(ref))
        if step % log_every == 0:
            rows.append((t, q, v, tau, st.tau_fsnn))
        if step == n_steps:
            break
        if sample:
            if mode == LY.MODE_CONTINUOUS:
                k_held = st.k_velocity
                a_held = tau + k_held * v
            else:
                k_held, a_held = 0.0, tau
        K.signal_eval(pk.dkind, pk.dp, t + 0.5 * h, ds)
        K.plant_step(pk.fkind, pk.fp, J, B + k_held, a_held + ds[0], h, nsub, x, tmp)
    if w_final is None and res.n_neurons:
        w_final = np.array(st.w[:])
    return np.array(rows), w_final


def _compare(sc, tmp_path, cc, name="ctl"):  # noqa: ANN001, ANN202
    res = export_controller_c(sc, tmp_path, name=name)
    lib = compile_shared([res.source], tmp_path / f"lib{name}.so", cc=cc)
    rows, w = run_compiled(sc, res, lib)
    ref = simulate(sc)
    assert rows.shape[0] == ref.signals.shape[0]
    for j, col in enumerate(("t", "q", "q_dot", "tau", "tau_fsnn")):
        scale = max(1.0, float(np.max(np.abs(ref[col]))))
        assert np.max(np.abs(rows[:, j] - ref[col])) <= 1e-12 * scale, col
        # the C law mirrors control_law and _adapt operation for operation (same libm, same
        # order of the sums): the trajectories are equal bit for bit; if this fails while the
        # line above passes, the sim stage changed an order of operations the export must follow
        assert np.array_equal(rows[:, j], ref[col]), f"{col} is not bit-identical"
    if w is not None:
        assert np.array_equal(w, ref.weights)
    return res, ref, rows


def test_paper_n2_continuous_closed_loop_matches_the_simulator(tmp_path, cc):
    # the paper's converging configuration (FSNN inputs q_d, q_d'), shortened to 2 s
    sc = load_scenario("paper_n2").with_overrides({"time.duration": 2.0})
    res, ref, rows = _compare(sc, tmp_path, cc)
    assert res.info["sample_period_s"] == sc.time.step
    assert res.law is not None and res.law["kinds"] == ["gradient"]
    # the FSNN did learn and the wheel moved through stick-slip
    assert np.max(np.abs(ref["tau_fsnn"])) > 5.0
    assert np.any(rows[:, 2] == 0.0) or np.any(np.diff(np.sign(rows[:, 2])) != 0)


@pytest.mark.slow
def test_sampled_law_with_every_modification_matches_the_simulator(tmp_path, cc):
    sc = load_scenario("paper_n2").with_overrides({
        "time.duration": 3.0, "time.mode": "sampled", "time.sample_period": 1e-3,
        "law.learning_period": 1e-3, "law.sigma": 0.05, "law.kappa": 0.01, "law.w_max": 3.0,
        "law.dead_zone": 0.002, "plant.torque_limit": 10.0,
        "controller.form": "tensor", "controller.n_harmonics": [2, 3],
        "controller.jump": ["q_d_dot"], "controller.jump_kind": "stribeck",
        "controller.stribeck_velocity": [0.05],
    })
    res, ref, _ = _compare(sc, tmp_path, cc, name="smp")
    assert res.info["sample_period_s"] == pytest.approx(1e-3)
    assert res.info["sampled_loop_factor"] == pytest.approx(sampled_loop_factor(sc), rel=1e-12)
    assert res.law is not None and set(res.law["kinds"]) == {"sigma", "emod", "projection", "deadzone"}
    assert np.max(np.abs(ref["tau"])) == pytest.approx(10.0)  # saturation exercised
    assert np.linalg.norm(ref.weights) == pytest.approx(3.0, rel=1e-9)  # projection active


def test_pd_and_inverse_dynamics_export(tmp_path, cc):
    for kind in ("pd", "inverse_dynamics"):
        sc = load_scenario("paper_pd").with_overrides({"time.duration": 0.5, "controller.kind": kind})
        res, _, _ = _compare(sc, tmp_path / kind, cc, name=f"c_{kind}")
        assert res.n_neurons == 0 and res.law is None


def test_initial_weights_from_a_model_with_the_same_basis(tmp_path, cc):
    sc = load_scenario("paper_n2").with_overrides({"time.duration": 1.0})
    basis = sc.controller.build_basis(sc.reference.bounds())
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.55, 0.55, (500, 2))
    y = 10.0 * np.tanh(X[:, 1] / 0.05)
    model = FSNNRegressor(2, domain=basis.domain, base_frequency=basis.base_frequency).fit(X, y)
    save_model(model, tmp_path / "m.json")
    res = export_controller_c(sc, tmp_path, name="warm", initial_weights=tmp_path / "m.json")
    lib = load_controller_library(compile_shared([res.source], tmp_path / "libwarm.so", cc=cc), res)
    st = lib.State()
    lib.init(ctypes.byref(st))
    assert np.array_equal(np.array(st.w[:]), model.weights_)
    # a different basis is refused, naming both
    other = FSNNRegressor(3).fit(X, y)
    with pytest.raises(ConfigError, match="differs from the controller"):
        export_controller_c(sc, tmp_path / "x", initial_weights=other)
    with pytest.raises(ParameterError, match="initial_weights"):
        export_controller_c(sc, tmp_path / "x", initial_weights=np.zeros(3))


def test_controller_code_compiles_in_float32_without_double_promotion(tmp_path, cc):
    sc = load_scenario("paper_n2").with_overrides({"law.sigma": 0.1, "law.w_max": 20.0, "law.dead_zone": 1e-3,
                                                   "plant.torque_limit": 12.0})
    res = export_controller_c(sc, tmp_path, name="c32", float32=True)
    compile_object(res.source, tmp_path / "c32.o", cc=cc,
                   flags=(*STRICT_FLAGS, "-Wdouble-promotion", "-Wpedantic", "-Wshadow", "-Wconversion"))
    lib = load_controller_library(compile_shared([res.source], tmp_path / "libc32.so", cc=cc), res)
    st, m, ref = lib.State(), lib.Measurement(), lib.Reference()
    lib.init(ctypes.byref(st))
    m.q, m.q_dot = 0.01, -0.2
    ref.q_d, ref.q_d_dot, ref.q_d_ddot = 0.0, 0.5, 0.0
    tau = lib.step(ctypes.byref(st), ctypes.byref(m), ctypes.byref(ref))
    e, ed = -0.01, 0.7
    r = ed + 15.0 * e
    expected = 0.003164 * (0.0 + 15.0 * ed) + 2.0 * r  # W = 0 at the first step
    assert tau == pytest.approx(expected, rel=1e-6)
    assert st.r == pytest.approx(r, rel=1e-6)


def test_unsupported_scenarios_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="controller.kind 'exact'"):
        export_controller_c("paper_exact", tmp_path / "a")
    d = load_scenario("paper_n2").to_dict()
    d["friction"] = {"model": "viscous", "fv": 0.1}
    d["time"]["mode"] = "rk4"
    sc = scenario_from_dict(d)
    with pytest.raises(ConfigError, match="rk4"):
        export_controller_c(sc, tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_cli_scenario_export(tmp_path, capsys, cc):
    from fsnn_toolbox.cli import main

    assert main(["export", "--scenario", "paper_n5", "--out", str(tmp_path), "--name", "p5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["kind"] == "controller" and out["n_neurons"] == 101
    assert out["functions"][:2] == ["p5_init", "p5_step"]
    hdr = (tmp_path / "p5.h").read_text()
    assert "P5_SAMPLE_PERIOD" in hdr and "CLIPPED" in hdr
    compile_object(tmp_path / "p5.c", tmp_path / "p5.o", cc=cc)
    assert main(["export", "--scenario", "paper_n2", "--out", str(tmp_path), "--online-law", "sigma",
                 "--sigma", "1", "--adaptation-gain", "1"]) == 2
    assert "scenario's [law]" in capsys.readouterr().err


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_float32_law_in_closed_loop_stays_on_the_double_trajectory(tmp_path, cc, mode):
    over = {"time.duration": 2.0}
    if mode == "sampled":
        over.update({"time.duration": 4.0, "time.mode": "sampled", "time.sample_period": 1e-3,
                     "law.learning_period": 1e-3})
    sc = load_scenario("paper_n2").with_overrides(over)
    res = export_controller_c(sc, tmp_path, name=f"f32_{mode}", float32=True)
    rows, w = run_compiled(sc, res, compile_shared([res.source], tmp_path / f"libf32_{mode}.so", cc=cc))
    ref = simulate(sc)
    # float32 rounding only: q within a few 1e-6 rad (tracking errors are 1e-2 rad), W within 1e-4
    assert np.max(np.abs(rows[:, 1] - ref["q"])) < 1e-5
    assert np.max(np.abs(rows[:, 3] - ref["tau"])) < 1e-3
    assert np.linalg.norm(w - ref.weights) < 1e-4 * np.linalg.norm(ref.weights)
