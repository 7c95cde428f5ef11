"""Issue 13 parts 2-5: fsnn compare, residual analysis, output-error fitting, baselines."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fsnn_toolbox.ident import CoulombViscousOffset, DirectionDependent, compare_log, identify_log
from fsnn_toolbox.model.resid import resid
from tests._support import fsnn
from tests.conftest import DATASETS

# a direction-dependent axis: M = 4 kg, Fv+ = 6, Fc+ = 3, Fv- = 9, Fc- = 5 (N s/m, N)
TRUE = np.array([4.0, 6.0, 3.0, 9.0, 5.0])


def _synthetic_log(path, *, seconds=12.0, fs=500.0, noise=0.0, seed=0):
    t = np.arange(0.0, seconds, 1.0 / fs)
    u = 12 * np.sin(1.3 * t) + 6 * np.sin(3.1 * t + 1) + 3 * np.sin(7.7 * t)
    plant = DirectionDependent(TRUE).forward()
    q = plant.simulate(t, u, 0.0, 0.0, substeps=4).position
    q = q + noise * np.random.default_rng(seed).standard_normal(q.shape)
    path.write_text("t_s,q_m,force_N\n" + "\n".join(f"{a!r},{b!r},{c!r}" for a, b, c in zip(t.tolist(), q.tolist(), u.tolist())) + "\n")
    return path


FIT = dict(target="force_N", inputs=["velocity"], linear=["acceleration"], time="t_s", position="q_m",
           edge=20, jump=["velocity"], valid_fraction=0.2)


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    return _synthetic_log(tmp_path_factory.mktemp("ident") / "axis.csv")


def _fsnn(*args):
    return fsnn(*args)  # in process: the commands' output is tested, not the program's start


# ----------------------------------------------------------------------- baselines (part 5)
@pytest.mark.slow
def test_baselines_recover_a_known_direction_dependent_axis(synth):
    ls = identify_log(synth, n_harmonics=3, **FIT)
    assert [m.name for m in ls.models] == ["FSNN", "Coulomb+viscous+offset", "direction-dependent"]
    assert ls.models[2].theta[0] == pytest.approx(TRUE[0], rel=0.02)  # the mass, one step ahead
    # the one-step fit of the friction levels is biased by the filtered velocity at stick-slip;
    # the simulation criterion recovers the true parameters of the true structure
    oe = identify_log(synth, criterion="simulation", n_harmonics=3, oe_max_nfev=40, **FIT)
    dd = oe.models[2]
    np.testing.assert_allclose(dd.theta, TRUE, rtol=0.05)
    assert dd.static_band == pytest.approx((-TRUE[4], TRUE[2]), rel=0.05)
    assert dd.simulation["validation"].fit_percent > 99
    assert dd.simulation["validation"].rmse < ls.models[2].simulation["validation"].rmse
    assert oe.models[1].simulation["validation"].rmse > 3 * dd.simulation["validation"].rmse
    assert dd.param_units == ["kg", "N s/m", "N", "N s/m", "N"]


def test_baselines_reproduce_the_published_emps_idim():
    """Janot et al. (2019): 4.0834 % (symmetric) and 3.1117 % (per direction), all rows."""
    from fsnn_toolbox.data import load_log

    ds = load_log(DATASETS / "DATA_EMPS.csv", columns=["force_N"], time="t_s", position="qm_m", cutoff=100,
                  edge=49, decimate=10)
    v, a, f = ds.column("velocity"), ds.column("acceleration"), ds.column("force_N")
    for cls, published, m_pub in ((CoulombViscousOffset, 4.0834, 95.1089), (DirectionDependent, 3.1117, 95.1540)):
        s = cls().fit_lstsq(v, a, f)
        rel = 100 * np.linalg.norm(f - s.predict(v, a)) / np.linalg.norm(f)
        assert rel == pytest.approx(published, abs=0.1)
        assert s.theta[0] == pytest.approx(m_pub, rel=0.005)


# ----------------------------------------------------------------------- compare (part 2)
@pytest.fixture(scope="module")
def synth_model(synth, tmp_path_factory):
    out = tmp_path_factory.mktemp("model") / "m.json"
    p = _fsnn("fit", str(synth), "--target", "force_N", "--input", "velocity", "--linear", "acceleration",
              "--time", "t_s", "--position", "q_m", "--edge", "20", "--harmonics", "3", "--jump", "velocity",
              "-o", str(out))
    assert p.returncode == 0, p.stderr
    return out


@pytest.mark.slow
def test_compare_simulation_json_and_csv(synth, synth_model, tmp_path):
    out = tmp_path / "sim.csv"
    fig = tmp_path / "cmp.svg"
    p = _fsnn("compare", str(synth_model), str(synth), "--json", "-o", str(out), "--plot", str(fig),
              "--skip", "20")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["mode"] == "simulation" and d["skip"] == 20 and d["units"]["output"] == "m"
    assert d["units"]["drive"] == "N" and d["axis"] == "translational"
    n = sum(1 for _ in open(synth)) - 1
    assert d["n_rows"] == n and d["n_compared"] == n - 20
    assert d["fit_percent"] > 50
    assert set(d["baselines"]) == {"Coulomb+viscous+offset", "direction-dependent"}
    assert d["baselines"]["direction-dependent"]["fit_percent"] > 80
    import pandas as pd

    fr = pd.read_csv(out)
    assert len(fr) == n and {"simulated_position", "simulated_velocity"} <= set(fr.columns)
    # the figures are recomputed from the written columns
    e = (fr["q_m"] - fr["simulated_position"]).to_numpy()[20:]
    assert np.sqrt(np.mean(e**2)) == pytest.approx(d["rmse"], rel=1e-9)
    assert fig.read_text().lstrip().startswith("<?xml")


def test_compare_human_output_has_units(synth, synth_model):
    p = _fsnn("compare", str(synth_model), str(synth))
    assert p.returncode == 0, p.stderr
    assert "RMSE [m]" in p.stdout and "F(0+) =" in p.stdout and " N" in p.stdout
    assert "residuals:" in p.stdout


def test_compare_prediction_mode(synth, synth_model):
    d = json.loads(_fsnn("compare", str(synth_model), str(synth), "--mode", "prediction", "--json").stdout)
    assert d["mode"] == "prediction" and d["units"]["output"] == "N" and d["output"] == "force_N"


def test_compare_matches_the_python_api(synth, synth_model):
    r = compare_log(synth_model, synth, skip=5)
    d = json.loads(_fsnn("compare", str(synth_model), str(synth), "--skip", "5", "--json").stdout)
    assert r.metrics.rmse == d["rmse"]


def _one_bad(p, *words):
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert p.stdout == "" and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    for w in words:
        assert w in p.stderr


@pytest.mark.slow
def test_compare_bad_inputs(synth, synth_model, tmp_path):
    # a log without the drive column
    no_drive = tmp_path / "nodrive.csv"
    lines = open(synth).read().splitlines()
    no_drive.write_text("\n".join(",".join(x.split(",")[:2]) for x in lines) + "\n")
    _one_bad(_fsnn("compare", str(synth_model), str(no_drive)), "force_N", "drive")
    _one_bad(_fsnn("compare", str(synth_model), str(synth), "--drive", "torque_Nm"), "torque_Nm")
    # a model whose inputs are not in the log
    other = tmp_path / "logged_velocity.csv"
    t = np.arange(0, 2, 0.01)
    v = np.sin(t)
    other.write_text("t_s,q_m,v_m_s,force_N\n" + "\n".join(
        f"{a!r},{float(np.sin(a))!r},{b!r},{float(2 * b + np.sign(b))!r}" for a, b in zip(t.tolist(), v.tolist())) + "\n")
    m2 = tmp_path / "m2.json"
    assert _fsnn("fit", str(other), "--target", "force_N", "--input", "v_m_s", "--harmonics", "2",
                 "--no-baselines", "-o", str(m2)).returncode == 0
    _one_bad(_fsnn("compare", str(m2), str(synth), "--time", "t_s", "--position", "q_m"), "v_m_s")
    # ... and one that has no mass to simulate with
    _one_bad(_fsnn("compare", str(m2), str(other), "--time", "t_s", "--position", "q_m"), "acceleration")
    # a non-finite simulation: the same model with a friction that pushes ever harder
    from fsnn_toolbox.model.modelfile import _digest

    doc = json.loads(open(synth_model).read())
    doc["weights"] = [(-1e12 if "sin(1w" in nm else w) for nm, w in zip(doc["feature_names"], doc["weights"])]
    doc["content_sha256"] = _digest(doc)
    bad = tmp_path / "unstable.json"
    bad.write_text(json.dumps(doc))
    _one_bad(_fsnn("compare", str(bad), str(synth)), "non-finite")
    _one_bad(_fsnn("compare", str(synth_model), str(synth), "--skip", "100000"), "--skip")
    _one_bad(_fsnn("compare", str(synth_model), str(synth), "--plot", str(tmp_path / "x.pdf")), "--plot")
    assert not (tmp_path / "x.pdf").exists()


# ----------------------------------------------------------------------- resid (part 3)
def test_resid_says_yes_and_no():
    rng = np.random.default_rng(3)
    e = rng.standard_normal(5000)
    u = rng.standard_normal(5000)
    ok = resid(e, u)
    assert ok.white and ok.independent
    ar = np.zeros(5000)
    for i in range(1, 5000):
        ar[i] = 0.8 * ar[i - 1] + e[i]
    assert not resid(ar).white
    leaky = e + 0.3 * np.roll(u, 2)  # the residual still holds the input two samples back
    r = resid(leaky, u)
    assert r.white is True or r.white is False
    assert r.independent is False and r.ccf[list(r.xlags).index(2)] > 0.2
    assert "independent: no" in r.verdict()
    with pytest.raises(ValueError):
        resid([1.0, np.nan, 2.0, 3.0])


def test_false_alarm_rate_is_about_one_percent():
    rng = np.random.default_rng(4)
    fails = sum(not resid(rng.standard_normal(1000)).white for _ in range(400))
    assert fails <= 16  # 1 % expected: 4 of 400; 16 would be 4 %


# ----------------------------------------------------------------------- output error (part 4)
def test_simulation_criterion_beats_least_squares_on_held_back_part(tmp_path):
    log = _synthetic_log(tmp_path / "noisy.csv", noise=2e-5, seconds=12.0)
    kw = dict(FIT, n_harmonics=4)
    ls = identify_log(log, criterion="equation", **kw)
    oe = identify_log(log, criterion="simulation", oe_max_nfev=30, **kw)
    ls_val = ls.models[0].simulation["validation"].rmse
    oe_val = oe.models[0].simulation["validation"].rmse
    assert oe_val < ls_val
    assert oe.models[0].oe.cost_end < oe.models[0].oe.cost_start
    # the model file carries the criterion and the refined weights
    doc = oe.fit.document
    assert doc["identification"]["criterion"] == "simulation"
    assert doc["weights"] != ls.fit.document["weights"]
    from fsnn_toolbox.model.modelfile import model_from_dict

    saved = model_from_dict(doc)
    r = compare_log(saved, log)
    assert r.metrics.rmse < compare_log(model_from_dict(ls.fit.document), log).metrics.rmse


def test_simulation_criterion_needs_a_plant(tmp_path):
    from fsnn_toolbox.errors import ParameterError

    log = _synthetic_log(tmp_path / "a.csv", seconds=3.0)
    with pytest.raises(ParameterError, match="acceleration"):
        identify_log(log, criterion="simulation", **{**FIT, "linear": []})
    p = _fsnn("fit", str(log), "--target", "force_N", "--input", "velocity", "--time", "t_s", "--position",
              "q_m", "--criterion", "simulation", "-o", str(tmp_path / "m.json"))
    _one_bad(p, "acceleration")
    assert not (tmp_path / "m.json").exists()


@pytest.mark.slow
def test_many_harmonics_do_not_blow_up(tmp_path):
    """10 harmonics on a short log: the regularised refinement stays near the least-squares
    weights (no blow-up) and still improves the held-back simulation."""
    log = _synthetic_log(tmp_path / "b.csv", noise=2e-5, seconds=8.0)
    ls = identify_log(log, criterion="equation", n_harmonics=10, **FIT).models[0]
    oe = identify_log(log, criterion="simulation", n_harmonics=10, oe_max_nfev=15, **FIT).models[0]
    assert np.all(np.isfinite(oe.theta)) and oe.simulation["validation"] is not None
    assert oe.simulation["validation"].fit_percent > ls.simulation["validation"].fit_percent
    assert np.linalg.norm(oe.theta[:-1]) < 2 * np.linalg.norm(ls.theta[:-1])
    assert oe.theta[-1] == pytest.approx(TRUE[0], rel=0.1)  # the mass stays physical
