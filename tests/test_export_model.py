"""Model export to C: compiled with the system compiler under -Werror, called through ctypes,
compared with the Python model (features, predictions, the online weight laws), on models
fitted here and on the shipped brake-wheel log."""

from __future__ import annotations

import ctypes
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from fsnn_toolbox.errors import ConfigError, ModelFileError, ParameterError
from fsnn_toolbox.export import (
    STRICT_FLAGS,
    compile_object,
    compile_shared,
    export_c,
    export_controller_c,
    feature_flops,
    find_c_compiler,
    load_model_library,
    object_sizes,
    relative_difference,
    sample_inputs,
    verify_model_export,
    weight_law_for,
)
from fsnn_toolbox.model import FSNNRegressor, save_model
from fsnn_toolbox.sim import WeightLaw
from tests._support import require

N_POINTS = 100_000


@pytest.fixture(scope="module")
def cc() -> str:
    comp = find_c_compiler()
    if comp is None:
        require(False, "a C compiler (cc, gcc or clang)", "apt-get install gcc libc6-dev")
    return comp


def _ptr(a: np.ndarray) -> ctypes._Pointer:  # type: ignore[type-arg]
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_float if a.dtype == np.float32 else ctypes.c_double))


def _friction_data(m: int, n: int = 4000, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Coulomb + Stribeck + smooth terms of the first input, a smooth term of the second,
    and a linear term (the last column, like an acceleration times an inertia)."""
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.uniform(-2.0, 1.5, n)] + [rng.uniform(0.0, 3.0 * k, n) for k in range(1, m)]
                        + [rng.standard_normal(n)])
    v = X[:, 0]
    y = np.sign(v) * (0.8 + 0.4 * np.exp(-((v / 0.1) ** 2))) + 0.05 * v + 0.3 * np.sin(1.3 * v)
    if m >= 2:
        y += 0.2 * np.cos(2.0 * X[:, 1]) * (1 + 0.1 * v)
    if m >= 3:
        y += 0.1 * X[:, 2] * X[:, 1]
    y += 0.0032 * X[:, -1]
    return X, y


CASES = [("product", 1, 4), ("product", 2, 2), ("tensor", 1, 3), ("tensor", 2, 2), ("tensor", 3, 1)]


@pytest.fixture(scope="module", params=CASES, ids=[f"{f}-m{m}" for f, m, _ in CASES])
def fitted(request) -> FSNNRegressor:  # noqa: ANN001
    form, m, nh = request.param
    X, y = _friction_data(m)
    names = ["velocity", "position", "temperature"][:m] + ["acceleration"]
    return FSNNRegressor(nh, form=form, n_linear=1, jump=["velocity"], jump_kind="stribeck",
                         input_names=names).fit(X, y)


def _build(res, tmp_path, cc: str):  # noqa: ANN001, ANN202
    return load_model_library(compile_shared([res.source], tmp_path / f"lib{res.name}.so", cc=cc), res)


# --------------------------------------------------------------------------- agreement
def test_double_agrees_with_python_on_1e5_inputs(fitted, tmp_path, cc):
    res = export_c(fitted, tmp_path, name="comp")
    v = verify_model_export(fitted, res, tmp_path, n=N_POINTS, cc=cc)
    assert v.n_points == N_POINTS
    assert v.outside_domain_fraction > 0.2  # clipping was exercised
    assert v.max_relative_difference < 1e-12, v
    assert v.passed


def test_features_match_the_basis_kernel(fitted, tmp_path, cc):
    res = export_c(fitted, tmp_path, name="feat")
    lib = _build(res, tmp_path, cc)
    X = sample_inputs(fitted.basis_, 1, 3000, seed=5)
    ref = fitted.basis_.evaluate(X[:, : fitted.basis_.n_inputs])
    phi = np.empty(res.n_neurons)
    got = np.empty_like(ref)
    for k in range(X.shape[0]):
        row = np.ascontiguousarray(X[k])
        lib.feat_features(_ptr(row), _ptr(phi))
        got[k] = phi
    # same operations in the same order as phi_row: equal to rounding of libm at most
    assert np.max(np.abs(got - ref)) <= 1e-14


def test_float32_agrees_with_python(fitted, tmp_path, cc):
    res = export_c(fitted, tmp_path, name="comp32", float32=True)
    v = verify_model_export(fitted, res, tmp_path, n=N_POINTS, cc=cc)
    assert v.criterion == "max_range_relative_difference"
    assert v.max_range_relative_difference < 1e-5, v
    # pointwise it is float32 rounding of cancelling terms, not an algorithmic error
    assert v.max_relative_difference < 1e-3
    assert v.passed


def test_float32_code_has_no_double_arithmetic(fitted, tmp_path, cc):
    res = export_c(fitted, tmp_path, name="f32", float32=True, online_law=WeightLaw(adaptation_gain=1.0, sigma=0.1,
                                                                                   w_max=3.0, dead_zone=0.01))
    # -Wdouble-promotion flags any float silently promoted to double
    compile_object(res.source, tmp_path / "f32.o", cc=cc,
                   flags=(*STRICT_FLAGS, "-Wdouble-promotion", "-Wpedantic", "-Wshadow", "-Wconversion"))


def test_predict_batch_equals_single_calls(fitted, tmp_path, cc):
    res = export_c(fitted, tmp_path, name="one")
    lib = _build(res, tmp_path, cc)
    X = sample_inputs(fitted.basis_, 1, 500, seed=2)
    yb = np.empty(500)
    lib.one_predict_batch(500, _ptr(X), _ptr(yb))
    ys = np.array([lib.one_predict(_ptr(np.ascontiguousarray(r))) for r in X])
    assert np.array_equal(yb, ys)


def test_inputs_outside_the_domain_are_clipped(fitted, tmp_path, cc):
    res = export_c(fitted, tmp_path, name="clip")
    lib = _build(res, tmp_path, cc)
    b = fitted.basis_
    mid = [0.5 * (lo + hi) for lo, hi in b.domain]
    phi_e = np.empty(res.n_neurons)
    phi_f = np.empty(res.n_neurons)
    for i, (lo, hi) in enumerate(b.domain):
        for edge, far in ((lo, lo - 50.0), (hi, hi + 50.0)):
            x_edge, x_far = np.array(mid), np.array(mid)
            x_edge[i], x_far[i] = edge, far
            lib.clip_features(_ptr(x_edge), _ptr(phi_e))
            lib.clip_features(_ptr(x_far), _ptr(phi_f))
            # the Fourier neurons see the clipped input: identical beyond the edge
            assert np.array_equal(phi_e[: b.n_fourier], phi_f[: b.n_fourier])
            # the jump neurons see the raw input (input 0 here): far out the bump has decayed
            if i == 0:
                assert phi_f[b.n_fourier] == np.sign(far) and phi_f[b.n_fourier + 1] == 0.0
            else:
                assert np.array_equal(phi_e, phi_f)


@pytest.mark.slow
def test_online_law_mirrors_the_simulators_adapt(tmp_path, cc):
    from fsnn_toolbox.sim import _kernels as K

    X, y = _friction_data(2)
    model = FSNNRegressor(2, form="tensor", n_linear=1, jump=[0]).fit(X, y)
    b = model.basis_
    nb = b.n_neurons
    rng = np.random.default_rng(3)
    xs = sample_inputs(b, 1, 3000, seed=4)
    rs = 0.05 * rng.standard_normal(3000)
    for kind, par in (("gradient", {}), ("sigma", {"sigma": 0.5}), ("emod", {"kappa": 2.0}),
                      ("projection", {"w_max": 0.9 * float(np.linalg.norm(model.weights_[:nb]))}),
                      ("deadzone", {"dead_zone": 0.03})):
        law = weight_law_for(kind, adaptation_gain=4.0, **par)
        res = export_c(model, tmp_path / kind, name=f"on_{kind}", online_law=law)
        lib = _build(res, tmp_path / kind, cc)
        Wc = (ctypes.c_double * nb)()
        getattr(lib, f"on_{kind}_weights_init")(ctypes.byref(Wc))
        w = model.weights_[:nb].copy()
        gains = np.full(nb, 4.0)
        lawp = np.array([law.sigma, law.kappa, law.w_max, law.dead_zone])
        phi_all = b.evaluate(xs[:, : b.n_inputs])
        lin = xs[:, -1] * model.linear_coef_[0]
        moved = 0
        for k in range(xs.shape[0]):
            row = np.ascontiguousarray(xs[k])
            y_c = getattr(lib, f"on_{kind}_learn")(ctypes.byref(Wc), _ptr(row), rs[k], 1e-3)
            y_py = float(phi_all[k] @ w) + lin[k]
            assert y_c == pytest.approx(y_py, rel=1e-12, abs=1e-13)
            before = w.copy()
            K._adapt(w, gains, phi_all[k].copy(), rs[k], lawp, 1e-3)
            moved += int(not np.array_equal(before, w))
            assert np.allclose(np.frombuffer(Wc, dtype=np.float64), w, rtol=1e-13, atol=1e-15)
        assert moved > 1000  # the law did adapt
        if kind == "projection":
            assert np.linalg.norm(w) <= par["w_max"] * (1 + 1e-12)
        if kind == "deadzone":
            assert moved < xs.shape[0]


def test_predict_w_after_init_equals_predict(tmp_path, cc):
    X, y = _friction_data(1)
    model = FSNNRegressor(3, n_linear=1).fit(X, y)
    res = export_c(model, tmp_path, name="pw", online_law=weight_law_for("gradient", adaptation_gain=1.0))
    lib = _build(res, tmp_path, cc)
    W = (ctypes.c_double * res.n_neurons)()
    lib.pw_weights_init(ctypes.byref(W))
    for row in sample_inputs(model.basis_, 1, 50):
        r = np.ascontiguousarray(row)
        assert lib.pw_predict_w(ctypes.byref(W), _ptr(r)) == lib.pw_predict(_ptr(r))


# --------------------------------------------------------------------------- the files
def test_generated_files_are_self_contained_and_prefixed(fitted, tmp_path, cc):
    res = export_c(fitted, tmp_path, name="acme_fc", online_law=weight_law_for("sigma", adaptation_gain=2.0,
                                                                                sigma=0.1))
    text = res.header.read_text() + res.source.read_text()
    includes = set(re.findall(r"#include\s*[<\"]([^>\"]+)[>\"]", text))
    assert includes <= {"math.h", "stddef.h", "acme_fc.h"}
    for banned in ("malloc", "calloc", "free(", "static double", "static float"):
        assert banned not in text.replace("static const", "")
    obj = compile_object(res.source, tmp_path / "acme_fc.o", cc=cc)
    if shutil.which("nm"):
        out = subprocess.run(["nm", "-g", "--defined-only", str(obj)], capture_output=True, text=True).stdout
        syms = [ln.split()[-1] for ln in out.splitlines() if ln.strip()]
        assert syms and all(s.startswith("acme_fc_") for s in syms), syms
    sizes = object_sizes(obj)
    if sizes is not None:
        assert sizes["text"] > 0 and sizes["data"] == 0 and sizes["bss"] == 0  # no mutable globals
    hdr = res.header.read_text()
    b = fitted.basis_
    assert f"ACME_FC_N_NEURONS {b.n_neurons}" in hdr
    assert "CLIPPED" in hdr
    for lo, hi in b.domain:
        assert repr(lo) in hdr and repr(hi) in hdr
    assert res.header_bytes == len(res.header.read_bytes())
    assert res.source_bytes == len(res.source.read_bytes())


def test_flop_count_from_the_layout():
    b2 = FSNNRegressor(2).fit(np.random.default_rng(0).uniform(-1, 1, (100, 2)), np.zeros(100)).basis_
    flops, tr = feature_flops(b2)
    # per input: angle 2 + recurrence 6 (N = 2); Kronecker 4 + 16 multiplications
    assert flops == 2 * (2 + 6) + 4 + 16
    assert tr == {"sin": 2, "cos": 2, "exp": 0}


def test_relative_difference_definition():
    b = np.array([1.0, -2.0, 0.0, 1e-9])
    assert relative_difference(b, b) == 0.0
    # near zero the difference is measured against 1e-3 of the largest |b|
    assert relative_difference(b + np.array([0, 0, 2e-15, 0]), b) == pytest.approx(1e-12)
    assert relative_difference(b * (1 + 1e-13), b) == pytest.approx(1e-13, rel=1e-3)
    assert relative_difference([2.0], [1.0], floor=1.0) == 1.0


# --------------------------------------------------------------------------- bad input
def test_bad_inputs_are_refused_before_writing(tmp_path):
    X, y = _friction_data(1)
    model = FSNNRegressor(2, n_linear=1).fit(X, y)
    out = tmp_path / "out"
    for bad in ("1abc", "int", "has-dash", "x" * 40, ""):
        with pytest.raises(ParameterError, match="'name' parameter"):
            export_c(model, out, name=bad)
    with pytest.raises(ParameterError, match="online_law"):
        export_c(model, out, online_law="sigma")
    with pytest.raises(ParameterError, match="learning_period"):
        export_c(model, out, online_law=WeightLaw(learning_rate_fraction=0.25))
    with pytest.raises(ParameterError, match="'sigma' parameter"):
        weight_law_for("sigma", adaptation_gain=1.0)
    with pytest.raises(ParameterError, match="does not use"):
        weight_law_for("gradient", adaptation_gain=1.0, sigma=0.1)
    with pytest.raises(TypeError):
        weight_law_for("gradient", adaptation_gain=1.0, bogus=1)
    with pytest.raises(ModelFileError):
        export_c(tmp_path / "missing.json", out)
    with pytest.raises(ConfigError, match="cannot be exported"):
        export_controller_c("paper_exact", out)
    assert not out.exists()


def test_learning_rate_fraction_maps_to_the_gain(tmp_path):
    X, y = _friction_data(1)
    model = FSNNRegressor(2, n_linear=1).fit(X, y)
    res = export_c(model, tmp_path, online_law=WeightLaw(learning_rate_fraction=0.25, learning_period=1e-3))
    eta_max = 2.0 / model.basis_.sup_phi_norm_sq
    assert res.law is not None
    assert res.law["adaptation_gain"] == pytest.approx(0.25 * eta_max / 1e-3)
    assert "eta_max_sample" in res.header.read_text()


# --------------------------------------------------------------------------- shipped brake wheel
@pytest.fixture(scope="module")
def brake_wheel_model(tmp_path_factory):  # noqa: ANN001
    from fsnn_toolbox.model.workflow import fit_log

    from .conftest import DATASETS as datasets

    res = fit_log(datasets / "brake_wheel.csv", target="tau_Nm", inputs=["velocity"],
                  linear=["acceleration"], time="t_s", position="q_rad", n_harmonics=5,
                  jump=["velocity"], jump_kind="stribeck",
                  units={"q_rad": "rad", "tau_Nm": "N m"})
    path = tmp_path_factory.mktemp("bw") / "brake_wheel.json"
    res.save(path)
    return path


@pytest.mark.parametrize("float32", [False, True], ids=["double", "float32"])
def test_cli_exports_the_brake_wheel_model(brake_wheel_model, tmp_path, cc, float32, capsys):
    from fsnn_toolbox.cli import main
    from fsnn_toolbox.model import load_model

    args = [ "export", str(brake_wheel_model), "--lang", "c", "--out", str(tmp_path / "c"),
            "--name", "brake_wheel", "--verify", "--json"]
    if float32:
        args.append("--float32")
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verify"]["passed"] and out["verify"]["n_points"] == N_POINTS
    if float32:
        assert out["verify"]["max_range_relative_difference"] < 1e-5
    else:
        assert out["verify"]["max_relative_difference"] < 1e-12
    hdr = (tmp_path / "c" / "brake_wheel.h").read_text()
    assert "velocity [rad/s]" in hdr and "acceleration [rad/s^2]" in hdr and "tau_Nm [N m]" in hdr
    # and independently of the CLI's own check: compile and compare here
    saved = load_model(brake_wheel_model)
    lib_res = export_c(saved, tmp_path / "again", name="bw", float32=float32)
    assert lib_res.source.read_text().replace("bw_", "brake_wheel_").replace('"bw.h"', '"brake_wheel.h"') == \
        (tmp_path / "c" / "brake_wheel.c").read_text()
    lib = _build(lib_res, tmp_path, cc)
    X = sample_inputs(saved.estimator.basis_, 1, N_POINTS, seed=11)
    dt = np.float32 if float32 else np.float64
    Xc = np.ascontiguousarray(X, dtype=dt)
    y = np.empty(N_POINTS, dtype=dt)
    lib.bw_predict_batch(N_POINTS, _ptr(Xc), _ptr(y))
    ref = saved.predict(Xc.astype(float))
    if float32:
        assert relative_difference(y, ref, floor=1.0) < 1e-5
    else:
        assert relative_difference(y, ref) < 1e-12


def test_cli_errors(brake_wheel_model, tmp_path, capsys):
    from fsnn_toolbox.cli import main

    out = tmp_path / "c"
    assert main(["export", str(brake_wheel_model), "--out", str(out), "--sigma", "0.1"]) == 2
    assert "--online-law" in capsys.readouterr().err
    assert main(["export", str(brake_wheel_model), "--out", str(out), "--online-law", "emod",
                 "--adaptation-gain", "1"]) == 2
    assert main(["export", str(tmp_path / "nope.json"), "--out", str(out)]) == 2
    assert main(["export", "--out", str(out)]) == 2
    assert main(["export", "--scenario", "no_such_scenario", "--out", str(out)]) == 2
    assert main(["export", str(brake_wheel_model), "--scenario", "paper_n2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "linear terms" in err and "Traceback" not in err
    assert not out.exists()


def test_cli_online_law(brake_wheel_model, tmp_path, capsys):
    from fsnn_toolbox.cli import main

    assert main(["export", str(brake_wheel_model), "--out", str(tmp_path), "--online-law", "projection",
                 "--adaptation-gain", "3", "--w-max", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["law"]["kinds"] == ["projection"] and out["law"]["w_max"] == 5.0
    assert "fsnn_learn" in out["functions"]
    assert main(["export", str(brake_wheel_model), "--out", str(tmp_path / "h")]) == 0
    assert "flops per call" in capsys.readouterr().out


def test_save_model_round_trip_exports_identically(tmp_path):
    X, y = _friction_data(2)
    model = FSNNRegressor(2, n_linear=1, jump=[0]).fit(X, y)
    save_model(model, tmp_path / "m.json")
    a = export_c(model, tmp_path / "a", name="m")
    b = export_c(tmp_path / "m.json", tmp_path / "b", name="m")
    # the model file stores weights with repr precision: the same constants are emitted
    assert a.source.read_text() == b.source.read_text()
    assert a.header.read_text() == b.header.read_text()


def test_verification_detects_a_perturbed_basis(tmp_path, cc):
    X, y = _friction_data(1)
    model = FSNNRegressor(3, n_linear=1, jump=[0]).fit(X, y)
    res = export_c(model, tmp_path, name="bad")
    assert verify_model_export(model, res, tmp_path / "ok", n=20_000, cc=cc).passed
    # a 1e-9 rad error in the angle is far above the 1e-12 tolerance: the check must see it
    src = res.source.read_text()
    assert src.count("c1 = cos(th);") == 1
    res.source.write_text(src.replace("c1 = cos(th);", "c1 = cos(th + 1e-9);"))
    v = verify_model_export(model, res, tmp_path / "perturbed", n=20_000, cc=cc)
    assert not v.passed and 1e-11 < v.max_relative_difference < 1e-5
