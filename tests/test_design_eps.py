"""eps_N: from residuals (max, quantile, bootstrap CI), from a model file, and the CasADi
supremum over a velocity domain with the jump at 0 handled explicitly."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fsnn_toolbox.design import eps_from_model, eps_from_residuals, eps_sup, weight_bound
from fsnn_toolbox.errors import DatasetError, ParameterError


def test_residuals_max_quantile_and_ci():
    rng = np.random.default_rng(0)
    r = rng.normal(0, 1.0, 5000)
    e = eps_from_residuals(r, quantile=0.99, n_boot=400, seed=1)
    assert e.eps_bound == pytest.approx(np.abs(r).max())
    assert e.quantile == pytest.approx(np.quantile(np.abs(r), 0.99))
    # |N(0,1)| 99 % quantile = 2.5758; the 95 % interval covers it and brackets the estimate
    assert e.ci_low < e.quantile < e.ci_high
    assert e.ci_low < 2.5758 < e.ci_high
    assert e.ci_high - e.ci_low < 0.3
    again = eps_from_residuals(r, quantile=0.99, n_boot=400, seed=1)
    assert (again.ci_low, again.ci_high) == (e.ci_low, e.ci_high)


@pytest.mark.parametrize("bad,match", [([], "residuals"), ([1.0, np.nan], "residuals")])
def test_residuals_bad(bad, match):
    with pytest.raises(ParameterError, match=match):
        eps_from_residuals(bad)
    with pytest.raises(ParameterError, match="quantile"):
        eps_from_residuals([1.0, 2.0], quantile=1.0)


def _fit(jump=()):
    from fsnn_toolbox.model import FSNNRegressor

    v = np.linspace(-2, 2, 4001)
    F = lambda x: 10 * np.sign(x) + 0.5 * x  # noqa: E731
    m = FSNNRegressor(5, jump=jump).fit(v[:, None], F(v))
    return m, F


def test_sup_continuous_basis_hits_the_gibbs_floor():
    m, F = _fit()
    e = eps_sup(F, m.basis_, m.weights_, domain=(-2.0, 2.0))
    grid = np.linspace(-2, 2, 400001)
    brute = np.abs(F(grid) - m.predict(grid[:, None])).max()
    assert e.jump == pytest.approx(20.0, rel=1e-6)
    assert e.gibbs_floor == pytest.approx(10.0, rel=1e-3)
    # no continuous fit gets below half the jump, and the sup found is at least the grid's
    assert e.eps_bound >= e.gibbs_floor * (1 - 1e-6)
    assert e.eps_bound >= brute * (1 - 1e-9)
    assert abs(e.argmax) < 1e-6
    assert e.w_bound == pytest.approx(weight_bound(m.weights_))


@pytest.mark.slow
def test_sup_with_jump_neuron_is_smooth_sup_found_by_ipopt():
    m, F = _fit(jump=(0,))
    e = eps_sup(F, m.basis_, m.weights_, domain=(-2.0, 2.0))
    grid = np.linspace(-2, 2, 400001)
    brute = np.abs(F(grid) - m.predict(grid[:, None])).max()
    assert e.gibbs_floor < 0.1       # the sign neuron models the jump
    assert e.eps_bound == pytest.approx(brute, rel=1e-6)
    assert set(e.sides) == {"negative", "positive"}


def test_sup_one_sided_domain_and_bad_basis():
    m, F = _fit(jump=(0,))
    e = eps_sup(F, m.basis_, m.weights_, domain=(0.5, 2.0))
    assert set(e.sides) == {"positive"} and math.isnan(e.jump)
    from fsnn_toolbox.model import FourierBasis

    b2 = FourierBasis((1, 1), ((-1, 1), (-1, 1)), (3.0, 3.0))
    with pytest.raises(ParameterError, match="basis"):
        eps_sup(F, b2, np.zeros(b2.n_neurons))
    with pytest.raises(ParameterError, match="weights"):
        eps_sup(F, m.basis_, np.zeros(3))


def test_from_model_file(tmp_path):
    from fsnn_toolbox.model.workflow import fit_log

    rng = np.random.default_rng(5)
    v = rng.uniform(-1, 1, 3000)
    y = 2.0 * np.tanh(v / 0.1) + 0.3 * v + rng.normal(0, 0.05, v.size)
    csv = tmp_path / "log.csv"
    csv.write_text("velocity,torque\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(v, y)) + "\n")
    res = fit_log(csv, target="torque", inputs=["velocity"], n_harmonics=5)
    res.save(tmp_path / "m.json")
    e = eps_from_model(tmp_path / "m.json", csv, n_boot=200)
    pred = json.loads((tmp_path / "m.json").read_text())
    assert e.source == "residuals"
    assert e.w_bound == pytest.approx(np.linalg.norm(pred["weights"]))
    assert e.details["phi_norm_sq"] == pytest.approx(6.0)
    assert e.eps_bound >= e.quantile >= 0
    direct = np.abs(y - res.model.predict(v[:, None])).max()
    assert e.eps_bound == pytest.approx(direct, rel=1e-12)
    assert e.n_samples == v.size
    # a log without the target column is a clear error
    bad = tmp_path / "nolabel.csv"
    bad.write_text("velocity\n" + "\n".join(repr(float(a)) for a in v) + "\n")
    with pytest.raises(DatasetError, match="torque"):
        eps_from_model(tmp_path / "m.json", bad)


@pytest.mark.slow
def test_sup_takes_a_sim_friction_model():
    from fsnn_toolbox.model import FSNNRegressor
    from fsnn_toolbox.sim import Stribeck

    fr = Stribeck(fc=2.0, fs=3.0, vs=0.1, fv=0.2)
    v = np.linspace(-1, 1, 4001)
    m = FSNNRegressor(6, jump=(0,)).fit(v[:, None], fr(v))
    e = eps_sup(fr, m.basis_, m.weights_, domain=(-1.0, 1.0))
    grid = np.linspace(-1, 1, 200001)
    brute = np.abs(fr(grid) - m.predict(grid[:, None])).max()
    assert e.jump == pytest.approx(6.0, rel=1e-6)
    assert e.eps_bound >= brute * (1 - 1e-9)
    assert e.eps_bound <= brute * (1 + 1e-3) + 1e-9
