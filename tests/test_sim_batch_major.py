"""The batch-major kernel (fsnn_toolbox.sim._batch) against the per-run kernel: bit for bit.

Every shipped scenario family that ``simulate_batch`` takes, and random sweeps (gains,
friction models and levels, inertia, initial state, references that differ between runs,
disturbances, every weight law, state-dependent FSNN inputs, the sampled controller, runs
that blow up) give the same metrics, status, stop times and final weights through
``batch_major=True`` (the default) and ``batch_major=False`` (every run through
``closed_loop_batch``).  Runs are short (the kernels are the same at every length).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.sim import _batch as BM
from fsnn_toolbox.sim import load_scenario, simulate, simulate_batch
from fsnn_toolbox.sim.simulator import pack_scenario

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted(p for p in (ROOT / "fsnn_toolbox" / "sim" / "scenarios").glob("*.toml")) + sorted(
    (ROOT / "reports" / "scenarios").glob("*.toml"))


def _same(a, b) -> None:
    assert a.status == b.status
    np.testing.assert_array_equal(a.stopped_at, b.stopped_at)
    assert a.weights.shape == b.weights.shape
    assert a.weights.tobytes() == b.weights.tobytes(), "final weights differ"
    for k in b.metrics:
        assert np.asarray(a.metrics[k]).tobytes() == np.asarray(b.metrics[k]).tobytes(), k


def _both(runs):
    return simulate_batch(runs, threads=1), simulate_batch(runs, threads=1, batch_major=False)


def _ok_rule(sc) -> bool:
    pk = pack_scenario(sc)
    return pk.w0.size > 0 and BM.batch_major_ok(int(pk.tb[1]), pk.ckind, pk.cp, pk.fkind, pk.gains)


def _short(sc, duration=1.5, step=None):
    over = {"time.duration": duration}
    if step is not None:
        over["time.step"] = step
    return sc.with_overrides(over)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
@pytest.mark.slow
def test_shipped_family_bit_identical(path):
    sc = load_scenario(path)
    if sc.plant.model is not None:
        # a fitted-model plant: the documented rule sends it to the per-run kernel (and
        # simulate_batch runs it with simulate)
        assert not _ok_rule(sc)
        return
    base = _short(sc, min(1.5, sc.time.duration))
    runs = [base.with_overrides({"initial.q_dot": v}) for v in (0.0, 0.05, -0.2)]
    if sc.controller.kind in ("pd_fsnn", "pd", "inverse_dynamics"):
        runs += [base.with_overrides({"controller.kv": base.controller.kv * f}) for f in (0.7, 1.3)]
    a, b = _both(runs)
    _same(a, b)


def test_rule_takes_the_fsnn_families_and_only_them():
    assert _ok_rule(load_scenario("paper_n2"))
    assert _ok_rule(load_scenario("paper_n5"))
    assert _ok_rule(load_scenario("paper_sampled_10ms"))
    assert not _ok_rule(load_scenario("paper_pd"))
    assert not _ok_rule(load_scenario("paper_exact"))
    assert not _ok_rule(load_scenario("hunting_lugre_pid"))
    rk4 = load_scenario("paper_n2").with_overrides({"friction": {"model": "viscous", "fv": 0.01},
                                                    "time.mode": "rk4"})
    assert not _ok_rule(rk4)
    pk = pack_scenario(load_scenario("paper_n2"))
    gains = pk.gains.copy()
    gains[3] *= 2.0  # per-weight gains: not taken
    assert not BM.batch_major_ok(0, pk.ckind, pk.cp, pk.fkind, gains)


def test_the_batch_major_path_runs_and_shares_phi():
    """The runs it takes do run through it (not silently through the fallback), blocks
    share phi for exogenous inputs and one reference, and not otherwise."""
    base = _short(load_scenario("paper_n2"), 0.5)
    runs = [base.with_overrides({"controller.kv": kv}) for kv in (1.5, 2.0, 2.5)]
    runs.append(base.with_overrides({"reference.phase": 0.3}))  # same basis domains
    packs = [pack_scenario(s) for s in runs]
    rk = np.array([p.rkind for p in packs])
    rp = np.array([p.rp for p in packs])
    blocks, sizes, shared = BM._plan(np.ones(4, bool), rk, rp, True, 2)
    assert sizes.tolist() == [2, 1, 1] and shared.tolist() == [1, 1, 1]
    assert sorted(blocks[0, :2].tolist() + [blocks[1, 0], blocks[2, 0]]) == [0, 1, 2, 3]
    assert blocks[2, 0] == 3  # the run with the other reference has a block of its own
    _, _, shared = BM._plan(np.ones(4, bool), rk, rp, False, 32)
    assert shared.tolist() == [0]
    a, b = _both(runs)
    _same(a, b)


def test_no_fallback_for_the_runs_it_takes(monkeypatch):
    base = _short(load_scenario("paper_n2"), 0.3)
    runs = [base.with_overrides({"controller.kv": kv}) for kv in (1.5, 2.5)]
    ref = simulate_batch(runs, threads=1, batch_major=False)

    def refuse(*args, **kwargs):
        raise AssertionError("the per-run kernel was called")

    monkeypatch.setattr(BM.K, "closed_loop_batch", refuse)
    _same(simulate_batch(runs, threads=1), ref)
    with pytest.raises(AssertionError, match="per-run kernel"):
        simulate_batch(runs, threads=1, batch_major=False)


def _random_runs(rng, base, n):
    runs = []
    for i in range(n):
        fc = float(rng.uniform(2.0, 15.0))
        over = {
            "controller.kv": float(rng.uniform(0.8, 4.0)),
            "controller.lam": float(rng.uniform(5.0, 25.0)),
            "plant.inertia": float(rng.uniform(0.002, 0.005)),
            "plant.damping": float(rng.choice([0.0, 0.01])),
            "initial.q_dot": float(rng.uniform(-0.5, 0.5)),
            "initial.q": float(rng.uniform(-0.05, 0.05)),
            "law.learning_rate_fraction": float(rng.uniform(0.05, 0.9)),
        }
        kind = i % 6
        if kind == 0:
            over |= {"friction.fc": fc, "friction.fs": fc * float(rng.uniform(1.0, 1.5))}
        elif kind == 1:
            over |= {"law.sigma": float(rng.uniform(0.0, 0.5))}
        elif kind == 2:
            over |= {"law.kappa": float(rng.uniform(0.0, 0.5))}
        elif kind == 3:
            over |= {"law.w_max": float(rng.uniform(0.5, 5.0))}
        elif kind == 4:
            over |= {"law.dead_zone": float(rng.uniform(0.001, 0.05))}
        else:
            over |= {"reference.phase": float(rng.uniform(-1.0, 1.0))}
        runs.append(base.with_overrides(over))
    return runs


@pytest.mark.parametrize("seed", [0, 1])
def test_random_sweep_bit_identical(seed):
    rng = np.random.default_rng(seed)
    base = _short(load_scenario("paper_n2"), 1.0, 1e-3)
    runs = _random_runs(rng, base, 40)  # two blocks of 32 lanes and more
    a, b = _both(runs)
    _same(a, b)


@pytest.mark.parametrize("friction", [
    {"model": "viscous", "fv": 0.02},
    {"model": "stribeck", "fc": 8.0, "fs": 12.0, "vs": 0.05},
    {"model": "karnopp", "fc": 8.0, "fs": 10.0, "dv": 0.01},
    {"model": "lugre", "preset": "canudas_de_wit_1995"},
    {"model": "tanh", "fc": 8.0, "vt": 0.05},
], ids=lambda f: f["model"])
def test_friction_models_bit_identical(friction):
    base = _short(load_scenario("paper_n2"), 0.6, 1e-3).with_overrides({"friction": friction})
    # (K_v fixed: the sub-steps of the RK4 and LuGre friction depend on it, and a batch
    # shares its time base)
    runs = [base.with_overrides({"initial.q_dot": v, "initial.q": q})
            for q, v in ((0.0, 0.0), (0.02, 0.3), (-0.01, -0.1))]
    a, b = _both(runs)
    _same(a, b)


def test_state_dependent_inputs_and_disturbance_bit_identical():
    base = _short(load_scenario("paper_n2"), 1.0, 1e-3).with_overrides(
        {"controller.inputs": ["q_dot", "e"], "controller.domains": [[-0.6, 0.6], [-0.05, 0.05]],
         "disturbance.kind": "sine", "disturbance.amplitude": 0.5, "disturbance.frequency": 3.0})
    runs = [base.with_overrides({"controller.kv": kv}) for kv in (1.0, 2.0, 3.0, 4.0)]
    assert not all(int(c) in BM._EXOGENOUS for c in pack_scenario(base).xsel)
    a, b = _both(runs)
    _same(a, b)


def test_sampled_and_blow_up_bit_identical():
    """paper_sampled_10ms is unstable at K_v = 5 (the sampled loop factor > 2): the run
    stops, and its partial result is the per-run kernel's (re-run from W(0))."""
    base = _short(load_scenario("paper_sampled_10ms"), 3.0)
    runs = [base.with_overrides({"controller.kv": kv}) for kv in (0.3, 0.5, 5.0)]
    a, b = _both(runs)
    assert a.status[2] != "ok"
    _same(a, b)


def test_matches_simulate_one_run():
    sc = _short(load_scenario("paper_n2"), 1.0)
    a = simulate_batch([sc, sc.with_overrides({"controller.kv": 3.0})], threads=1)
    one = simulate(sc)
    assert a.weights[0].tobytes() == one.weights.tobytes()
    assert a.metrics["rms_e"][0] == one.summary["rms_e"]


def test_comparison_can_fail():
    """The check above says no when one run differs."""
    base = _short(load_scenario("paper_n2"), 0.3)
    a = simulate_batch([base, base.with_overrides({"controller.kv": 2.5})], threads=1)
    b = simulate_batch([base, base.with_overrides({"controller.kv": 2.5000001})], threads=1,
                       batch_major=False)
    with pytest.raises(AssertionError):
        _same(a, b)


def test_every_accumulator_bit_identical():
    """All accumulators (the sweep's figures and the hunting ones included), not only the
    metrics simulate_batch reports, through the one batch runner."""
    from fsnn_toolbox.sim.batch import run_stacked, stack_runs

    rng = np.random.default_rng(7)
    base = _short(load_scenario("paper_n2"), 1.0, 1e-3).with_overrides(
        {"metrics.last_window": 0.5, "metrics.first_window": 0.3})
    packs = [pack_scenario(s) for s in _random_runs(rng, base, 12)]
    a = run_stacked(stack_runs(packs), threads=1)
    b = run_stacked(stack_runs(packs), threads=1, batch_major=False)
    assert a.acc.tobytes() == b.acc.tobytes()
    assert a.status.tobytes() == b.status.tobytes()
    assert np.array(a.weights).tobytes() == np.array(b.weights).tobytes()


def test_leak_free_update_keeps_the_sign_of_zero():
    """Lanes without leakage (sigma = kappa = 0) take an update without the ``sigma W``
    term; that gives the same bits except where a weight is -0.0, so a run starting from
    -0.0 weights goes the general way.  Here r(0) = 0 exactly (q(0) = q_d(0), q'(0) =
    q_d'(0)), so phi r is -0.0 where phi < 0: the term matters at the first step."""
    base = _short(load_scenario("paper_n2"), 0.2, 1e-3)
    pk = pack_scenario(base)
    amp, om = float(pk.rp[2]), float(pk.rp[3])
    assert pk.rp[0] == 0.0 and pk.rp[4] == 0.0  # q_d = A sin(om t): q_d(0) = 0, q_d'(0) = A om
    nw = pk.w0.size
    start = base.with_overrides({"initial.q": 0.0, "initial.q_dot": 0.0 + amp * om * 1.0})
    neg0 = start.with_overrides({"controller.initial_weights": [-0.0] * nw})
    runs = [start, neg0, neg0.with_overrides({"controller.kv": 2.5}), start.with_overrides({"law.sigma": 0.1})]
    a, b = _both(runs)
    _same(a, b)
    # the leak-free update against the general one on the same blocks (no leakage, so
    # the leak-free path runs): same bits
    from fsnn_toolbox.sim.batch import run_stacked, stack_runs

    packs = [pack_scenario(base.with_overrides({"controller.kv": kv})) for kv in (1.0, 2.0, 3.0)]
    fast = run_stacked(stack_runs(packs), threads=1)
    BM.LEAK_FREE = False
    try:
        slow = run_stacked(stack_runs(packs), threads=1)
    finally:
        BM.LEAK_FREE = True
    assert fast.acc.tobytes() == slow.acc.tobytes()
    assert np.array(fast.weights).tobytes() == np.array(slow.weights).tobytes()
    # the two updates do differ on such a weight: the guard is needed
    p, r, h, w = -0.5, 0.0, 1e-3, -0.0
    general = w + h * (p * r - 0.0 * w)
    leak_free = w + h * (p * r)
    assert np.float64(general).tobytes() != np.float64(leak_free).tobytes()


def test_vectorised_rule_is_the_per_run_rule():
    """run_batch's mask over stacked runs (_ok_mask) is batch_major_ok run by run, and says
    no where the rule does (per-weight gains, integral action, RK4)."""
    from fsnn_toolbox.sim.batch import stack_runs

    rng = np.random.default_rng(3)
    base = _short(load_scenario("paper_n2"), 0.2, 1e-3)
    packs = [pack_scenario(s) for s in _random_runs(rng, base, 12)]
    st = stack_runs(packs)
    gains = st.gains.copy()
    gains[3, 5] *= 1.5  # one weight with its own gain: not one gain for all
    cp = st.cp.copy()
    ckind = st.ckind.copy()
    ckind[4] = 8  # the cascade + FSNN: taken without integral action ...
    ckind[5] = 8
    if cp.shape[1] <= 6:
        cp = np.hstack([cp, np.zeros((cp.shape[0], 7 - cp.shape[1]))])
    cp[5, 6] = 0.3  # ... not with it
    for mode in (0, 1, 2):
        mask = BM._ok_mask(mode, ckind, cp, st.fkind, gains)
        rule = [BM.batch_major_ok(mode, int(ckind[i]), cp[i], int(st.fkind[i]), gains[i]) for i in range(len(packs))]
        assert mask.tolist() == rule
    assert mask[0] and not mask[3] and mask[4] and not mask[5]
    assert not BM._ok_mask(1, ckind, cp, st.fkind, gains).any()


def test_blocking_does_not_change_the_bits():
    """Blocks of any length give the same bits (run_stacked picks the length from the run
    and thread counts: _block_lanes)."""
    from fsnn_toolbox.sim import layout as L
    from fsnn_toolbox.sim.batch import _block_lanes, run_stacked, stack_runs

    assert _block_lanes(64, 101, 1) == 64 and _block_lanes(64, 101, 2) == 32
    assert _block_lanes(1000, 101, 2) == 128 and _block_lanes(1000, 10_000, 2) == 32
    assert _block_lanes(3, 17, 2) == 2
    rng = np.random.default_rng(11)
    base = _short(load_scenario("paper_n2"), 0.4, 1e-3)
    packs = [pack_scenario(s) for s in _random_runs(rng, base, 40)]
    one = run_stacked(stack_runs(packs), threads=1)  # one block of 40
    two = run_stacked(stack_runs(packs), threads=2)  # blocks of 20
    st = stack_runs(packs)
    w = st.w0.copy()
    acc = np.zeros((len(packs), L.N_ACC))
    status = np.zeros((len(packs), 2))
    BM.run_batch(st.pp, st.fkind, st.fp, st.rkind, st.rp, st.dkind, st.dp, st.ckind, st.cp, st.lawp,
                 st.gains, st.xsel, *st.basis, st.tb, st.tf, st.fx, st.x0, w, acc, status, lanes=7)
    for other_acc, other_w in ((two.acc, np.array(two.weights)), (acc, w)):
        assert one.acc.tobytes() == other_acc.tobytes()
        assert np.array(one.weights).tobytes() == other_w.tobytes()
