"""Outside the fitted domain (issue 23 part 3): one behaviour everywhere, and every command
says what share of samples lay outside.

The defined behaviour: the Fourier neurons hold their value at the domain's edge (their input
is clipped: the series is periodic and would wrap around; clipped, ``||phi||^2`` keeps its
structural constant, which the learning-rate and Lyapunov bounds use); the jump neurons see
the raw input (``sign`` is constant there, the Stribeck bump decays).  So beyond the edge the
friction curve is its edge value plus the jump neurons' (vanishing) change."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fsnn_toolbox.model import FSNNRegressor, save_model
from fsnn_toolbox.model.modelfile import load_model


@pytest.fixture(scope="module")
def model():
    rng = np.random.default_rng(3)
    v = rng.uniform(-1.0, 1.2, 3000)
    a = rng.normal(size=v.size)
    y = np.sign(v) * (1 + 0.3 * np.abs(v)) + 0.4 * np.sin(2 * v) + 2.0 * a + rng.normal(0, 0.02, v.size)
    return FSNNRegressor(4, jump=["velocity"], n_linear=1, input_names=["velocity", "acceleration"]).fit(
        np.c_[v, a], y)


def _far(model):
    lo, hi = model.basis_.domain[0]
    return lo, hi, np.array([lo - 3.0, lo - 0.5, hi + 0.5, hi + 3.0])


def test_regressor_holds_the_edge_value(model):
    lo, hi, far = _far(model)
    f = model.predict_fsnn(far)
    edge = model.predict_fsnn(np.array([lo, lo, hi, hi]))
    assert np.allclose(f, edge, rtol=0, atol=1e-12)
    # and the free (unclipped) series would have differed: the check can fail
    w = model.weights_[: model.basis_.n_fourier]
    c, om = 0.5 * (lo + hi), model.basis_.base_frequency[0]
    t = om * (far - c)
    raw = w[0] + sum(w[2 * k - 1] * np.cos(k * t) + w[2 * k] * np.sin(k * t) for k in range(1, 5))
    assert np.max(np.abs(raw + model.weights_[model.basis_.n_fourier] * np.sign(far) - f)) > 0.05


def test_plant_compare_and_file_agree_with_the_regressor(model, tmp_path):
    from fsnn_toolbox.sim.forward import ForwardModel, forward_roles
    from fsnn_toolbox.sim.modelplant import plant_from_model

    lo, hi, far = _far(model)
    path = tmp_path / "m.json"
    save_model(model, path, target="force_N", units={"force_N": "N", "velocity": "m/s", "acceleration": "m/s^2"})
    saved = load_model(path)
    ref = model.predict_fsnn(far)
    assert np.array_equal(saved.estimator.predict_fsnn(far), ref)
    roles = forward_roles(saved.columns, saved.units)
    fm = ForwardModel.from_estimator(saved.estimator, saved.columns, roles)
    assert np.allclose(fm.friction(far), ref, rtol=0, atol=1e-12)
    plant = plant_from_model(path, {}, None, False)
    assert np.allclose(plant.model.friction(far), ref, rtol=0, atol=1e-12)


def test_exported_c_holds_the_edge_value(model, tmp_path):
    import ctypes

    from fsnn_toolbox.export import compile_shared, export_c, find_c_compiler, load_model_library

    cc = find_c_compiler()
    if cc is None:
        pytest.skip("no C compiler")
    res = export_c(model, tmp_path, name="od")
    lib = load_model_library(compile_shared([res.source], tmp_path / "libod.so", cc=cc), res)
    lo, hi, far = _far(model)
    out = []
    for v in far:
        x = np.array([v, 0.0])
        out.append(lib.od_predict(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))))
    assert np.allclose(out, model.predict(np.c_[far, np.zeros(far.size)]), rtol=0, atol=1e-12)


def test_predict_and_compare_report_the_share_outside(model, tmp_path):
    from fsnn_toolbox.ident import compare_log
    from fsnn_toolbox.model.workflow import predict_log

    path = tmp_path / "m.json"
    save_model(model, path, target="force_N")
    lo, hi = model.basis_.domain[0]
    v = np.r_[np.linspace(lo, hi, 90), np.full(10, hi + 1.0)]
    log = tmp_path / "log.csv"
    with open(log, "w") as fh:
        fh.write("velocity,acceleration,force_N\n")
        for x in v:
            fh.write(f"{float(x)!r},0.0,1.0\n")
    pr = predict_log(path, log)
    assert pr.outside_domain_fraction == pytest.approx(0.1)
    cr = compare_log(path, log, mode="prediction")
    assert cr.to_dict()["outside_domain_fraction"]["logged"] == pytest.approx(0.1)
    from fsnn_toolbox.cli import main

    assert main(["predict", str(path), str(log), "-o", str(tmp_path / "p.csv"), "--json"]) == 0


def test_fit_cli_reports_validation_logs_and_their_share_outside(tmp_path, capsys):
    """``fsnn fit --validate`` scores the model on another log and says how much lay outside."""
    from fsnn_toolbox.cli import main

    rng = np.random.default_rng(5)

    def write(path, vmax, n=600):
        v = rng.uniform(-vmax, vmax, n)
        f = np.sign(v) * (1 + 0.3 * np.abs(v)) + rng.normal(0, 0.02, n)
        with open(path, "w") as fh:
            fh.write("velocity,force_N\n")
            for a, b in zip(v, f):
                fh.write(f"{float(a)!r},{float(b)!r}\n")

    write(tmp_path / "a.csv", 1.0)
    write(tmp_path / "b.csv", 2.0)
    rc = main(["fit", str(tmp_path / "a.csv"), "--target", "force_N", "--input", "velocity", "--jump", "velocity",
               "--harmonics", "3", "--shape", "physical", "--validate", str(tmp_path / "b.csv"),
               "-o", str(tmp_path / "m.json"), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    row = out["validation_logs"][0]
    assert row["path"].endswith("b.csv")
    assert 0.3 < row["outside_domain_fraction"]["logged"] < 0.6  # about half of b lies beyond a's range
    assert row["simulation"] is None and "note" in row  # no time/position: one-step only, said so
    assert out["shape"]["solve"]["n_rows"] > 0
