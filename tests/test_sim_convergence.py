"""The weights' convergence criterion: analytic cases, independence of the run length,
and the cases where it must say "not converged"."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fsnn_toolbox.cli import main
from fsnn_toolbox.errors import ConfigError, ParameterError
from fsnn_toolbox.sim import Signal, load_scenario, simulate
from fsnn_toolbox.sim.convergence import ConvergenceCriterion, reference_period, weights_convergence

P = 2 * math.pi


def _drift(t_end, dt=0.05):
    """W(t) = t v: relative change per period P / t, so settled exactly from t = P / tol."""
    t = np.arange(0.0, t_end + 1e-9, dt)
    W = np.outer(t, [3.0, -4.0])
    e = 0.01 * np.sin(t)  # constant amplitude: the error test holds everywhere
    return t, W, e


def test_linear_drift_settles_at_the_analytic_time_whatever_the_run_length():
    crit = ConvergenceCriterion(P, weights_tol=0.05, error_tol=0.05, min_periods=3)
    t_s = P / 0.05  # 125.66 s
    for t_end in (200.0, 400.0):
        t, W, e = _drift(t_end)
        c = weights_convergence(t, W, t, e, crit)
        assert c.converged and c.settle_time_s == pytest.approx(t_s, abs=0.05)
    # too short to show 3 settled periods (t_s + 3 P = 144.5 s): says no, never its own end
    t, W, e = _drift(140.0)
    c = weights_convergence(t, W, t, e, crit)
    assert not c.converged and c.settle_time_s is None and "3 needed" in c.reason
    t, W, e = _drift(100.0)
    c = weights_convergence(t, W, t, e, crit)
    assert not c.converged and "W still changes" in c.reason
    assert c.weights_change_last == pytest.approx(P / 100.0, rel=1e-3)


def test_exponential_weights_settle_where_the_relative_change_crosses_the_tolerance():
    tau = 20.0
    t = np.arange(0.0, 300.0, 0.02)
    W = np.outer(1 - np.exp(-t / tau), [1.0, 2.0, -0.5])
    e = 0.02 * np.sin(t)
    crit = ConvergenceCriterion(P, weights_tol=0.01)
    c = weights_convergence(t, W, t, e, crit)
    from scipy.optimize import brentq

    rel = lambda s: (np.exp(-(s - P) / tau) - np.exp(-s / tau)) / (1 - np.exp(-s / tau)) - 0.01  # noqa: E731
    assert c.converged and c.settle_time_s == pytest.approx(brentq(rel, P + 1e-6, 299.0), abs=0.03)


def test_an_error_that_keeps_falling_is_not_converged():
    t = np.arange(0.0, 200.0, 0.01)
    W = np.ones((t.size, 3))  # weights perfectly still
    crit = ConvergenceCriterion(P)
    falling = 0.1 * np.exp(-0.1 / P * t) * np.sin(3 * t)  # ~10 % per period, forever
    c = weights_convergence(t, W, t, falling, crit)
    assert not c.converged and "error still falls" in c.reason
    assert c.error_change_last == pytest.approx(1 - math.exp(-0.1), rel=0.02)
    flat = 0.1 * np.exp(-0.01 / P * t) * np.sin(3 * t)  # ~1 % per period: settled
    c = weights_convergence(t, W, t, flat, crit)
    assert c.converged and c.settle_time_s == pytest.approx(2 * P, abs=0.02)


def test_zero_weights_short_runs_and_stopped_runs_are_not_converged():
    t = np.arange(0.0, 60.0, 0.01)
    crit = ConvergenceCriterion(P)
    c = weights_convergence(t, np.zeros((t.size, 2)), t, np.zeros(t.size), crit)
    assert not c.converged and "nothing learned" in c.reason
    c = weights_convergence(t[:300], np.ones((300, 2)), t[:300], np.zeros(300), crit)
    assert not c.converged and "shorter than one reference period" in c.reason
    c = weights_convergence(t, np.ones((t.size, 2)), t, np.zeros(t.size), crit, status_ok=False)
    assert not c.converged and "stopped" in c.reason


def _fast_periodic(t):
    """Weights that repeat every P but move quickly within it (continuous, as W integrates a
    bounded rate), like the weights of a stick-slip loop."""
    return np.column_stack([2 + np.sin(t) + 0.8 * np.tanh(20 * np.sin(3 * t)), 1 + np.cos(2 * t)])


def test_a_test_grid_that_does_not_divide_the_period_does_not_read_a_change():
    t = np.arange(0.0, 10 * P, 0.01)
    W, e = _fast_periodic(t), 0.01 * np.sin(t)
    crit = ConvergenceCriterion(P)
    # tested every 31 samples (0.31 s: P / 20.27), W(t - P) from all samples: settled from 2P
    c = weights_convergence(t, W, t, e, crit, test_every=31)
    assert c.converged and c.settle_time_s == pytest.approx(2 * P, abs=0.31)
    assert c.weights_change_last < 0.01
    # the old artefact: W(t - P) interpolated across the 0.31 s grid blends two phases of
    # the period and reads a change of W that is not there
    coarse = weights_convergence(t[::31], W[::31], t, e, crit)
    assert not coarse.converged
    # a drift on top of the same periodic motion still says no
    drift = weights_convergence(t, W + np.outer(t, [0.05, 0.0]), t, e, crit, test_every=31)
    assert not drift.converged and "W still changes" in drift.reason
    with pytest.raises(ValueError, match="test_every"):
        weights_convergence(t, W, t, e, crit, test_every=0)


def test_reference_periods():
    assert reference_period(Signal.sine(0.5, 2.0))[0] == pytest.approx(math.pi)
    p, how = reference_period(Signal.multisine([1, 1], [2.0, 3.0]))
    assert p == pytest.approx(2 * math.pi) and "common period" in how
    p, how = reference_period(Signal.multisine([1, 1], [1.0, math.sqrt(2)]))
    assert p == pytest.approx(2 * math.pi) and "no common period" in how
    p, how = reference_period(Signal.from_dict({"kind": "ramp", "rate": 1.0}), fallback=5.0)
    assert p == 5.0 and "no periodic reference" in how
    with pytest.raises(ParameterError, match="weights_tol"):
        ConvergenceCriterion(P, weights_tol=0.0)


@pytest.fixture(scope="module")
def paper_n5_runs():
    base = load_scenario("paper_n5")
    return {d: simulate(base.with_overrides({"time.duration": d})) for d in (40.0, 120.0, 160.0)}


def test_paper_settle_time_does_not_depend_on_the_run_length(paper_n5_runs):
    r40, r120, r160 = paper_n5_runs[40.0], paper_n5_runs[120.0], paper_n5_runs[160.0]
    assert r40.summary["weights_converged"] is False and r40.summary["weights_settle_time_s"] is None
    assert "W still changes" in r40.extra["convergence"]["reason"]
    assert r120.summary["weights_converged"] and r160.summary["weights_converged"]
    assert r120.summary["weights_settle_time_s"] == r160.summary["weights_settle_time_s"]
    # the old artefact: "settled" about 2 s before the end of whatever run
    assert r120.summary["weights_settle_time_s"] < 120.0 - 3 * P


def test_the_history_and_the_chunks_do_not_change_the_verdict(paper_n5_runs):
    sc = load_scenario("paper_n5").with_overrides({"time.duration": 120.0})
    ref = paper_n5_runs[120.0].summary
    full = simulate(sc, log_weights=True)
    chunked = simulate(sc, progress=lambda f: None, chunk_steps=100_000)
    for r in (full, chunked):
        assert r.summary["weights_settle_time_s"] == ref["weights_settle_time_s"]
    assert full.weights_history.shape[0] == full.signals.shape[0]


def test_runs_without_weights_say_none_and_frozen_weights_never_converge():
    pd = simulate(load_scenario("paper_pd").with_overrides({"time.duration": 10.0}))
    assert pd.summary["weights_converged"] is None and pd.summary["weights_settle_time_s"] is None
    frozen = simulate(load_scenario("paper_n2").with_overrides(
        {"time.duration": 60.0, "law": {"adaptation_gain": 0.0}}))
    assert frozen.summary["weights_converged"] is False  # W = 0: nothing learned


def test_a_blown_up_run_is_not_converged():
    sc = load_scenario("paper_sampled_10ms").with_overrides({"friction": {"model": "none"}})
    res = simulate(sc, raise_on_failure=False)
    assert res.status != "ok"
    assert res.summary["weights_converged"] is False and res.summary["weights_settle_time_s"] is None


def test_the_tolerances_come_from_the_scenario_and_are_validated():
    base = load_scenario("paper_n2").with_overrides({"time.duration": 40.0})
    loose = simulate(base.with_overrides({"metrics.weights_tol": 0.5, "metrics.error_tol": 0.5}))
    assert loose.summary["weights_converged"] and loose.summary["weights_settle_time_s"] < 30.0
    assert loose.extra["convergence"]["criterion"]["weights_tol"] == 0.5
    with pytest.raises(ConfigError, match="metrics.weights_tol"):
        base.with_overrides({"metrics.weights_tol": -1.0})
    with pytest.raises(ConfigError, match="metrics.foo"):
        base.with_overrides({"metrics.foo": 1.0})


def test_cli_simulate_json_carries_the_verdict(capsys):
    assert main(["simulate", "paper_n2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["metrics"]["weights_converged"] is False and d["metrics"]["weights_settle_time_s"] is None
    assert "W still changes" in d["convergence"]["reason"]
    assert "F = eta / T_learn" in d["learning"]["mapping"]
    assert main(["simulate", "paper_n2"]) == 0
    out = capsys.readouterr().out
    assert "learning-rate mapping: F = eta / T_learn" in out and "weights: not converged" in out


@pytest.mark.slow
def test_the_brake_wheel_loop_converges_by_the_criterion_and_a_short_run_says_no():
    """The shipped brake-wheel scenario (stick-slip, multisine of common period 62.83 s): the
    regressor's weights move within each period but repeat; settled from about 2 periods,
    and the same loop cut at 4 periods cannot show 3 settled periods after that."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "reports" / "scenarios" / "brake_wheel_fsnn.toml"
    sc = load_scenario(str(path)).with_overrides(
        {"controller.kind": "regressor", "controller.inputs": [], "time.step": 1e-3})
    long = simulate(sc)
    c = long.extra["convergence"]
    assert c["criterion"]["period"] == pytest.approx(20 * math.pi)
    assert long.summary["weights_converged"] and 2 * 20 * math.pi <= c["settle_time_s"] < 150.0
    assert c["weights_change_last"] < 0.02
    short = simulate(sc.with_overrides({"time.duration": 250.0}))
    assert short.summary["weights_converged"] is False
    assert "3 needed" in short.extra["convergence"]["reason"]
