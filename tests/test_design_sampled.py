"""Sampled adaptation: the largest stable F at period T, and a simulation either side of it."""

from __future__ import annotations

import numpy as np
import pytest

from fsnn_toolbox.design import (
    sampled_adaptation_bound,
    sampled_loop_matrix,
    sampled_spectral_radius,
)
from fsnn_toolbox.errors import ParameterError

J, KV, LAM = 0.003164, 2.0, 15.0


def test_paper_sampling_is_unstable_for_every_gain():
    sb = sampled_adaptation_bound(5.0, inertia=J, kv=KV, lam=LAM, sample_time=0.01)
    assert not sb.pd_stable
    assert sb.pd_condition == pytest.approx((KV + J * LAM) * 0.01 / J)
    assert sb.pd_condition > 2
    assert sb.adaptation_gain_max == 0.0


def test_pd_part_matches_the_2x2_recursion_by_hand():
    # B = 0: x_{k+1} = [[1, T], [0, 1]] x + [T^2/2, T] (-v/J), v = K_v lam e + (K_v + J lam) e'
    T = 1e-3
    A = sampled_loop_matrix(0.0, inertia=J, kv=KV, lam=LAM, sample_time=T, phi_norm_sq=5.0)
    g = np.array([[T * T / 2], [T]]) / J
    K = np.array([[KV * LAM, KV + J * LAM]])
    assert A[:2, :2] == pytest.approx(np.array([[1, T], [0, 1]]) - g @ K)
    assert A[2, 2] == 1.0


def test_bound_is_the_stability_edge():
    sb = sampled_adaptation_bound(5.0, inertia=J, kv=KV, lam=LAM, sample_time=1e-3)
    assert sb.pd_stable
    f = sb.adaptation_gain_max
    assert sb.spectral_radius(0.999 * f) < 1 < sb.spectral_radius(1.001 * f)
    assert sb.learning_rate_max == pytest.approx(f * 1e-3)
    assert sb.delta_rule_bound == pytest.approx(2 / 5)
    # small lam T: the complex pair leaves the unit circle when det = 1 - c + eta P T / J = 1
    # with c = (K_v + B) T / J, i.e. eta_max ~ (K_v + B) / ||phi||^2
    assert sb.learning_rate_max == pytest.approx(KV / 5, rel=0.01)


def test_takes_a_basis():
    from fsnn_toolbox.model import FourierBasis

    basis = FourierBasis((2, 2), ((-1, 1), (-1, 1)), (3.0, 3.0))
    sb = sampled_adaptation_bound(basis, inertia=J, kv=KV, lam=LAM, sample_time=1e-3)
    assert sb.phi_norm_sq == basis.sup_phi_norm_sq == 5.0


def test_spectral_radius_grows_past_the_bound():
    kw = dict(inertia=0.01, kv=0.5, lam=10.0, sample_time=2e-3, phi_norm_sq=3.0, damping=0.05)
    sb = sampled_adaptation_bound(3.0, inertia=0.01, kv=0.5, lam=10.0, sample_time=2e-3,
                                  damping=0.05)
    grid = np.linspace(0.05, 0.99, 12) * sb.adaptation_gain_max
    assert all(sampled_spectral_radius(f, **kw) < 1 for f in grid)
    assert sampled_spectral_radius(1.2 * sb.adaptation_gain_max, **kw) > 1


def test_bad_input():
    with pytest.raises(ParameterError, match="sample_time"):
        sampled_adaptation_bound(5.0, inertia=J, kv=KV, lam=LAM, sample_time=0)
    with pytest.raises(ParameterError, match="basis_or_phi_norm_sq"):
        sampled_adaptation_bound(-1.0, inertia=J, kv=KV, lam=LAM, sample_time=1e-3)


def _run(fraction: float, sb, ctrl):
    from fsnn_toolbox.sim import Plant, Scenario, Signal, TimeBase, WeightLaw, simulate

    T = sb.sample_time
    sc = Scenario(
        plant=Plant(inertia=J), reference=Signal(), controller=ctrl,
        law=WeightLaw(adaptation_gain=fraction * sb.adaptation_gain_max),
        time=TimeBase(duration=4.0, step=T / 10, mode="sampled", sample_period=T,
                      log_interval=T),
        # a constant load torque for the network to learn (what it learns of a friction level)
        disturbance=Signal.from_dict({"kind": "ramp", "rate": 0.0, "offset": 1.0}, "disturbance"),
        initial={"q": 0.05, "q_dot": 0.0, "z": 0.0}, name=f"sampled_{fraction}")
    return simulate(sc, raise_on_failure=False)


@pytest.mark.parametrize("fraction,diverges", [(0.97, False), (1.03, True)])
@pytest.mark.slow
def test_simulation_diverges_just_above_and_not_just_below(fraction, diverges):
    """The simulator's sampled PD + FSNN loop at T = 1 ms, with the network's input held
    (q_d' = 0, so phi is constant and the linearisation is exact up to the plant)."""
    from fsnn_toolbox.sim import Controller

    ctrl = Controller(kind="pd_fsnn", kv=KV, lam=LAM, inputs=("q_d_dot",), n_harmonics=2,
                      domains=((-1.0, 1.0),))
    basis = ctrl.build_basis(((0, 0), (0, 0), (0, 0)))
    sb = sampled_adaptation_bound(basis, inertia=J, kv=KV, lam=LAM, sample_time=1e-3)
    res = _run(fraction, sb, ctrl)
    r = np.abs(res["r"])
    if diverges:
        assert res.status != "ok" or r[-100:].max() > 10 * r[:100].max()
    else:
        assert res.status == "ok"
        assert r[-100:].max() < 1e-6 * r[:100].max()
