"""Golden tests of the verdict's identification checks (issue 24 part 3): on the shipped log
and on a second generated log with other parameters (inertia, Stribeck velocity, friction
levels, encoder resolution, torque noise, seeds), the generator's TRUE model passes every
check and a deliberately poor fit (1 harmonic, no jump neuron) fails it: fit_quality,
residual_whiteness, inertia, stick_band, low_speed_error and simulation_fit, each with the
limits of reports/brake_wheel.toml.  residual_input_independence does not fail the poor fit
on these logs (its test here says so), so the verdict shows it as information only.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fsnn_toolbox.data import find_transitions, static_band_from_events, stick_events
from fsnn_toolbox.data.transitions import near_transitions
from fsnn_toolbox.errors import ConfigError
from fsnn_toolbox.model.metrics import fit_metrics
from fsnn_toolbox.model.workflow import fit_dataset, load_fit_data
from fsnn_toolbox.report.verdict import (
    filter_decimation,
    independence_row,
    low_speed_row,
    simulation_fit_row,
    stick_band_row,
    whiteness_row,
)
from fsnn_toolbox.sim import Stribeck

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
CUTOFF = 50.0   # the shipped recipe's (fs / 20)
WINDOW = 0.05   # [fit].exclude_transitions
KW = dict(target="tau_Nm", inputs=["velocity"], linear=["acceleration"])


def _generator():  # noqa: ANN202
    spec = importlib.util.spec_from_file_location("make_brake_wheel", ROOT / "datasets" / "make_brake_wheel.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module", params=["shipped", "second"])
def log(request, tmp_path_factory) -> dict[str, Any]:  # noqa: ANN001
    if request.param == "shipped":
        csv = ROOT / "datasets" / "brake_wheel.csv"
        p = json.loads((ROOT / "datasets" / "brake_wheel_params.json").read_text())
    else:
        mod = _generator()
        p = mod.params(counts_per_rev=2 ** 16, torque_noise=0.01, sensor_seed=7, overrides={
            "inertia_kg_m2": 0.005, "seed": 11,
            "friction": {"model": "stribeck", "fc": 0.6, "fs": 1.0, "vs": 0.08, "fv": 0.08, "delta": 2.0}})
        csv = mod.make(tmp_path_factory.mktemp("second"), p, name="wheel2")
    ds = load_fit_data(csv, **KW, time="t_s", position="q_rad", cutoff=CUTOFF,
                       extra_columns=["omega_rad_s", "friction_true_Nm"])
    fr = {k: v for k, v in p["friction"].items() if k != "model"}
    true_curve = Stribeck(**fr)
    t, v, a = ds.column("t_s"), ds.column("velocity"), ds.column("acceleration")
    J, B = p["inertia_kg_m2"], p["damping_N_m_s_per_rad"]
    poor = fit_dataset(ds, **KW, exclude_transitions=WINDOW, n_harmonics=1, form="tensor")
    X = np.column_stack([v, a])
    tr = find_transitions(t, v)
    n = len(t)
    val = np.arange(n) >= int(0.8 * n)
    sel = val & ~near_transitions(t, tr.times, WINDOW) & (np.abs(v) >= tr.stick_velocity)
    return {
        "name": request.param, "params": p, "csv": csv, "ds": ds, "sel": sel,
        "stick": tr.stick_velocity,
        "true": {"y_hat": J * a + B * v + np.asarray(true_curve(v)),
                 "curve": lambda x: np.asarray(true_curve(x)) + B * np.asarray(x),
                 "band": (-fr["fs"] * p["normal_force"], fr["fs"] * p["normal_force"])},
        "poor": {"y_hat": poor.model.predict(X), "J": float(poor.model.linear_coef_[0]),
                 "curve": lambda x: poor.model.predict(np.column_stack([x, np.zeros_like(x)])),
                 "band": tuple(poor.model.predict(np.array([[-1e-12, 0.0], [1e-12, 0.0]])))},
        "poor_model": poor,
    }


def _residual_rows(log: dict[str, Any], which: str) -> list[Any]:
    ds, sel = log["ds"], log["sel"]
    e = (ds.column("tau_Nm") - log[which]["y_hat"])[sel]
    dec = filter_decimation(1000.0, CUTOFF)
    what = "one-step residuals of the slipping validation samples"
    return [whiteness_row(e, decimation=dec, lags=25, max_fraction=0.2, what=what),
            independence_row(e, ds.column("velocity")[sel], decimation=dec, lags=25,
                             max_fraction=0.2, what=what, input_name="velocity")]


def test_decimation_is_the_filters() -> None:
    assert filter_decimation(1000.0, 50.0) == 20 and filter_decimation(1000.0, None) == 1


def test_whiteness_passes_the_true_model_and_fails_the_poor_fit(log) -> None:  # noqa: ANN001
    good, bad = _residual_rows(log, "true"), _residual_rows(log, "poor")
    assert good[0].passed, good[0].detail
    assert not bad[0].passed, bad[0].detail


def test_input_independence_cannot_tell_the_poor_fit_so_it_is_not_judged(log) -> None:  # noqa: ANN001
    """On the periodic-excitation logs the poor fit's least-squares residual (a nonlinear
    function of the velocity) is nearly uncorrelated with past velocity at the filter's
    decimation: the test passes it, so the verdict shows it as information only
    (verdict.INDEPENDENCE_NOT_JUDGED).  Should it ever fail the poor fit here, it could be
    judged again."""
    from fsnn_toolbox.report.verdict import information_row

    good, bad = _residual_rows(log, "true"), _residual_rows(log, "poor")
    assert good[1].passed, good[1].detail
    assert bad[1].passed, bad[1].detail   # the weakness that makes it information only
    shown = information_row(bad[1], "information only")
    assert shown.skipped and shown.passed and shown.value == bad[1].value


def _events(log: dict[str, Any]) -> Any:
    ds = log["ds"]
    return static_band_from_events(stick_events(ds.column("t_s"), ds.column("velocity"),
                                                ds.column("tau_Nm")))


def test_stick_band_passes_the_true_model_and_fails_the_poor_fit(log) -> None:  # noqa: ANN001
    band = _events(log)
    assert band.complete
    good = stick_band_row(log["true"]["band"], band, 0.1, "N m")
    bad = stick_band_row(log["poor"]["band"], band, 0.1, "N m")
    assert good.passed and good.value < 5.0, good.detail        # measured 0.5 % / 3.2 %
    assert not bad.passed and bad.value > 50.0, bad.detail


def test_low_speed_error_passes_the_true_model_and_fails_the_poor_fit(log) -> None:  # noqa: ANN001
    ds = log["ds"]
    om, fr = ds.column("omega_rad_s"), ds.column("friction_true_Nm")
    low = (np.abs(om) >= log["stick"]) & (np.abs(om) < 0.1)
    rows = {w: low_speed_row(log[w]["curve"](om[low]) - fr[low], velocity_limit=0.1,
                             stick_velocity=log["stick"], limit=0.1, unit="N m",
                             against="the true friction", velocity_name="omega_rad_s")
            for w in ("true", "poor")}
    assert rows["true"].passed and rows["true"].value < 0.02, rows["true"].detail
    assert not rows["poor"].passed, rows["poor"].detail


def test_inertia_passes_a_good_fit_and_fails_the_poor_fit(log) -> None:  # noqa: ANN001
    """The inertia a good fit (5 harmonics, Stribeck jump, transitions out) estimates is within
    the recipe's 2 % of the generator's; the poor fit's is not."""
    J = log["params"]["inertia_kg_m2"]
    good = fit_dataset(log["ds"], **KW, exclude_transitions=WINDOW, n_harmonics=5, form="tensor",
                       jump=["velocity"], jump_kind="stribeck")
    assert abs(float(good.model.linear_coef_[0]) / J - 1) <= 0.02
    assert abs(log["poor"]["J"] / J - 1) > 0.02     # the acceleration term absorbs the friction


def test_simulation_fit_passes_the_true_wheel_and_fails_the_poor_fit(log, tmp_path) -> None:  # noqa: ANN001
    from fsnn_toolbox.report.study import replay_fit
    from fsnn_toolbox.sim import scenario_from_dict

    p = log["params"]
    c = p["controller"]
    base = {"reference": p["reference"], "controller": {"kind": "pd", "kv": c["kv"], "lam": c["lam"]},
            "time": {"duration": p["duration_s"] - 0.1, "step": 1e-4, "mode": "sampled",
                     "sample_period": c["sample_period_s"], "log_interval": c["sample_period_s"]},
            "initial": {"q": _q0(log), "q_dot": _v0(log)},
            "metrics": {"first_window": 5.0, "last_window": 5.0},
            "replay": {"file": str(log["csv"]), "time": "t_s", "position": "q_rad", "force": "tau_Nm"}}
    true = {**base, "name": "true", "plant": {"inertia": p["inertia_kg_m2"], "damping": p["damping_N_m_s_per_rad"]},
            "friction": dict(p["friction"])}
    fit_true, what = replay_fit(scenario_from_dict(true, source=str(tmp_path / "t.toml")))
    good = simulation_fit_row(fit_true, 90.0, what)
    assert good.passed, good.detail
    mf = tmp_path / "poor.json"
    log["poor_model"].save(mf)
    try:
        sc = scenario_from_dict({**base, "name": "poor", "plant": {"model": str(mf)}},
                                source=str(tmp_path / "p.toml"))
        fit_poor, what = replay_fit(sc)
    except ConfigError as exc:  # a plant that cannot be built (the poor fit's inertia is < 0)
        assert "must be finite and > 0" in str(exc)
        fit_poor, what = math.nan, str(exc)
    bad = simulation_fit_row(fit_poor, 90.0, what)
    assert not bad.passed, bad.detail


def _q0(log: dict[str, Any]) -> float:
    from fsnn_toolbox.sim import Signal

    return float(Signal.from_dict(log["params"]["reference"]).evaluate(0.0)[0][0])


def _v0(log: dict[str, Any]) -> float:
    from fsnn_toolbox.sim import Signal

    return float(Signal.from_dict(log["params"]["reference"]).evaluate(0.0)[1][0])


def test_fit_quality_passes_the_true_model_and_fails_the_poor_fit(log) -> None:  # noqa: ANN001
    ds, sel = log["ds"], log["sel"]
    y = ds.column("tau_Nm")[sel]
    f_true = fit_metrics(y, log["true"]["y_hat"][sel]).fit_percent
    f_poor = fit_metrics(y, log["poor"]["y_hat"][sel]).fit_percent
    assert f_true >= 90.0 > f_poor       # measured 99.4 / 72.4 % (shipped), 98.4 / - (second)
