"""The static band from the breakaway events, and the two-stage fit that pins the curve to it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.data import static_band_from_events, stick_events
from fsnn_toolbox.errors import DatasetError, ParameterError
from fsnn_toolbox.model import load_model
from fsnn_toolbox.model.workflow import fit_dataset, load_fit_data

ROOT = Path(__file__).resolve().parents[1]
LOG = ROOT / "datasets" / "brake_wheel.csv"
TRUE = json.loads((ROOT / "datasets" / "brake_wheel_params.json").read_text())
KW = dict(target="tau_Nm", inputs=["velocity"], linear=["acceleration"])


def test_events_of_a_known_stick_pattern() -> None:
    t = np.arange(2000) * 1e-3
    v = np.sin(2 * np.pi * t)                       # two reversals through zero (fast)
    v[300:400] = 0.0                                # stuck 100 ms, leaves forward (v > 0 at 400)
    v[700:760] = 0.0                                # stuck 60 ms, leaves backward
    u = np.zeros_like(t)
    u[300:400] = np.linspace(0.2, 1.0, 100)         # the drive rises to the breakaway
    u[700:760] = np.linspace(-0.1, -0.9, 60)
    ev = stick_events(t, v, u, stick_velocity=0.05)
    assert len(ev) == 2                             # the fast reversals are not sticks
    assert ev.start.tolist() == [300, 700] and ev.stop.tolist() == [400, 760]
    assert ev.direction.tolist() == [1.0, -1.0]
    np.testing.assert_allclose(ev.breakaway, [1.0, -0.9])
    band = static_band_from_events(ev)
    assert band.f0_plus == pytest.approx(1.0) and band.n_plus == 1
    assert not band.complete and np.isnan(band.ci95_plus[0])   # one event: no interval
    assert stick_events(t, v, u, stick_velocity=0.05, min_stuck=0.08).start.tolist() == [300]
    # a stick at the log's start has no known start: masked as stuck, not an event
    v0 = v.copy()
    v0[:50] = 0.0
    e0 = stick_events(t, v0, u, stick_velocity=0.05)
    assert e0.start.tolist() == [300, 700] and e0.stuck_mask(t.size)[:50].all()
    with pytest.raises(ParameterError, match="min_stuck"):
        stick_events(t, v, u, min_stuck=0.0)
    with pytest.raises(ParameterError, match="same length"):
        stick_events(t, v, u[:-1])


def test_confidence_interval_is_students_t() -> None:
    from scipy import stats

    rng = np.random.default_rng(3)
    x = 1.2 + 0.01 * rng.standard_normal(9)
    from fsnn_toolbox.data.stick import _mean_ci

    m, (lo, hi), sd = _mean_ci(x)
    ref = stats.t.interval(0.95, x.size - 1, loc=x.mean(), scale=stats.sem(x))
    assert m == pytest.approx(x.mean()) and sd == pytest.approx(np.std(x, ddof=1))
    np.testing.assert_allclose([lo, hi], ref, rtol=1e-12)


@pytest.fixture(scope="module")
def loaded():  # noqa: ANN201
    return load_fit_data(LOG, **KW, time="t_s", position="q_rad", cutoff=50.0)


@pytest.fixture(scope="module")
def two_stage(loaded):  # noqa: ANN001, ANN201
    return fit_dataset(loaded, **KW, exclude_transitions=0.05, n_harmonics=5, form="tensor",
                       jump=["velocity"], jump_kind="stribeck", stick_band="events")


def test_two_stage_band_on_the_shipped_log(two_stage, tmp_path) -> None:  # noqa: ANN001
    fs = TRUE["friction"]["fs"] * TRUE["normal_force"]
    b = two_stage.stick_band
    assert b.complete and b.n_plus + b.n_minus >= 15      # the estimation part's: 12 + 11
    # within 2 % of the generator's +-1.2 N m (measured 1.197 / -1.197); the old fit: +-0.02
    assert abs(b.f0_plus / fs - 1) < 0.02 and abs(-b.f0_minus / fs - 1) < 0.02
    assert 0 < b.ci95_plus[1] - b.ci95_plus[0] < 0.05
    # the inertia is stage 1's (sliding samples, transitions out)
    st = two_stage.stages
    assert two_stage.model.linear_coef_[0] == pytest.approx(st["inertia"]["coefficients"]["acceleration"])
    assert abs(two_stage.model.linear_coef_[0] / TRUE["inertia_kg_m2"] - 1) < 0.02
    # stage 2: every estimation row but the stuck intervals (the periodic log sticks 38 % of
    # the time: measured 12341 rows against stage 1's 15119)
    assert st["friction"]["rows"] > st["inertia"]["rows"] * 0.75
    # the curve's one-sided limits are the events' band, in the model file and the forward model
    path = tmp_path / "m.json"
    two_stage.save(path)
    saved = load_model(path)
    doc = json.loads(path.read_text())
    assert doc["stick_band"]["f0_plus"] == pytest.approx(b.f0_plus)
    from fsnn_toolbox.sim.forward import ForwardModel, forward_roles

    fm = ForwardModel.from_estimator(saved.estimator, saved.columns,
                                     forward_roles(saved.columns, saved.units))
    lo, hi = fm.static_band()
    assert lo == pytest.approx(b.f0_minus, abs=1e-6) and hi == pytest.approx(b.f0_plus, abs=1e-6)


def test_two_stages_share_one_boundary(two_stage) -> None:  # noqa: ANN001
    """Neither stage's estimation rows reach into the validation part the verdict judges (on
    this log the stages' own 80 % boundaries differ by 0.29 s: 19.699 s and 19.408 s)."""
    ds = two_stage.dataset
    t = ds.column(ds.time)
    t_val0 = float(t[two_stage.n_estimation])              # the validation part's first time
    st = two_stage.stages
    assert st["inertia"]["estimation_end_s"] == st["friction"]["estimation_end_s"]
    assert st["inertia"]["estimation_end_s"] < t_val0
    assert float(t[two_stage.n_estimation - 1]) == st["friction"]["estimation_end_s"]
    # stage 1's rows (transitions out) at or before the boundary: exactly its row count
    loaded1 = load_fit_data(LOG, **KW, time="t_s", position="q_rad", cutoff=50.0)
    from fsnn_toolbox.data import exclude_transitions

    s1, _ = exclude_transitions(loaded1, 0.05, column="velocity")
    t1 = s1.column(s1.time)
    assert np.count_nonzero(t1 <= st["inertia"]["estimation_end_s"]) == st["inertia"]["rows"]
    assert st["inertia"]["rows"] <= round(0.8 * t1.size)   # the shared cut is the earlier one


def test_two_stage_keeps_the_stribeck_region(two_stage, loaded) -> None:  # noqa: ANN001
    """Below 0.1 rad/s the two-stage curve fitted on the logged velocity (``curve_input``) is
    within 0.1 N m RMS of the true friction; on the filter-derived velocity the dip comes out
    too wide (the zero-phase filter lets the velocity rise before each breakaway while the
    wheel still holds the static torque) and misses the limit; the one-stage fit, trained
    without the low-speed samples, misses it too."""
    ds = load_fit_data(LOG, **KW, time="t_s", position="q_rad", cutoff=50.0,
                       extra_columns=["omega_rad_s", "friction_true_Nm"])
    om, fr = ds.column("omega_rad_s"), ds.column("friction_true_Nm")
    low = (np.abs(om) >= two_stage.stick_band.stick_velocity) & (np.abs(om) < 0.1)
    assert np.count_nonzero(low) > 100

    def err(model) -> float:  # noqa: ANN001
        p = model.predict(np.column_stack([om[low], np.zeros(low.sum())]))
        return float(np.sqrt(np.mean((p - fr[low]) ** 2)))

    one = fit_dataset(ds, **KW, exclude_transitions=0.05, n_harmonics=5, form="tensor",
                      jump=["velocity"], jump_kind="stribeck")
    measured = fit_dataset(ds, **KW, exclude_transitions=0.05, n_harmonics=5, form="tensor",
                           jump=["velocity"], jump_kind="stribeck", stick_band="events",
                           curve_input="omega_rad_s")
    assert measured.inputs == ["omega_rad_s"] and measured.model.basis_.input_names[0] == "omega_rad_s"
    # the inertia is stage 1's, on the derived velocity, either way
    assert measured.model.linear_coef_[0] == pytest.approx(two_stage.model.linear_coef_[0])
    assert err(measured.model) < 0.1             # measured 0.022 N m (the limit: 0.1)
    assert err(two_stage.model) > 0.1            # measured 0.116 N m (v_s 0.089 against 0.05)
    assert err(one.model) > err(measured.model)
    vs = measured.model.basis_.stribeck_velocity[0]
    assert abs(vs / TRUE["friction"]["vs"] - 1) < 0.2   # measured 0.0546 against 0.05


def test_curve_input_is_refused_where_it_cannot_apply(loaded) -> None:  # noqa: ANN001
    with pytest.raises(ParameterError, match="only used with stick_band"):
        fit_dataset(loaded, **KW, exclude_transitions=0.05, jump=["velocity"], curve_input="omega_rad_s")


def test_two_stage_refuses_what_it_cannot_do(loaded) -> None:  # noqa: ANN001
    with pytest.raises(ParameterError, match="exclude_transitions"):
        fit_dataset(loaded, **KW, jump=["velocity"], stick_band="events")
    with pytest.raises(ParameterError, match="jump input"):
        fit_dataset(loaded, **KW, exclude_transitions=0.05, stick_band="events")
    with pytest.raises(ParameterError, match="min_stuck"):
        fit_dataset(loaded, **KW, min_stuck=0.1)
    with pytest.raises(DatasetError, match="two slip onsets in each direction"):
        fit_dataset(loaded, **KW, exclude_transitions=0.05, jump=["velocity"],
                    stick_band="events", min_stuck=30.0)


def test_old_model_files_still_load() -> None:
    saved = load_model(ROOT / "reports" / "scenarios" / "brake_wheel_model.json")
    assert saved.estimator.basis_.n_neurons > 0


def test_cli_fit_writes_the_band(tmp_path, capsys) -> None:  # noqa: ANN001
    from fsnn_toolbox.cli import main

    args = ["fit", str(LOG), "--time", "t_s", "--position", "q_rad", "--cutoff", "50", "--target",
            "tau_Nm", "--input", "velocity", "--linear", "acceleration", "--harmonics", "5",
            "--form", "tensor", "--jump", "velocity", "--jump-kind", "stribeck",
            "--exclude-transitions", "0.05", "--stick-band", "events", "-o", str(tmp_path / "m.json")]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "static band from the breakaway events: F(0+) = 1.19" in out and "95 % CI" in out
    assert json.loads((tmp_path / "m.json").read_text())["stick_band"]["n_plus"] >= 5
    assert main([*args, "--criterion", "simulation"]) == 2
    assert "stick_band" in capsys.readouterr().err


def test_two_stage_with_shape_constraints_keeps_the_pins(loaded) -> None:  # noqa: ANN001
    """With a shape (fric's QP) the pins at rest join the constraints as equalities."""
    res = fit_dataset(loaded, **KW, exclude_transitions=0.05, n_harmonics=5, form="tensor",
                      jump=["velocity"], jump_kind="stribeck", stick_band="events",
                      shape="dissipative,stick_band=0.036")
    b = res.stick_band
    lo, hi = res.model.predict(np.array([[-1e-12, 0.0], [1e-12, 0.0]]))
    assert lo == pytest.approx(b.f0_minus, abs=1e-6) and hi == pytest.approx(b.f0_plus, abs=1e-6)
    assert res.model.linear_coef_[0] == pytest.approx(res.stages["inertia"]["coefficients"]["acceleration"])
    assert "stick_band" in res.model.constraints_.eq_labels


def test_exported_c_has_the_events_band(two_stage, tmp_path) -> None:  # noqa: ANN001
    """The C export evaluates the pinned curve: its one-sided limits at rest are the band."""
    import ctypes

    from fsnn_toolbox.export import compile_shared, export_c, find_c_compiler, load_model_library
    from tests._support import require

    cc = find_c_compiler()
    if cc is None:
        require(False, "a C compiler (cc, gcc or clang)", "apt-get install gcc libc6-dev")
    res = export_c(two_stage.model, tmp_path, name="bw")
    lib = load_model_library(compile_shared([res.source], tmp_path / "libbw.so", cc=cc), res)
    out = []
    for v in (-1e-12, 1e-12):
        x = np.array([v, 0.0])
        out.append(lib.bw_predict(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))))
    b = two_stage.stick_band
    assert out[0] == pytest.approx(b.f0_minus, abs=1e-9) and out[1] == pytest.approx(b.f0_plus, abs=1e-9)


def test_cli_curve_input(tmp_path, capsys) -> None:  # noqa: ANN001
    from fsnn_toolbox.cli import main

    args = ["fit", str(LOG), "--target", "tau_Nm", "--input", "velocity", "--linear", "acceleration",
            "--time", "t_s", "--position", "q_rad", "--cutoff", "50", "--harmonics", "5", "--form", "tensor",
            "--jump", "velocity", "--jump-kind", "stribeck", "--exclude-transitions", "0.05",
            "--stick-band", "events", "-o", str(tmp_path / "m.json")]
    assert main([*args, "--curve-input", "omega_rad_s", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["inputs"] == ["omega_rad_s"] and d["stages"]["friction"]["input"] == "omega_rad_s"
    assert d["stages"]["inertia"]["input"] == "velocity"
    assert main([*args, "--curve-input", "omega_rad_s"]) == 0
    assert "transitions (stuck: |velocity|" in capsys.readouterr().out
    assert main([*args, "--curve-input", "nope"]) == 2
    err = capsys.readouterr().err
    assert "no column 'nope'" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
