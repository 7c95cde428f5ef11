"""The compiled kernel against its plain-Python twin, blow-up handling and batch mode."""

from __future__ import annotations

import numpy as np
import pytest

from fsnn_toolbox.errors import SimulationError
from fsnn_toolbox.sim import (
    Controller,
    Coulomb,
    LuGre,
    Plant,
    Scenario,
    Signal,
    Stribeck,
    TanhCoulomb,
    TimeBase,
    WeightLaw,
    simulate,
    simulate_batch,
)

J = 0.003164


def _fsnn(friction, mode="continuous", duration=0.05, **tkw):
    return Scenario(
        plant=Plant(J, 0.001, friction), reference=Signal.sine(0.5, 1.0),
        controller=Controller("pd_fsnn", 2.0, 15.0, inputs=("q_d", "q_d_dot"), n_harmonics=2),
        law=WeightLaw(learning_rate_fraction=0.25, sigma=0.01, w_max=100.0),
        time=TimeBase(duration, 1e-4, mode=mode, log_interval=1e-3, **tkw), name="k",
    )


@pytest.mark.parametrize("scenario", [
    _fsnn(Coulomb(10.0)),
    _fsnn(Stribeck(8.0, 10.0, 0.05, 0.1)),
    _fsnn(Stribeck(8.0, 10.0, 0.05, 0.1), mode="sampled", sample_period=1e-3),
    _fsnn(LuGre(1e3, 3.0, 0.01, 8.0, 10.0, 0.05), duration=0.02),
    _fsnn(TanhCoulomb(3.0, 0.1), mode="rk4"),
    Scenario(plant=Plant(J, 0.0, Coulomb(1.0)), reference=Signal.sine(0.5, 1.0),
             controller=Controller("regressor", 2.0, 15.0), law=WeightLaw(regressor_gains=(1e-3, 1e-2, 10.0)),
             time=TimeBase(0.05, 1e-4, log_interval=1e-3)),
], ids=["coulomb", "stribeck", "stribeck-sampled", "lugre", "tanh-rk4", "regressor"])
@pytest.mark.slow
def test_kernel_is_bit_identical_to_its_python_twin(scenario):
    fast = simulate(scenario, log_weights=True)
    slow = simulate(scenario, log_weights=True, oracle=True)
    assert np.array_equal(fast.signals, slow.signals)
    assert np.array_equal(fast.weights, slow.weights)


def test_sampled_paper_loop_at_10ms_blows_up_with_a_clear_message():
    # frictionless: the linear instability shows at once (with 10 N m of Coulomb friction the
    # loop is a bounded stick-slip chatter instead; see docs/notes_sim.md)
    sc = _fsnn(Coulomb(10.0), mode="sampled", duration=5.0, sample_period=0.01)
    sc = sc.with_overrides({"time.log_interval": 0.01, "friction": {"model": "none"}})
    with pytest.raises(SimulationError, match=r"stopped at t = [0-9.]+ s: .*sampled loop factor"):
        simulate(sc)
    res = simulate(sc, raise_on_failure=False)
    assert res.status != "ok" and res.stopped_at is not None and res.stopped_at < 5.0
    # (K_v + J lam + B) T / J > 2: the discretised r-loop is unstable
    assert res.extra["sampled_loop_factor"] > 2


def test_sampled_loop_below_the_bound_is_stable():
    sc = _fsnn(Coulomb(10.0), mode="sampled", duration=5.0, sample_period=1e-3)
    res = simulate(sc)
    assert res.extra["sampled_loop_factor"] < 2
    assert res.summary["rms_e_last"] < 0.05


def test_batch_runs_equal_single_runs():
    base = _fsnn(Coulomb(10.0), duration=0.5)
    runs = [base.with_overrides({"controller.kv": kv, "friction.fc": fc})
            for kv in (1.0, 2.0, 4.0) for fc in (5.0, 10.0)]
    batch = simulate_batch(runs)
    for i, sc in enumerate(runs):
        single = simulate(sc)
        # the batch keeps no logs, so it does not measure convergence (documented)
        conv_keys = {"weights_converged", "weights_settle_time_s", "error_settle_time_s", "settle_time_s",
                     "convergence_decided_by"}
        assert set(batch.metrics) == set(single.summary) - conv_keys
        for k in batch.metrics:
            assert batch.metrics[k][i] == single.summary[k]
        assert np.array_equal(batch.weights[i], single.weights)
    assert batch.status == ["ok"] * len(runs)
    frame = batch.to_frame()
    assert len(frame) == len(runs)


def test_robust_modifications():
    from fsnn_toolbox.sim import load_scenario

    base = load_scenario("paper_n2").with_overrides({"time.duration": 3.0})
    plain = simulate(base)
    proj = simulate(base.with_overrides({"law.w_max": 5.0}))
    assert proj["w_norm"].max() <= 5.0 + 1e-9 < plain["w_norm"].max()
    sig = simulate(base.with_overrides({"law.sigma": 0.5}))
    emod = simulate(base.with_overrides({"law.kappa": 0.5}))
    assert sig.summary["w_norm_final"] < plain.summary["w_norm_final"]
    assert emod.summary["w_norm_final"] < plain.summary["w_norm_final"]
    dead = simulate(base.with_overrides({"law.dead_zone": 1e6}))
    assert dead.summary["w_norm_final"] == 0.0


def test_learning_gain_given_absolutely_states_its_fraction():
    from fsnn_toolbox.sim import load_scenario

    sc = load_scenario("paper_n2").with_overrides({"time.duration": 0.1})
    d = sc.to_dict()
    del d["law"]["learning_rate_fraction"]
    d["law"]["adaptation_gain"] = 20.0
    from fsnn_toolbox.sim import scenario_from_dict

    res = simulate(scenario_from_dict(d))
    assert res.learning.adaptation_gain == 20.0
    assert res.learning.fraction == pytest.approx(20.0 * 0.01 / 0.4)
    assert "given absolutely" in res.learning.bound_used


def test_regressor_controller_learns_the_coulomb_level():
    from fsnn_toolbox.sim import load_scenario

    sc = load_scenario("paper_pd").with_overrides(
        {"controller.kind": "regressor", "law.regressor_gains": [0.001, 0.01, 10.0]})
    res = simulate(sc)
    assert res.weights[2] == pytest.approx(10.0, rel=0.01)
    assert res.summary["rms_e_last"] < 1e-3


@pytest.mark.slow
def test_whole_kernel_in_plain_python_is_bit_identical(tmp_path):
    """With NUMBA_DISABLE_JIT=1 every function (phi_row, the plant step, the controller) runs
    as plain Python: the compiled kernel must give the same bits."""
    import os
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from fsnn_toolbox.sim import load_scenario, simulate\n"
        "for name in ('paper_n2', 'paper_sampled_10ms'):\n"
        "    sc = load_scenario(name).with_overrides({'time.duration': 0.03, 'time.log_interval': 0.001})\n"
        "    r = simulate(sc, log_weights=True)\n"
        f"    np.save(r'{tmp_path}/' + name + '.npy', np.concatenate([r.signals.ravel(), r.weights]))\n"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=300)
    from fsnn_toolbox.sim import load_scenario

    for name in ("paper_n2", "paper_sampled_10ms"):
        sc = load_scenario(name).with_overrides({"time.duration": 0.03, "time.log_interval": 0.001})
        r = simulate(sc, log_weights=True)
        assert np.array_equal(np.load(tmp_path / f"{name}.npy"), np.concatenate([r.signals.ravel(), r.weights]))


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_chunked_run_with_progress_is_bit_identical(mode):
    from fsnn_toolbox.sim import load_scenario

    ov = {"time.duration": 2.0}
    if mode == "sampled":
        ov.update({"time.mode": "sampled", "time.sample_period": 1e-3})
    sc = load_scenario("paper_n2").with_overrides(ov)
    whole = simulate(sc, log_weights=True)
    seen = []
    parts = simulate(sc, log_weights=True, progress=seen.append, chunk_steps=3000)
    assert np.array_equal(whole.signals, parts.signals)
    assert np.array_equal(whole.weights_history, parts.weights_history)
    assert whole.summary == parts.summary
    assert len(seen) == 7 and seen[-1] == 1.0
