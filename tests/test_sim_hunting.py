"""Integral action, the step reference and friction-induced hunting (issue 19).

The reference case is Canudas de Wit et al. (1995): a unit mass, LuGre friction (the
LUGRE_1995 preset), PID ``u = 3 e + 6 e' + 4 int e`` to a step target of 1.  Its hunting
cycle is checked against an independent stiff solver (scipy Radau), the switch-model
prediction against the kernel on the Coulomb + static model it describes exactly.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fsnn_toolbox.errors import ConfigError, ParameterError
from fsnn_toolbox.sim import Controller, load_scenario, simulate
from fsnn_toolbox.sim.hunting import characterise_hunting, hunting

REF = "hunting_lugre_pid"


def _radau_reference(T: float = 150.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference loop by scipy's Radau (rtol 1e-8), states (q, v, z, int e); about 3 s."""
    from scipy.integrate import solve_ivp

    s0, s1, s2, fc, fs, vs = 1e5, math.sqrt(1e5), 0.4, 1.0, 1.5, 1e-3
    kp, kd, ki = 3.0, 6.0, 4.0

    def g(v: float) -> float:
        return fc + (fs - fc) * math.exp(-((v / vs) ** 2))

    def f(t: float, x: np.ndarray) -> list[float]:
        q, v, z, xi = x
        zd = v - s0 * abs(v) * z / g(v)
        return [v, kp * (1 - q) - kd * v + ki * xi - (s0 * z + s1 * zd + s2 * v), zd, 1 - q]

    def jac(t: float, x: np.ndarray) -> list[list[float]]:
        q, v, z, xi = x
        gv = g(v)
        dg = (fs - fc) * math.exp(-((v / vs) ** 2)) * (-2 * v / vs**2)
        sg = 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)
        dzv = 1 - s0 * z * (sg * gv - abs(v) * dg) / gv**2
        dzz = -s0 * abs(v) / gv
        return [[0, 1, 0, 0], [-kp, -kd - s1 * dzv - s2, -s0 - s1 * dzz, ki], [0, dzv, dzz, 0], [-1, 0, 0, 0]]

    sol = solve_ivp(f, (0, T), [0.0, 0.0, 0.0, 0.0], method="Radau", rtol=1e-8, atol=1e-10, jac=jac,
                    max_step=0.05)
    assert sol.status == 0
    tu = np.arange(0.0, T, 0.01)
    return tu, np.interp(tu, sol.t, sol.y[0]), np.interp(tu, sol.t, sol.y[1])


@pytest.mark.slow
def test_reference_case_hunts_as_an_independent_radau_solution_says():
    t, q, v = _radau_reference()
    indep = characterise_hunting(t, q, v)
    # the figures (Radau, rtol 1e-8): +-0.0639 about the target, a slip every 12.22 s
    assert indep.hunting and indep.converged
    assert indep.amplitude == pytest.approx(0.0639, rel=0.005)
    assert indep.slip_interval_s == pytest.approx(12.22, rel=0.005)
    hr, res = hunting(load_scenario(REF))
    assert hr.hunting and hr.converged
    assert hr.amplitude == pytest.approx(indep.amplitude, rel=0.02)
    assert hr.slip_interval_s == pytest.approx(indep.slip_interval_s, rel=0.02)
    assert hr.period_s == pytest.approx(2 * hr.slip_interval_s, rel=1e-9)  # alternating
    assert hr.mean == pytest.approx(1.0, abs=1e-3)
    assert 0.5 < hr.stick_fraction < 0.95
    assert hr.transient_s > 0
    assert "integral" in res.columns


def test_no_integral_action_no_hunting():
    hr, res = hunting(load_scenario(REF).with_overrides({"controller.ki": 0.0}))
    assert not hr.hunting and hr.amplitude is None
    # PD: stuck short of the target, inside the static band (|kp e| <= Fs)
    assert abs(3.0 * (1.0 - res["q"][-1])) <= 1.5 + 1e-6


def test_integrator_is_logged_and_integrates_e():
    sc = load_scenario(REF).with_overrides({"time.duration": 5.0})
    res = simulate(sc)
    h = sc.time.step
    # explicit Euler at the step; the log is every 10 steps, so compare with the trapezoid of
    # the logged e to O(h) (e is smooth here)
    approx = np.concatenate([[0.0], np.cumsum(0.5 * (res["e"][1:] + res["e"][:-1]) * np.diff(res.t))])
    assert np.max(np.abs(res["integral"] - approx)) < 50 * h
    assert res["tau_pd"] == pytest.approx(3 * res["e"] + 6 * res["e_dot"] + 4 * res["integral"], abs=1e-9)


@pytest.mark.slow
def test_pid_and_pi_cascade_are_bit_identical_to_the_python_twin():
    base = load_scenario(REF).with_overrides({"time.duration": 0.3})
    cases = [base,
             base.with_overrides({"controller.integral_limit": 0.2, "controller.conditional_integration": True,
                                  "plant.torque_limit": 2.0}),
             base.with_overrides({"controller": {"kind": "cascade", "kp": 2.0, "kv": 5.0, "ki": 3.0, "gain": 1.0}}),
             base.with_overrides({"time.mode": "sampled", "time.sample_period": 0.01})]
    for sc in cases:
        fast = simulate(sc)
        slow = simulate(sc, oracle=True)
        assert np.array_equal(fast.signals, slow.signals)


def test_cascade_without_ki_keeps_its_columns_and_bits():
    sc = load_scenario("paper_pd").with_overrides(
        {"time.duration": 1.0, "controller": {"kind": "cascade", "kp": 20.0, "kv": 0.5, "gain": 1.0}})
    a = simulate(sc)
    b = simulate(sc.with_overrides({"controller.ki": 0.0}))
    assert "integral" not in a.columns and a.columns == b.columns
    assert np.array_equal(a.signals, b.signals)


def test_anti_windup_clamp_bounds_the_integral_term():
    sc = load_scenario(REF).with_overrides({"time.duration": 20.0, "controller.integral_limit": 0.5})
    res = simulate(sc)
    assert np.max(np.abs(4.0 * res["integral"])) <= 0.5 + 1e-12
    free = simulate(load_scenario(REF).with_overrides({"time.duration": 20.0}))
    assert np.max(np.abs(4.0 * free["integral"])) > 0.5  # the clamp was active


def test_conditional_integration_holds_while_saturated():
    sc = load_scenario(REF).with_overrides({"time.duration": 3.0, "plant.torque_limit": 1.6,
                                            "controller.conditional_integration": True})
    res = simulate(sc)
    sat = np.abs(res["tau"]) >= 1.6
    assert sat[:50].any()
    i = np.nonzero(sat[:-1] & sat[1:] & (res["e"][:-1] * res["tau"][:-1] > 0))[0]
    assert i.size and np.all(np.diff(res["integral"])[i] == 0.0)


def test_step_reference():
    sc = load_scenario(REF).with_overrides({"reference": {"kind": "step", "value": 2.0, "time": 1.0,
                                                          "offset": 0.5}, "time.duration": 2.0})
    y = sc.reference.evaluate([0.0, 0.999, 1.0, 1.5])
    assert y[0].tolist() == [0.5, 0.5, 2.5, 2.5] and not y[1:].any()
    assert sc.reference.bounds()[0] == (0.5, 2.5)


@pytest.mark.slow
def test_switch_model_is_exact_for_coulomb_plus_static_friction():
    from fsnn_toolbox.design.hunting import friction_levels, switch_model_cycle

    sc = load_scenario(REF).with_overrides({"friction": {"model": "coulomb", "fc": 1.0, "fs": 1.5},
                                            "plant.damping": 0.4})
    hr, _ = hunting(sc)
    band, kin, fv = friction_levels(sc.plant.effective_friction)
    sw = switch_model_cycle(1.0, 0.4, sc.controller, static_band=band, kinetic=kin, viscous=fv)
    assert sw.hunting
    assert sw.amplitude == pytest.approx(hr.amplitude, rel=0.005)
    assert sw.slip_interval_s == pytest.approx(hr.slip_interval_s, rel=0.005)
    # Fs = Fc: the cycles shrink towards the target (no persistent hunting), as does ki = 0
    assert not switch_model_cycle(1.0, 0.4, sc.controller, static_band=(-1, 1), kinetic=kin).hunting
    assert not switch_model_cycle(1.0, 0.4, Controller("pid", kp=3, kd=6), static_band=band,
                                  kinetic=kin).hunting


def test_describing_function_says_none_on_the_reference_and_yes_where_the_loop_allows():
    import control as ct

    from fsnn_toolbox.design.hunting import df_prediction, loop_linear_part

    sc = load_scenario(REF)
    L = loop_linear_part(1.0, 0.0, sc.controller)
    assert np.allclose(L.num[0][0], [1, 0, 0]) and np.allclose(L.den[0][0], [1, 6, 3, 4])
    assert complex(L(1j * math.sqrt(3))) == pytest.approx(3 / 14)
    assert df_prediction(L, sc.plant.effective_friction) == []
    # a loop crossing the negative real axis with a relay: the classical cycle A = 4/(pi |G|)
    G = ct.tf([1.0], [1, 2, 2, 0])
    p = df_prediction(G, np.sign)
    assert len(p) == 1
    w = math.sqrt(2.0)
    # (python-control's describing function of the sign is numerical: a few % here)
    assert p[0]["frequency_rad_s"] == pytest.approx(w, rel=0.03)
    assert p[0]["velocity_amplitude"] == pytest.approx(4 / math.pi / 4.0, rel=0.03)


def test_df_agrees_can_say_both():
    from fsnn_toolbox.design.hunting import df_agrees

    assert df_agrees([], False, None, None) is True
    assert df_agrees([], True, 0.06, 24.0) is False
    pred = [{"position_amplitude": 0.06, "period_s": 24.0, "velocity_amplitude": 0.0, "frequency_rad_s": 0.0}]
    assert df_agrees(pred, True, 0.062, 23.0) is True
    assert df_agrees(pred, True, 0.2, 23.0) is False
    assert df_agrees(pred, False, None, None) is False


def test_characterise_says_no_for_a_smooth_oscillation_and_for_rest():
    t = np.arange(0.0, 100.0, 0.01)
    smooth = characterise_hunting(t, np.sin(t), np.cos(t))
    assert not smooth.hunting
    rest = characterise_hunting(t, np.where(t < 5, t, 5.0), np.where(t < 5, 1.0, 0.0))
    assert not rest.hunting and "sticks" in rest.reason
    with pytest.raises(ParameterError):
        characterise_hunting(t[:5], t[:5], t[:5])


def test_static_band_from_a_fitted_model(tmp_path):
    from fsnn_toolbox.design.hunting import static_band_from_model
    from fsnn_toolbox.model import FSNNRegressor, save_model

    rng = np.random.default_rng(0)
    v = rng.uniform(-1, 1, 4000)
    # one-sided limits F(0+) = 1.5, F(0-) = -1.2, a Stribeck drop over 0.3 m/s, viscous 0.4
    y = np.where(v > 0, 1.0 + 0.5 * np.exp(-v / 0.3), -(0.8 + 0.4 * np.exp(v / 0.3))) + 0.4 * v
    m = FSNNRegressor(n_harmonics=3, jump=(0,), input_names=["v"]).fit(v[:, None], y)
    path = tmp_path / "m.json"
    save_model(m, path)
    b = static_band_from_model(path)
    assert b["static_band"][1] == pytest.approx(1.5, abs=0.1)
    assert b["static_band"][0] == pytest.approx(-1.2, abs=0.1)
    assert b["kinetic"][1] < b["static_band"][1]


@pytest.mark.parametrize("table, needle", [
    ('[controller]\nkind = "pid"\nkp = 3.0\nki = -1.0\n', "ki"),
    ('[controller]\nkind = "pd"\nki = 1.0\n', "ki"),
    ('[controller]\nkind = "pid"\nkp = 1.0\nconditional_integration = 1\n', "conditional_integration"),
    ('[controller]\nkind = "pid"\nkp = 1.0\nintegral_limit = 0\n', "integral_limit"),
    ('[controller]\nkind = "pid"\nkp = 1.0\n[reference]\nkind = "step"\n', "reference.value"),
    ('[controller]\nkind = "pid"\nkp = 1.0\n[reference]\nkind = "step"\nvalue = 1\ntime = -1\n', "reference.time"),
    ('[controller]\nkind = "pid"\nkp = 1.0\n[time]\nduration = 1\nmode = "rk4"\n', "rk4"),
])
def test_cli_hunting_bad_input_exits_2_with_one_line(tmp_path, capsys, table, needle):
    from fsnn_toolbox.cli import main

    p = tmp_path / "bad.toml"
    p.write_text('[plant]\ninertia = 1.0\n[friction]\nmodel = "coulomb"\nfc = 1.0\n' + table)
    assert main(["hunting", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_cli_hunting_json(capsys):
    from fsnn_toolbox.cli import main

    assert main(["hunting", REF, "--json"]) == 0
    out = capsys.readouterr().out
    d = json.loads(out)
    assert d["hunting"] is True and d["df_prediction"] == [] and d["df_agrees"] is False
    assert d["amplitude"] == pytest.approx(0.0639, rel=0.02)
    assert d["slip_interval_s"] == pytest.approx(12.22, rel=0.02)
    assert d["switch_model"]["hunting"] is True


def test_pid_not_accepted_by_rk4_or_nlsys():
    sc = load_scenario(REF)
    with pytest.raises(ConfigError, match="rk4"):
        simulate(sc.with_overrides({"time.mode": "rk4", "friction": {"model": "none"}}))
    from fsnn_toolbox.sim.pcontrol import controller_nlsys

    with pytest.raises(ParameterError, match="integral"):
        controller_nlsys(sc)


@pytest.mark.slow
def test_cli_hunting_from_a_fitted_model_predicts_hunting_and_its_absence(tmp_path, capsys):
    from fsnn_toolbox.cli import main
    from fsnn_toolbox.design.hunting import switch_model_cycle
    from fsnn_toolbox.model import FSNNRegressor, save_model

    rng = np.random.default_rng(1)
    v = rng.uniform(-0.5, 0.5, 5000)
    # Stribeck: Fs = 1.5, Fc = 1, vs = 0.05, viscous 0.4
    y = np.where(v > 0, 1.0 + 0.5 * np.exp(-v / 0.05), -(1.0 + 0.5 * np.exp(v / 0.05))) + 0.4 * v
    m = FSNNRegressor(n_harmonics=5, jump=(0,), input_names=["v"]).fit(v[:, None], y)
    save_model(m, tmp_path / "m.json")
    assert main(["hunting", REF, "--model", str(tmp_path / "m.json"), "--predict-only", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    sw = d["switch_model"]
    truth = switch_model_cycle(1.0, 0.0, load_scenario(REF).controller, static_band=(-1.5, 1.5),
                               kinetic=(-1.0, 1.0), viscous=0.4)
    assert sw["hunting"] and d["df_prediction"] == [] and d["df_agrees"] is None
    assert sw["amplitude"] == pytest.approx(truth.amplitude, rel=0.25)
    assert sw["period_s"] == pytest.approx(truth.period_s, rel=0.25)
    assert d["expectation"].startswith("expect hunting of amplitude")
    sc = tmp_path / "pd.toml"
    sc.write_text('[plant]\ninertia = 1.0\n[friction]\nmodel = "lugre"\n[reference]\nkind = "step"\nvalue = 1.0\n'
                  '[controller]\nkind = "pid"\nkp = 3.0\nkd = 6.0\n')
    assert main(["hunting", str(sc), "--model", str(tmp_path / "m.json"), "--predict-only", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["switch_model"]["hunting"] is False and d["expectation"].startswith("expect no hunting")


def test_hunting_needs_a_constant_target(capsys):
    from fsnn_toolbox.cli import main

    with pytest.raises(ConfigError, match="constant target"):
        hunting(load_scenario("paper_pd"))
    assert main(["hunting", "paper_pd"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "reference must be of kind 'step' or 'none'" in err


def test_no_prediction_is_not_a_prediction_of_none():
    from fsnn_toolbox.design.hunting import hunting_check

    sc = load_scenario(REF).with_overrides({"controller": {"kind": "pd_fsnn", "inputs": ["q_d_dot"],
                                                          "domains": [[-1.0, 1.0]]}})
    chk = hunting_check(sc, simulate=False)
    assert chk.df_prediction is None and chk.df_agrees is None and chk.switch_model is None
    assert any("not a fixed linear loop" in n for n in chk.notes)


def test_sweep_hunting_figures_match_the_simulation_run_by_run():
    from fsnn_toolbox.sweep import sweep_from_dict
    from fsnn_toolbox.sweep.runner import run_chunk

    spec = sweep_from_dict({"sweep": {"name": "hk", "scenario": REF},
                            "overrides": {"metrics.last_window": 60.0},
                            "grid": {"controller.ki": [0.0, 4.0]}})
    rows = run_chunk(spec, 0, spec.n_runs)
    assert rows["hunting_last"].tolist() == [False, True]
    vals = spec.run_values(0, spec.n_runs)
    for j in range(spec.n_runs):
        sc = spec.scenario_for(vals, j)
        res = simulate(sc)
        last = res.t >= sc.time.duration - 60.0 - 1e-9 * sc.time.duration
        row = rows.iloc[j]
        assert row["q_amplitude_last"] == 0.5 * (np.max(res["q"][last]) - np.min(res["q"][last]))
        ch = characterise_hunting(res.t, res["q"], res["q_dot"])
        on = [t for t, _q, _d in ch.onsets if t >= res.t[last][0]]
        assert row["slips_last"] == len(on)
        if len(on) > 1:
            assert row["slip_interval_last"] == pytest.approx((on[-1] - on[0]) / (len(on) - 1), rel=1e-12)
    assert rows["slip_interval_last"].iloc[1] == pytest.approx(12.15, rel=0.01)


@pytest.mark.slow
def test_pid_kernel_in_plain_python_is_bit_identical(tmp_path):
    """With NUMBA_DISABLE_JIT=1 the integrator, the PID law and the LuGre step all run as
    plain Python: the compiled kernel gives the same bits."""
    import os
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from fsnn_toolbox.sim import load_scenario, simulate\n"
        f"sc = load_scenario('{REF}').with_overrides({{'time.duration': 0.5, 'controller.integral_limit': 0.3}})\n"
        f"np.save(r'{tmp_path}/pid.npy', simulate(sc).signals)\n"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=300)
    sc = load_scenario(REF).with_overrides({"time.duration": 0.5, "controller.integral_limit": 0.3})
    assert np.array_equal(np.load(tmp_path / "pid.npy"), simulate(sc).signals)
