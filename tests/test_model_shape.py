"""Shape-constrained FSNN fits (issue 23 part 1): every constraint changes a fit that breaks it,
the QP agrees with an independent solver, the delta rule is projected, model files keep it."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from fsnn_toolbox.errors import ParameterError
from fsnn_toolbox.model import FourierBasis, FSNNRegressor
from fsnn_toolbox.model.modelfile import model_from_dict, model_to_dict
from fsnn_toolbox.model.shape import (
    ShapeConstraints,
    ShapeSpec,
    curve_slopes,
    project_weights,
    shape_constraints,
    smoothness_penalty,
    solve_shaped_lstsq,
)

RNG = np.random.default_rng(1)


def _fit(v, y, spec, n=8, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = FSNNRegressor(n, **kw).fit(v[:, None], y)
        shaped = FSNNRegressor(n, shape=spec, **kw).fit(v[:, None], y)
    # the same constraints judged on the free fit (the same basis: same data, same domain)
    c = shape_constraints(free.basis_, spec)
    return free, shaped, c


def _worst(c: ShapeConstraints, w, label):
    s = c.slack(w)[np.array(c.labels) == label]
    return float(s.min())


def test_dissipative_fixes_a_wrong_sign_curve():
    # no samples below |v| = 0.3: the free series crosses zero on the wrong side in the gap
    v = np.r_[RNG.uniform(-1, -0.3, 500), RNG.uniform(0.3, 1, 500)]
    y = 0.2 * np.sign(v) + 0.5 * v + RNG.normal(0, 0.3, v.size)
    free, shaped, c = _fit(v, y, "dissipative,bias")
    assert _worst(c, free.weights_, "dissipative") < -0.5  # the free fit feeds energy in
    grid = np.linspace(*shaped.basis_.domain[0], 2001)
    f = shaped.predict_fsnn(grid)
    assert np.all(np.sign(grid) * f >= -1e-6)
    assert "dissipative" in shaped.shape_info_.active


def test_monotone_beyond_stribeck_velocity():
    # Gibbs ringing of a series with no jump neuron: negative slopes beyond 0.15
    v = RNG.uniform(-1, 1, 2000)
    y = np.sign(v) * (1 + 0.5 * np.abs(v)) + RNG.normal(0, 0.05, v.size)
    free, shaped, _ = _fit(v, y, "monotone_from=0.15,bias")
    lo, hi = free.basis_.domain[0]
    for a, b in ((0.15, hi), (lo, -0.15)):
        assert curve_slopes(free.basis_, free.weights_, a, b)[1].min() < -0.2
        assert curve_slopes(shaped.basis_, shaped.weights_, a, b, n=2001)[1].min() > -1e-5


def test_bounded_negative_slope():
    v = RNG.uniform(-1, 1, 2000)
    y = np.sign(v) * (1 + 0.5 * np.abs(v)) + RNG.normal(0, 0.05, v.size)
    free, shaped, c = _fit(v, y, "max_negative_slope=1,bias")
    assert _worst(c, free.weights_, "bounded_slope") < -0.1
    # on the grid the constraints are built on (between its points the band-limited curve
    # can dip a little further: the grid's density bounds that)
    g = shaped.constraints_.grid
    s_free, s_shaped = (np.diff(m.predict_fsnn(g)) / np.diff(g) for m in (free, shaped))
    off = (g[:-1] != 0) & (g[1:] != 0) & ~((g[:-1] < 0) & (g[1:] > 0))
    assert s_free[off].min() < -1.5
    assert s_shaped[off].min() > -1 - 1e-6


def test_minimum_edge_slope():
    # hardly any data near the edges: the free series bends down there
    v = np.r_[RNG.uniform(-0.8, 0.8, 2000), RNG.uniform(0.8, 1, 5), RNG.uniform(-1, -0.8, 5)]
    y = np.sign(v) + 0.5 * v + RNG.normal(0, 0.3, v.size)
    free, shaped, c = _fit(v, y, "edge_slope=0.2,bias", jump=[0])
    assert _worst(c, free.weights_, "edge_slope") < -0.05
    lo, hi = shaped.basis_.domain[0]
    g = shaped.constraints_.grid
    w = 0.1 * (hi - lo)
    for sel in (g >= hi - w, g <= lo + w):
        gg = g[sel]
        assert np.min(np.diff(shaped.predict_fsnn(gg)) / np.diff(gg)) > 0.2 - 1e-6


def test_odd_symmetry_and_no_bias():
    v = RNG.uniform(-1, 1, 2000)
    y = np.where(v > 0, 1.0, -1.5) + 0.5 * v + RNG.normal(0, 0.05, v.size)
    free, odd, _ = _fit(v, y, "odd,bias", n=4, jump=[0])
    g = np.linspace(0.01, 1.0, 50)
    assert np.max(np.abs(free.predict_fsnn(g) + free.predict_fsnn(-g))) > 0.3
    assert np.max(np.abs(odd.predict_fsnn(g) + odd.predict_fsnn(-g))) < 1e-6
    # no bias neuron unless asked: the free fit uses it for the offset, the shaped one not
    _, nob, _ = _fit(v, y, "independent", n=4, jump=[0])
    assert abs(free.weights_[0]) > 0.1
    assert abs(nob.weights_[0]) < 1e-9
    assert nob.shape_info_.n_equalities == 1


def test_qp_matches_an_independent_solver():
    from scipy.optimize import minimize

    v = RNG.uniform(-1, 1, 300)
    y = 2 * np.sign(v) + v - 3 * v * np.exp(-(v / 0.3) ** 2) + RNG.normal(0, 0.2, v.size)
    b = FourierBasis.from_data(v[:, None], 3, jump=[0])
    c = shape_constraints(b, ShapeSpec(dissipative=True, monotone_from=0.4, max_negative_slope=2.0, grid=41))
    X = np.c_[b.evaluate(v[:, None]), RNG.normal(size=v.size)]  # one free column beside the basis
    y = y + 0.7 * X[:, -1]
    ce = c.embed(X.shape[1])
    results = {}
    for solver in ("qpoases", "osqp"):
        results[solver], info = solve_shaped_lstsq(X, y, ce, solver=solver)
        assert info.success and info.n_active > 0  # the constraints bind: a real check
    H, g = X.T @ X / len(y), X.T @ y / len(y)
    ref = minimize(lambda w: w @ H @ w - 2 * g @ w, np.zeros(X.shape[1]), jac=lambda w: 2 * (H @ w - g),
                   method="SLSQP", constraints=[{"type": "ineq", "fun": lambda w: ce.G @ w - ce.h, "jac": lambda w: ce.G},
                                                {"type": "eq", "fun": lambda w: ce.E @ w - ce.e, "jac": lambda w: ce.E}],
                   options={"ftol": 1e-13, "maxiter": 1000})
    assert ref.success
    for w in results.values():
        assert np.max(np.abs(w - ref.x)) < 1e-5 * (1 + np.max(np.abs(ref.x)))
    assert abs(results["qpoases"][-1] - 0.7) < 0.1  # the free column is fitted, not constrained
    # unconstrained, it is least squares
    w0, _ = solve_shaped_lstsq(X, y)
    assert np.allclose(w0, np.linalg.lstsq(X, y, rcond=None)[0], rtol=1e-7, atol=1e-9)


def test_projected_delta_rule_stays_feasible():
    v = RNG.uniform(-1, 1, 1500)
    y = np.sign(v) * (1 + 0.5 * np.abs(v)) + RNG.normal(0, 0.05, v.size)
    free = FSNNRegressor(6, method="delta", epochs=15).fit(v[:, None], y)
    proj = FSNNRegressor(6, method="delta", epochs=15, shape="monotone_from=0.15,bias").fit(v[:, None], y)
    c = proj.constraints_
    assert c.violation(free.weights_) > 1e-3
    assert c.violation(proj.weights_) < 1e-6
    w = free.weights_.copy()
    p = project_weights(w, c)
    assert c.violation(p) < 1e-6 and np.linalg.norm(p - w) > 0


def test_smoothness_penalty_flattens_ringing():
    v = RNG.uniform(-1, 1, 2000)
    y = np.sign(v) * (1 + 0.5 * np.abs(v)) + RNG.normal(0, 0.05, v.size)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = FSNNRegressor(10, jump=[0]).fit(v[:, None], y)
        smooth = FSNNRegressor(10, jump=[0], smoothness=1e-2).fit(v[:, None], y)
    P = smoothness_penalty(free.basis_)
    assert smooth.weights_ @ P @ smooth.weights_ < 0.5 * free.weights_ @ P @ free.weights_
    assert smooth.shape_info_ is not None and smooth.shape_info_.smoothness == 1e-2


def test_shape_round_trips_in_the_model_file_and_old_files_load():
    v = RNG.uniform(-1, 1, 500)
    y = np.sign(v) + 0.3 * v + RNG.normal(0, 0.05, v.size)
    m = FSNNRegressor(3, jump=[0], shape="physical,stick_band=0.05").fit(v[:, None], y)
    doc = json.loads(json.dumps(model_to_dict(m)))
    assert doc["estimator"]["shape"]["dissipative"] is True
    assert doc["fit"]["shape"]["active"] == m.shape_info_.active
    back = model_from_dict(doc).estimator
    assert np.array_equal(back.predict(v[:, None]), m.predict(v[:, None]))
    # a file written before the keys existed
    old = FSNNRegressor(3, jump=[0]).fit(v[:, None], y)
    d = model_to_dict(old)
    for k in ("shape", "smoothness"):
        d["estimator"].pop(k)
    d["fit"].pop("shape")
    from fsnn_toolbox.model.modelfile import _digest

    d["content_sha256"] = _digest({k: x for k, x in d.items() if k != "content_sha256"})
    assert model_from_dict(d).estimator.shape is None


@pytest.mark.parametrize("text", ["dissipative,frobnicate", "monotone_from=abc", "symmetry=even", "grid=3"])
def test_bad_shape_specs_name_the_item(text):
    with pytest.raises(ParameterError, match="shape|ShapeSpec"):
        ShapeSpec.parse(text)


def test_shape_needs_one_input():
    X = RNG.uniform(-1, 1, (200, 2))
    with pytest.raises(ParameterError, match="one-input"):
        FSNNRegressor(2, shape="dissipative").fit(X, X[:, 0])


def test_recipe_fit_keys(tmp_path):
    from fsnn_toolbox.errors import ConfigError
    from fsnn_toolbox.report import load_recipe

    log = tmp_path / "log.csv"
    log.write_text("t,v,f\n0,0.1,1\n0.01,0.2,1\n0.02,-0.1,-1\n0.03,-0.2,-1\n", encoding="utf-8")
    (tmp_path / "other.csv").write_text(log.read_text(), encoding="utf-8")
    base = ('[report]\nname = "t"\ntitle = "T"\n[data]\npath = "log.csv"\ntime = "t"\n[fit]\ntarget = "f"\n'
            'inputs = ["v"]\n{extra}[checks]\ninertia = 0.003164\nkv = 2.0\nlam = 15.0\n')
    p = tmp_path / "r.toml"
    p.write_text(base.format(extra='shape = "physical,stick-band=0.01"\nsmoothness = 0.001\n'
                             'select = { ridge = "0,0.1", harmonics = "2..4" }\nvalidation_logs = ["other.csv"]\n'),
                 encoding="utf-8")
    f = load_recipe(p).fit
    assert f.shape == ShapeSpec(dissipative=True, monotone_from=0.0, stick_band=0.01)
    assert f.smoothness == 0.001 and f.select == {"ridge": [0.0, 0.1], "harmonics": [2, 3, 4]}
    assert [x.name for x in f.validation_logs] == ["other.csv"]
    for extra, msg in (('shape = "sticky"\n', "shape"), ('select = { colour = "1" }\n', "select"),
                       ('validation_logs = ["missing.csv"]\n', "no such file")):
        p.write_text(base.format(extra=extra), encoding="utf-8")
        with pytest.raises(ConfigError, match=msg):
            load_recipe(p)


def test_partial_fit_and_clone_keep_the_shape():
    from sklearn.base import clone

    v = RNG.uniform(-1, 1, 2000)
    y = np.sign(v) * (1 + 0.5 * np.abs(v)) + RNG.normal(0, 0.05, v.size)
    spec = ShapeSpec.parse("monotone_from=0.15,bias")
    m = FSNNRegressor(8, shape=spec, domain=[(-1.05, 1.05)])
    m.partial_fit(v[:1000, None], y[:1000]).partial_fit(v[1000:, None], y[1000:])
    full = clone(m).fit(v[:, None], y)
    assert full.shape == spec and m.constraints_.violation(m.weights_) < 1e-6
    assert np.allclose(m.weights_, full.weights_, atol=1e-6)
