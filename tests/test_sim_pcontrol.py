"""python-control interop: the nlsys blocks agree with the fast simulator."""

from __future__ import annotations

import numpy as np
import pytest

from fsnn_toolbox.sim import (
    Controller,
    Plant,
    Scenario,
    Signal,
    TanhCoulomb,
    TimeBase,
    WeightLaw,
    simulate,
)
from fsnn_toolbox.sim.pcontrol import closed_loop_nlsys, controller_nlsys, initial_state, plant_nlsys

ct = pytest.importorskip("control")


def _scenario(kind="pd_fsnn", **law):
    return Scenario(
        plant=Plant(0.003164, 0.001, TanhCoulomb(3.0, 0.1)), reference=Signal.sine(0.5, 1.0),
        controller=Controller(kind, 2.0, 15.0, inputs=("q_d", "q_d_dot") if kind == "pd_fsnn" else (),
                              n_harmonics=2),
        law=WeightLaw(learning_rate_fraction=0.25, **law) if kind == "pd_fsnn" else WeightLaw(),
        time=TimeBase(10.0, 1e-4, mode="rk4", log_interval=0.01), name="pc")


@pytest.mark.parametrize("law", [{}, {"sigma": 0.05}], ids=["eq28", "sigma-mod"])
@pytest.mark.slow
def test_input_output_response_agrees_with_the_fast_simulator(law):
    sc = _scenario(**law)
    fast = simulate(sc)
    sys_ = closed_loop_nlsys(sc)
    resp = ct.input_output_response(sys_, fast.t, 0.0, initial_state(sc), solve_ivp_method="LSODA",
                                    solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})
    assert np.max(np.abs(resp.outputs[0] - fast["q"])) < 1e-6
    assert np.max(np.abs(resp.states[2:, -1] - fast.weights)) < 1e-5
    assert np.max(np.abs(resp.outputs[2] - fast["tau"])) < 1e-3


def test_blocks_have_named_signals_and_interconnect_with_user_blocks():
    sc = _scenario()
    plant = plant_nlsys(sc)
    ctrl = controller_nlsys(sc)
    assert plant.input_labels == ["tau", "d"] and plant.output_labels == ["q", "q_dot"]
    assert ctrl.input_labels == ["q", "q_dot"] and ctrl.output_labels == ["tau"]
    assert ctrl.nstates == 17
    # a user's block: a constant disturbance source
    dist = ct.nlsys(None, lambda t, x, u, p: np.array([0.5]), inputs=0, outputs=["d"], name="dist")
    sys_ = ct.interconnect([plant, ctrl, dist], outlist=["plant.q"], outputs=["q"])
    resp = ct.input_output_response(sys_, np.linspace(0, 0.5, 51), 0.0, np.zeros(2 + 17))
    assert np.all(np.isfinite(resp.outputs))


def test_pd_controller_block_has_no_states():
    sc = _scenario("pd")
    assert controller_nlsys(sc).nstates == 0


def test_discrete_blocks_equal_the_sampled_simulator_bit_for_bit():
    from fsnn_toolbox.sim import Coulomb

    sc = _scenario().with_overrides({"time.duration": 0.05, "time.mode": "sampled",
                                     "time.sample_period": 1e-4, "time.log_interval": 1e-4})
    sc = Scenario(plant=Plant(0.003164, 0.001, Coulomb(10.0)), reference=sc.reference,
                  controller=sc.controller, law=sc.law, time=sc.time)
    fast = simulate(sc)
    resp = ct.input_output_response(closed_loop_nlsys(sc, dt=1e-4), fast.t, 0.0, initial_state(sc))
    assert np.array_equal(resp.outputs[0], fast["q"])
    assert np.array_equal(resp.states[2:, -1], fast.weights)
