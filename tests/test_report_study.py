"""The study consumes results: one load of the log for both fits, the fit on that one
dataset bit for bit what ``fit_log`` gives, and the closed-loop errors taken from the
simulation's own summary."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.model import workflow
from fsnn_toolbox.model.workflow import fit_dataset, fit_log, load_fit_data
from fsnn_toolbox.report import load_recipe
from fsnn_toolbox.report.study import run_study

WHEEL = Path(__file__).resolve().parent.parent / "datasets" / "brake_wheel.csv"
LOAD = dict(time="t_s", position="q_rad")
FIT = dict(target="tau_Nm", inputs=["velocity"], linear=["acceleration"])
OPTS = dict(n_harmonics=3, jump=["velocity"], exclude_below=0.02, exclude_transitions=0.05)


def test_fit_dataset_on_one_load_is_fit_log_bit_for_bit() -> None:
    ref = fit_log(WHEEL, **LOAD, **FIT, **OPTS)
    # the true friction rides along (for plots); it stays out of the model file
    ds = load_fit_data(WHEEL, **LOAD, **FIT, extra_columns=["friction_true_Nm"])
    res = fit_dataset(ds, **FIT, **OPTS)
    assert json.dumps(res.document, sort_keys=True) == json.dumps(ref.document, sort_keys=True)
    assert np.array_equal(res.model.weights_, ref.model.weights_)
    assert res.n_estimation == ref.n_estimation and res.n_excluded == ref.n_excluded
    assert "friction_true_Nm" in res.dataset.columns
    assert "friction_true_Nm" not in ref.dataset.columns
    assert res.dataset.column("friction_true_Nm").size == ref.dataset.column("tau_Nm").size
    # a second, different fit on the same loaded data (the study's delta-rule curve)
    delta = fit_dataset(ds, **FIT, **OPTS, method="delta", epochs=2)
    assert delta.model.method == "delta" and delta.n_estimation == ref.n_estimation


def test_fit_dataset_refuses_what_fit_log_refuses() -> None:
    from fsnn_toolbox.errors import ParameterError

    ds = load_fit_data(WHEEL, **LOAD, **FIT)
    with pytest.raises(ParameterError, match="jump column 'acceleration'"):
        fit_dataset(ds, **FIT, jump=["acceleration"])
    with pytest.raises(ParameterError, match="also an input"):
        fit_dataset(ds, target="velocity", inputs=["velocity"])


RECIPE = """
[report]
name = "once"
title = "one load"
seed = 1

[data]
path = "{path}"
time = "t_s"
position = "q_rad"
truth = "friction_true_Nm"

[fit]
target = "tau_Nm"
inputs = ["velocity"]
linear = ["acceleration"]
n_harmonics = 3
jump = ["velocity"]
exclude_below = 0.02
delta_epochs = 2
baselines = ["coulomb"]

[checks]
inertia = 0.003164
kv = 1.5
lam = 20.0
certificate = false

[closed_loop]
duration = 2.0

[[closed_loop.run]]
scenario = "paper_pd"

[[closed_loop.run]]
scenario = "paper_n2"
"""


def test_study_loads_the_log_once_and_takes_the_simulation_metrics(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    recipe = tmp_path / "once.toml"
    recipe.write_text(RECIPE.format(path=WHEEL.as_posix()), encoding="utf-8")
    calls: list[tuple[str, ...]] = []
    real = workflow.load_log

    def counting(path, **kw):  # noqa: ANN001, ANN202
        calls.append(tuple(kw.get("columns") or ()))
        return real(path, **kw)

    monkeypatch.setattr(workflow, "load_log", counting)
    study = run_study(load_recipe(recipe))
    # one load for the fit, the delta-rule curve and the plots, with the true friction
    assert calls == [("tau_Nm", "friction_true_Nm")]
    fp = study.fit
    assert fp.truth is not None and fp.truth.size == fp.y.size == len(fp.result.dataset)
    assert fp.delta.model.method == "delta"
    for rp in study.runs:
        m, s = rp.metrics, rp.result.summary
        assert m["rms_e_first"] == s["rms_e_first"] and m["rms_e_last"] == s["rms_e_last"]
        assert m["max_e"] == s["max_abs_e"]
    pd, fsnn = study.runs
    assert np.isnan(pd.metrics["fric_rmse_last"])  # PD alone has no adaptive part
    assert fsnn.metrics["fric_rmse_last"] == fsnn.result.summary["fsnn_friction_rmse_last"]
