"""Issue 25 part 4: each convergence test's own settle time, and which one decided."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fsnn_toolbox.sim.convergence import ConvergenceCriterion, weights_convergence

P = 2 * math.pi
TAU = 20.0


def _weights_settle(tol: float) -> float:
    """Analytic: W = (1 - exp(-t / tau)) w, relative change per period crosses tol."""
    from scipy.optimize import brentq

    def rel(s: float) -> float:
        return (math.exp(-(s - P) / TAU) - math.exp(-s / TAU)) / (1 - math.exp(-s / TAU)) - tol

    return brentq(rel, P + 1e-6, 1e4)


def _run(t_flat: float):
    t = np.arange(0.0, 400.0, 0.02)
    W = np.outer(1 - np.exp(-t / TAU), [1.0, 2.0, -0.5])
    # the error falls by ~10 % per period until t_flat, then stays
    amp = 0.1 * np.exp(-0.1 / P * np.minimum(t, t_flat))
    return t, W, amp * np.sin(3 * t)


def test_the_error_decides_when_it_settles_after_the_weights():
    t, W, e = _run(200.0)
    c = weights_convergence(t, W, t, e, ConvergenceCriterion(P))
    tw = _weights_settle(0.05)  # 64.3 s
    assert c.converged and c.decided_by == "error"
    assert c.weights_settle_time_s == pytest.approx(tw, abs=0.03)
    assert 200.0 < c.error_settle_time_s <= 200.0 + 2 * P + 0.03
    assert c.settle_time_s == c.error_settle_time_s
    assert "decided by the error test" in c.reason


def test_the_weights_decide_when_the_error_is_flat():
    t, W, e = _run(0.0)
    c = weights_convergence(t, W, t, e, ConvergenceCriterion(P, weights_tol=0.01))
    assert c.converged and c.decided_by == "weights"
    assert c.error_settle_time_s == pytest.approx(2 * P, abs=0.03)
    assert c.settle_time_s == c.weights_settle_time_s == pytest.approx(_weights_settle(0.01), abs=0.03)


def test_not_converged_still_reports_the_test_that_settled():
    t, W, e = _run(1e9)  # the error falls to the end
    c = weights_convergence(t, W, t, e, ConvergenceCriterion(P))
    assert not c.converged and c.settle_time_s is None and c.decided_by == "error"
    assert c.error_settle_time_s is None
    assert c.weights_settle_time_s == pytest.approx(_weights_settle(0.05), abs=0.03)


def test_the_summary_and_the_printed_line_keep_them_apart(capsys):
    from fsnn_toolbox.sim import load_scenario, simulate
    from fsnn_toolbox.sim.timeresp import simulation_summary

    res = simulate(load_scenario("paper_n2").with_overrides({"time.duration": 20.0}))
    s = res.summary
    for k in ("weights_settle_time_s", "error_settle_time_s", "settle_time_s", "convergence_decided_by"):
        assert k in s
    text = simulation_summary(res)
    assert "the weights alone settle at" in text and "the error at" in text


def test_hunting_transient_does_not_grow_with_the_run():
    from fsnn_toolbox.sim import load_scenario, simulate
    from fsnn_toolbox.sim.hunting import characterise_hunting

    sc = load_scenario("hunting_lugre_pid")
    out = []
    for d in (200.0, 400.0):
        res = simulate(sc.with_overrides({"time.duration": d}))
        hr = characterise_hunting(res.t, res["q"], res["q_dot"])
        assert hr.hunting and hr.converged
        out.append(hr)
    assert out[0].transient_s == out[1].transient_s  # the same onset of the same loop
    assert out[1].window_start_s > out[0].window_start_s  # the statistics window is the later half
    assert out[0].transient_s < 100.0


def test_a_degenerate_cycle_is_not_hunting():
    from fsnn_toolbox.sim.hunting import characterise_hunting

    # a velocity flickering about the threshold with the position constant
    t = np.arange(0.0, 60.0, 0.01)
    v = np.where((np.arange(t.size) // 50) % 2 == 0, 0.0, 0.02)
    v[0:10] = 1.0  # a scale for the threshold
    q = np.full(t.size, 1.0)
    hr = characterise_hunting(t, q, v)
    assert not hr.hunting and "degenerate" in hr.reason


def test_paper_runs_the_error_decides_and_the_weights_settle_earlier():
    """The issue's figures: the paper's N = 2 / N = 5 runs converge at 81.93 / 96.81 s, set by
    the error test; the weights alone settle at 67.67 / 46.59 s (the issue measured 67.6 /
    46.5 s independently), whatever the run's length."""
    from fsnn_toolbox.sim import load_scenario, simulate

    for name, ts, tw in (("paper_n2", 81.93, 67.67), ("paper_n5", 96.81, 46.59)):
        s = simulate(load_scenario(name).with_overrides({"time.duration": 120.0})).summary
        assert s["weights_converged"] and s["convergence_decided_by"] == "error"
        assert s["settle_time_s"] == pytest.approx(ts, abs=0.01)
        assert s["error_settle_time_s"] == s["settle_time_s"]
        assert s["weights_settle_time_s"] == pytest.approx(tw, abs=0.01)
