"""Identifiability: a basis the data cannot determine is stated as its dimension with the
reason (fit result, CLI, model file), not warned about."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox import FSNNRegressor, fit_log
from fsnn_toolbox.cli import main
from fsnn_toolbox.model.identify import identifiability


def _circle(n: int = 4001) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 40.0, n)
    X = np.column_stack([0.5 * np.sin(t), 0.5 * np.cos(t)])   # (q_d, q_d') of q_d = 0.5 sin t
    return X, 10.0 * np.sign(X[:, 1])


def _circle_log(folder: Path) -> Path:
    X, y = _circle()
    t = np.linspace(0.0, 40.0, X.shape[0])
    p = folder / "circle.csv"
    rows = "\n".join(f"{a!r},{b!r},{c!r},{d!r}" for a, b, c, d in zip(t.tolist(), X[:, 0].tolist(), X[:, 1].tolist(), y.tolist()))
    p.write_text("t,q_d,q_d_dot,friction\n" + rows + "\n", encoding="utf-8")
    return p


@pytest.mark.slow
def test_product_basis_on_the_reference_circle() -> None:
    X, y = _circle()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = FSNNRegressor(5, form="product").fit(X, y)
    ident = identifiability(m.basis_, X)
    assert (ident.dimension, ident.n_parameters) == (48, 101)
    assert ident.condition_number > 1e15 and not ident.determined
    assert "inputs are dependent" in ident.reason and "circle" in ident.reason
    assert ident.dimension == m.lstsq_info_.rank        # the solver kept the same directions
    assert "48 of 101" in ident.summary()
    # the same data fills a one-input basis: every weight determined
    m1 = FSNNRegressor(5).fit(X[:, 1:], y)
    one = identifiability(m1.basis_, X[:, 1:])
    assert one.determined and one.reason == "" and one.dimension == 11


def test_an_input_with_too_few_values_is_named() -> None:
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.choice([-1.0, 0.0, 1.0], 3000), rng.uniform(-1, 1, 3000)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = FSNNRegressor(4, form="tensor", input_names=["a", "b"]).fit(X, X[:, 1])
    ident = identifiability(m.basis_, X)
    assert not ident.determined and ident.reason.startswith("input 'a' alone determines only 3")


def test_fit_log_states_it_once_without_warning(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    log = _circle_log(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no IllConditionedWarning storm
        res = fit_log(log, target="friction", inputs=["q_d", "q_d_dot"], n_harmonics=5)
    assert (res.identifiability.dimension, res.identifiability.n_parameters) == (48, 101)
    d = res.to_dict()
    assert d["identifiability"]["dimension"] == 48 and d["identifiability"]["reason"]
    assert res.document["metrics"]["identifiability"]["dimension"] == 48
    out = tmp_path / "m.json"
    assert main(["fit", str(log), "--target", "friction", "--input", "q_d", "--input", "q_d_dot",
                 "--harmonics", "5", "-o", str(out)]) == 0
    cap = capsys.readouterr()
    assert "identifiability: the data determines 48 of 101 weight directions" in cap.out
    assert "IllConditionedWarning" not in cap.err
    assert json.loads(out.read_text())["metrics"]["identifiability"]["determined"] is False
