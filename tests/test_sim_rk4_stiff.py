"""Explicit RK4 on a stiff loop: sub-stepped from the loop's fastest eigenvalue, or refused
naming a stable step; checked against an independent LSODA run (python-control)."""

from __future__ import annotations

import numpy as np
import pytest

from fsnn_toolbox.cli import main
from fsnn_toolbox.errors import ConfigError
from fsnn_toolbox.sim import load_scenario, simulate
from fsnn_toolbox.sim.simulator import RK4_STABILITY_RADIUS, pack_scenario, rk4_eigenvalue

# the stiff loop: the paper's gains and 17-neuron FSNN, 10 tanh(v / 0.05) friction,
# h = 1e-4 s: h (Fc / v_t + K_v) / J is about 6.4, beyond RK4's real-axis limit 2.785
STIFF = {"friction": {"model": "tanh", "fc": 10.0, "vt": 0.05}, "time.duration": 10.0}


@pytest.fixture(scope="module")
def stiff():
    base = load_scenario("paper_n2").with_overrides(STIFF)
    return base, simulate(base), simulate(base.with_overrides({"time.mode": "rk4"}))


@pytest.mark.slow
def test_rk4_on_the_stiff_loop_substeps_and_matches_continuous_and_lsoda(stiff):
    ct = pytest.importorskip("control")
    from fsnn_toolbox.sim.pcontrol import closed_loop_nlsys, initial_state

    base, cont, rk = stiff
    assert "7 sub-step(s)" in rk.scheme and "|lambda| = 6.386e+04" in rk.scheme
    assert np.max(np.abs(rk["q"] - cont["q"])) < 1e-4  # the done-means
    sc = base.with_overrides({"time.mode": "rk4"})
    resp = ct.input_output_response(closed_loop_nlsys(sc), rk.t, 0.0, initial_state(sc),
                                    solve_ivp_method="LSODA", solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})
    assert np.max(np.abs(resp.outputs[0] - rk["q"])) < 1e-8  # measured 4.8e-11 rad
    assert np.max(np.abs(resp.outputs[0] - cont["q"])) < 1e-4  # measured 5.1e-5 rad


def test_the_eigenvalue_bound_covers_python_controls_linearisation(stiff):
    ct = pytest.importorskip("control")
    from fsnn_toolbox.sim.pcontrol import closed_loop_nlsys, initial_state

    base = stiff[0].with_overrides({"time.mode": "rk4"})
    pk = pack_scenario(base)
    k = base.controller.kv + base.plant.inertia * base.controller.lam
    bound, text = rk4_eigenvalue(base, k, pk.learning.adaptation_gain * pk.basis.sup_phi_norm_sq)
    # at rest on the steepest point of tanh (v = 0), the loop's Jacobian by python-control
    x0 = np.array(initial_state(base), dtype=float)
    lin = ct.linearize(closed_loop_nlsys(base), x0, [0.0])
    fastest = np.max(np.abs(np.linalg.eigvals(lin.A)))
    assert fastest <= bound * 1.001 and fastest >= 0.9 * bound
    assert "max|F'| = 200" in text


def test_an_unstable_rk4_step_is_refused_naming_a_stable_one(stiff, tmp_path, capsys):
    base = stiff[0]
    with pytest.raises(ConfigError, match=r"h \|lambda\| / substeps = 6.39 > 2.6.*step <= 2e-05 s"):
        simulate(base.with_overrides({"time.mode": "rk4", "time.substeps": 1}))
    # the named step is stable and accurate
    short = base.with_overrides({"time.duration": 2.0})
    ok = simulate(short.with_overrides({"time.mode": "rk4", "time.step": 2e-5, "time.substeps": 1}))
    assert np.max(np.abs(ok["q"] - simulate(short)["q"])) < 1e-4
    # the CLI: exit 2, one line naming the key and a stable step, nothing written
    text = (f"name = 'stiff'\n[plant]\ninertia = {base.plant.inertia}\n"
            "[friction]\nmodel = 'tanh'\nfc = 10.0\nvt = 0.05\n[reference]\nkind = 'sine'\n"
            "amplitude = 0.5\nfrequency = 1.0\n[controller]\nkind = 'pd'\nkv = 2.0\nlam = 15.0\n"
            "[time]\nduration = 1.0\nstep = 1e-4\nmode = 'rk4'\nsubsteps = 1\n")
    p = tmp_path / "stiff.toml"
    p.write_text(text)
    out = tmp_path / "out"
    assert main(["simulate", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "time.mode = 'rk4' is unstable" in err and "step <=" in err and not out.exists()


def test_a_gentle_loop_keeps_one_substep_and_a_given_stable_substep_count_is_used():
    sc = load_scenario("paper_n2").with_overrides({"friction": {"model": "tanh", "fc": 1.0, "vt": 1.0},
                                                   "time.duration": 1.0, "time.mode": "rk4"})
    assert "in 1 sub-step(s)" in simulate(sc).scheme
    lam, _ = rk4_eigenvalue(sc, 2.0 + sc.plant.inertia * 15.0, 50.0)
    assert sc.time.step * lam < RK4_STABILITY_RADIUS
    assert "in 3 sub-step(s)" in simulate(sc.with_overrides({"time.substeps": 3})).scheme


def test_continuous_mode_refuses_plant_substeps_too_coarse_for_the_friction_slope(stiff):
    base, cont, _ = stiff
    assert "(32 sub-step(s))" in cont.scheme  # automatic: h_sub (k + max|F'|) / J <= 0.2
    for n in (1, 2):  # measured: 6.9e-3 and 6.0e-4 rad off when allowed to run
        with pytest.raises(ConfigError, match=r"time.substeps >= 3"):
            simulate(base.with_overrides({"time.substeps": n}))
    three = simulate(base.with_overrides({"time.substeps": 3}))
    assert np.max(np.abs(three["q"] - cont["q"])) < 1e-6  # measured 6.0e-8 rad
