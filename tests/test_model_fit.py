"""FSNNRegressor: least squares, delta rule and its bounds, partial_fit, linear terms."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fsnn_toolbox.errors import DivergenceError, IllConditionedWarning, NotFittedError, ParameterError
from fsnn_toolbox.model import FourierBasis, FSNNRegressor, learning_rate_bounds
from fsnn_toolbox.model.delta import run_delta_rule


def _data(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(n, 2))
    y = np.sin(2 * X[:, 0]) * np.cos(X[:, 1]) + 0.3 * X[:, 1] ** 2 + 0.01 * rng.normal(size=n)
    return X, y


def test_lstsq_matches_numpy_lstsq():
    X, y = _data()
    m = FSNNRegressor(3, form="tensor").fit(X, y)
    P = m.basis_.evaluate(X)
    w_ref = np.linalg.lstsq(P, y, rcond=None)[0]
    assert np.linalg.norm(m.weights_ - w_ref) / np.linalg.norm(w_ref) < 1e-8
    assert m.lstsq_info_.solver == "cholesky"
    assert m.lstsq_info_.condition_number < 1e8


def test_exact_data_recovers_weights():
    X, _ = _data(seed=3)
    b = FourierBasis.from_data(X, 2)
    w = np.random.default_rng(4).normal(size=b.n_neurons)
    y = b.evaluate(X) @ w
    m = FSNNRegressor(2).fit(X, y)
    np.testing.assert_allclose(m.weights_, w, rtol=1e-9, atol=1e-10)


def test_half_period_basis_is_detected_and_handled():
    # inputs covering half a period: cos(n t) nearly collinear, Gram matrix singular
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, size=(20000, 2))
    y = np.tanh(3 * X[:, 0]) + X[:, 1]
    m = FSNNRegressor(5, period_fraction=0.25)
    with pytest.warns(IllConditionedWarning, match=r"condition number \d"):
        m.fit(X, y)
    assert m.lstsq_info_.solver == "truncated-eigh"
    assert m.lstsq_info_.rank < m.basis_.n_neurons
    assert np.all(np.isfinite(m.weights_))
    assert m.score(X, y) > 0.99


def test_semi_parametric_linear_term_recovers_mass():
    rng = np.random.default_rng(1)
    v = rng.uniform(-1, 1, 5000)
    a = rng.normal(size=5000)
    y = 95.0 * a + 20 * np.sign(v) + 20 * v + rng.normal(size=5000)
    m = FSNNRegressor(4, n_linear=1, jump=[0]).fit(np.c_[v, a], y)
    assert m.linear_coef_[0] == pytest.approx(95.0, rel=1e-3)
    eff = m.jump_effect_
    assert eff["rmse_with_jump"] < 0.5 * eff["rmse_without_jump"]


def test_stribeck_velocity_is_fitted():
    v = np.linspace(-1, 1, 4001)
    y = (1.0 + 0.5 * np.exp(-((v / 0.05) ** 2))) * np.sign(v) + 0.2 * v
    m = FSNNRegressor(3, jump=[0], jump_kind="stribeck").fit(v[:, None], y)
    assert m.basis_.stribeck_velocity[0] == pytest.approx(0.05, rel=0.2)


def _delta_problem():
    rng = np.random.default_rng(7)
    X = rng.uniform(-1, 1, size=(3000, 2))
    b = FourierBasis.from_data(X, 2)
    y = b.evaluate(X) @ rng.normal(size=b.n_neurons)
    return b, X, y


def test_delta_rule_5_percent_below_bound_converges():
    b, X, y = _delta_problem()
    eta_max = learning_rate_bounds(b).eta_max_sample
    assert eta_max == pytest.approx(2 / 5)
    res = run_delta_rule(b, X, np.zeros((len(y), 0)), y, np.zeros(b.n_neurons), 0.95 * eta_max, epochs=30)
    h = res.loss_history
    assert h[-1] < 1e-3 * h[0]
    assert all(np.isfinite(h))


def test_delta_rule_5_percent_above_bound_diverges():
    b, X, y = _delta_problem()
    eta_max = learning_rate_bounds(b).eta_max_sample
    with pytest.raises(DivergenceError, match="diverged in epoch"):
        run_delta_rule(b, X, np.zeros((len(y), 0)), y, np.zeros(b.n_neurons), 1.05 * eta_max, epochs=30)


def test_delta_fit_default_rate_is_quarter_of_max_and_close_to_lstsq():
    X, y = _data()
    d = FSNNRegressor(2, form="tensor", method="delta", epochs=100, tol=1e-9).fit(X, y)
    assert d.learning_rate_ == pytest.approx(0.25 * 2 / 9)
    ls = FSNNRegressor(2, form="tensor").fit(X, y)
    assert ls.score(X, y) > 0.99
    # a constant-rate delta rule ends in a noise ball around the least-squares weights
    assert d.score(X, y) == pytest.approx(ls.score(X, y), abs=5e-3)
    assert len(d.loss_history_) == d.n_iter_ >= 2


def test_delta_rule_is_deterministic():
    X, y = _data()
    a = FSNNRegressor(2, method="delta", epochs=3, random_state=11).fit(X, y)
    b = FSNNRegressor(2, method="delta", epochs=3, random_state=11).fit(X, y)
    assert a.weights_.tobytes() == b.weights_.tobytes()


@settings(max_examples=25, deadline=None)
@given(st.floats(0.01, 0.999), st.integers(0, 2**31 - 1))
def test_property_update_below_bound_never_increases_sample_error(frac, seed):
    # a posteriori error on the same sample: e+ = (1 - eta ||phi||^2) e
    rng = np.random.default_rng(seed)
    b = FourierBasis((2, 3), ((-1.0, 1.0),) * 2, (2.0, 2.0))
    x = rng.uniform(-1, 1, size=(1, 2))
    y = rng.normal(size=1) * 10
    w = rng.normal(size=b.n_neurons)
    eta = frac * learning_rate_bounds(b).eta_max_sample
    phi = b.evaluate(x)[0]
    e0 = y[0] - w @ phi
    run_delta_rule(b, x, np.zeros((1, 0)), y, w, eta, epochs=1, shuffle=False)
    e1 = y[0] - w @ phi
    assert abs(e1) <= abs(e0) * (1 + 1e-9) + 1e-12


def test_partial_fit_lstsq_equals_fit():
    X, y = _data()
    dom = [(-1.05, 1.05), (-1.05, 1.05)]
    full = FSNNRegressor(3, domain=dom).fit(X, y)
    inc = FSNNRegressor(3, domain=dom)
    for k in range(0, len(y), 1000):
        inc.partial_fit(X[k : k + 1000], y[k : k + 1000])
    np.testing.assert_allclose(inc.weights_, full.weights_, rtol=1e-9, atol=1e-12)


def test_partial_fit_delta_keeps_learning():
    X, y = _data()
    m = FSNNRegressor(2, method="delta", domain=[(-1.05, 1.05)] * 2)
    m.partial_fit(X[:2000], y[:2000])
    s1 = m.score(X, y)
    for _ in range(5):
        m.partial_fit(X[2000:], y[2000:])
    assert m.score(X, y) > s1


def test_unfitted_and_bad_params():
    with pytest.raises(NotFittedError):
        FSNNRegressor().predict(np.zeros((2, 1)))
    with pytest.raises(ParameterError, match="The 'n_linear' parameter of FSNNRegressor must be"):
        FSNNRegressor(n_linear=-1).fit(np.zeros((4, 1)) + np.arange(4)[:, None], np.arange(4.0))
    with pytest.raises(ParameterError, match="method"):
        FSNNRegressor(method="adam").fit(np.arange(4.0)[:, None], np.arange(4.0))
    with pytest.raises(ParameterError, match="NaN"):
        FSNNRegressor().fit(np.array([[0.0], [np.nan]]), np.zeros(2))
    with pytest.raises(ValueError, match="Invalid parameter"):
        FSNNRegressor().set_params(n_harmonic=3)


def test_lr_bounds_with_data():
    X, y = _data()
    b = FourierBasis.from_data(X, 2)
    lb = learning_rate_bounds(b, X)
    assert lb.eta_max_trace == pytest.approx(lb.eta_max_sample, rel=1e-12)  # tr R = ||phi||^2
    assert lb.eta_max_mean >= lb.eta_max_trace
    assert lb.lambda_min > 0
    assert lb.convergence_samples(0.1) == pytest.approx(1 / (0.1 * lb.lambda_min))


def test_predict_chunks_bigger_than_one_chunk():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, size=(70000, 1))
    m = FSNNRegressor(2).fit(X, np.sin(X[:, 0]))
    direct = m.basis_.evaluate(X) @ m.weights_
    np.testing.assert_allclose(m.predict(X), direct, rtol=1e-13, atol=1e-14)


@pytest.mark.slow
def test_sklearn_check_estimator_clean_with_default_parameters():
    sk = pytest.importorskip("sklearn.utils.estimator_checks")
    with warnings.catch_warnings():
        # the checks fit 65 neurons on 20 random rows: the toolbox rightly says so
        warnings.simplefilter("ignore", IllConditionedWarning)
        results = sk.check_estimator(FSNNRegressor(), on_fail=None)
    failed = [f"{r['check_name']}: {r['exception']}" for r in results if r["status"] == "failed"]
    assert not failed, failed
    assert sum(r["status"] == "passed" for r in results) >= 45


def test_sklearn_types_html_repr_and_not_fitted_error():
    from sklearn.base import BaseEstimator, RegressorMixin, is_regressor
    from sklearn.exceptions import NotFittedError as SkNotFitted

    est = FSNNRegressor(n_harmonics=3, ridge=1e-6)
    assert isinstance(est, BaseEstimator) and isinstance(est, RegressorMixin) and is_regressor(est)
    assert "FSNNRegressor" in est._repr_html_()
    assert repr(est) == "FSNNRegressor(n_harmonics=3, ridge=1e-06)"
    assert NotFittedError is SkNotFitted
    with pytest.raises(SkNotFitted, match="not fitted yet"):
        est.predict(np.zeros((2, 1)))
    with pytest.raises(SkNotFitted):
        est.get_feature_names_out()


def test_get_feature_names_out_names_every_weight():
    import pandas as pd

    v = np.linspace(-1, 1, 200)
    X = pd.DataFrame({"v": v, "a": np.cos(3 * v)})
    m = FSNNRegressor(2, n_linear=1, jump=["v"]).fit(X, np.sin(2 * v) + 0.5 * np.sign(v) + 2 * X["a"])
    names = m.get_feature_names_out()
    assert names.tolist() == ["1", "cos(1w*v)", "sin(1w*v)", "cos(2w*v)", "sin(2w*v)", "sign(v)", "a"]
    assert names.shape == m.weights_.shape
    assert m.weights_[-1] == pytest.approx(2.0, rel=1e-6)
    assert m.get_feature_names_out(["v", "a"]).tolist() == names.tolist()
    with pytest.raises(ValueError, match="feature_names_in_"):
        m.get_feature_names_out(["speed", "a"])
    with pytest.raises(ValueError, match="length"):
        m.get_feature_names_out(["v"])
    # without column names: x1, x2 ... and renaming works
    m2 = FSNNRegressor(1).fit(np.c_[v, v**2], v)
    assert m2.get_feature_names_out().tolist()[:3] == ["1", "cos(1w*x1)*cos(1w*x2)", "cos(1w*x1)*sin(1w*x2)"]
    assert "cos(1w*p)*cos(1w*s)" in m2.get_feature_names_out(["p", "s"]).tolist()


@pytest.mark.slow
def test_auto_harmonics_keep_two_for_few_inputs_and_drop_to_one_for_many():
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, size=(300, 7))
    y = X.sum(axis=1)
    assert FSNNRegressor().fit(X[:, :1], y).n_harmonics_ == (2,)
    # 1 + 4^6 = 4097 neurons on 300 rows: underdetermined, the ridge keeps it well posed
    assert FSNNRegressor(ridge=1e-3).fit(X[:, :6], y).n_harmonics_ == (2,) * 6
    assert FSNNRegressor(ridge=1e-3).fit(X, y).n_harmonics_ == (1,) * 7
    assert FSNNRegressor(form="tensor", ridge=1e-3).fit(X[:, :6], y).n_harmonics_ == (1,) * 6
    with pytest.raises(ParameterError, match="n_harmonics"):
        FSNNRegressor(n_harmonics="many").fit(X[:, :1], y)
    # an explicit value wins, and the default gives the same bits as an explicit 2
    a = FSNNRegressor().fit(X[:, :2], y)
    b = FSNNRegressor(2).fit(X[:, :2], y)
    assert np.array_equal(a.weights_, b.weights_)


def test_math_basis_constant():
    assert math.isclose(FourierBasis.from_data(np.c_[[0.0, 1.0]], 5).phi_norm_sq, 6.0)
