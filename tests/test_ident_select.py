"""Issue 23 part 4: hyperparameters by blocked cross-validation on the estimation part only,
scores on logs the fit never saw, fsnn compare on several logs, and the shaped simulation
criterion (every iterate keeps the shape)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.errors import ParameterError
from fsnn_toolbox.ident import identify_log, parse_select, select_hyperparameters, validate_on_logs
from fsnn_toolbox.model.shape import ShapeSpec
from tests.test_ident import FIT, _synthetic_log


@pytest.fixture(scope="module")
def axis_log(tmp_path_factory):
    return _synthetic_log(tmp_path_factory.mktemp("sel") / "axis.csv", seconds=10.0, fs=400.0)


def test_parse_select():
    assert parse_select(["harmonics=2..4", "ridge=0,1e-2"]) == {"harmonics": [2, 3, 4], "ridge": [0.0, 0.01]}
    for bad in ("harmonics", "colour=1", "ridge=a,b", "harmonics=0..2", "ridge=-1", "period_fraction=1.5"):
        with pytest.raises(ParameterError, match="--select"):
            parse_select([bad])


def test_selection_never_reads_the_held_back_part(axis_log, tmp_path):
    cand = {"harmonics": [2, 3, 5], "ridge": [0.0, 1.0]}
    a = select_hyperparameters(axis_log, cand, criterion="simulation", n_folds=4, **FIT)
    # the same log with the force of every row after the estimation part's last time (the 80 %
    # boundary of the loaded rows) replaced by nonsense gives the same choice (the position is
    # left alone: the derivative filter is zero-phase, so it reaches a few samples across the
    # split either way)
    lines = axis_log.read_text().splitlines()
    t_end = a.estimation_span[1]
    held = [k for k, ln in enumerate(lines[1:], 1) if float(ln.split(",")[0]) > t_end]
    assert held and held == list(range(held[0], len(lines)))
    keep = lines[: held[0]]
    rng = np.random.default_rng(0)
    rest = [",".join(ln.split(",")[:2]) + f",{100 * rng.normal():.6f}" for ln in lines[held[0]:]]
    other = tmp_path / "scrambled.csv"
    other.write_text("\n".join(keep + rest) + "\n")
    b = select_hyperparameters(other, cand, criterion="simulation", n_folds=4, **FIT)
    assert a.best == b.best
    assert [r["score"] for r in a.table] == pytest.approx([r["score"] for r in b.table], rel=1e-6)
    assert a.estimation_span[1] < 0.8 * 10.0
    assert len(a.table) == 6 and all(len(r["folds"]) == 4 for r in a.table)
    # the scores differ between candidates (a selection that can choose)
    assert len({round(r["score"], 12) for r in a.table}) > 1
    assert "selected" in a.summary()


def test_selection_by_equation_error_prefers_enough_harmonics(tmp_path):
    rng = np.random.default_rng(2)
    v = rng.uniform(-1, 1, 1500)
    f = np.sign(v) + 0.8 * np.sin(4 * v) + rng.normal(0, 0.02, v.size)
    log = tmp_path / "s.csv"
    log.write_text("velocity,force_N\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(v, f)) + "\n")
    r = select_hyperparameters(log, {"harmonics": [1, 2, 6]}, criterion="equation", target="force_N",
                               inputs=["velocity"], jump=["velocity"])
    assert r.best == {"n_harmonics": 6}
    scores = {row["harmonics"]: row["score"] for row in r.table}
    assert scores[1] > 2 * scores[6]


def test_validate_on_other_logs_scores_both_criteria(axis_log, tmp_path):
    other = _synthetic_log(tmp_path / "other.csv", seconds=6.0, fs=400.0, noise=1e-5, seed=3)
    res = identify_log(axis_log, n_harmonics=3, **FIT)
    path = tmp_path / "m.json"
    res.save(path)
    rows = validate_on_logs(path, [other])
    assert rows[0]["simulation"]["fit_percent"] > 80  # the same axis, another drive
    assert rows[0]["one_step"]["n"] > 100
    assert set(rows[0]["outside_domain_fraction"]) == {"logged", "simulated"}


def test_compare_takes_several_logs(axis_log, tmp_path, capsys):
    from fsnn_toolbox.cli import main

    other = _synthetic_log(tmp_path / "other.csv", seconds=6.0, fs=400.0, seed=4)
    res = identify_log(axis_log, n_harmonics=3, **FIT)
    path = tmp_path / "m.json"
    res.save(path)
    assert main(["compare", str(path), str(axis_log), str(other), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [x["data"] for x in out["logs"]] == [str(axis_log), str(other)]
    assert all("outside_domain_fraction" in x for x in out["logs"])
    assert main(["compare", str(path), str(axis_log), str(other), "-o", str(tmp_path / "x.csv")]) == 2


def test_shaped_simulation_criterion_keeps_the_shape(axis_log):
    spec = ShapeSpec.parse("physical")
    ls = identify_log(axis_log, n_harmonics=4, shape=spec, period_fraction=0.5, baselines=False, **FIT)
    oe = identify_log(axis_log, n_harmonics=4, shape=spec, period_fraction=0.5, baselines=False,
                      criterion="simulation", oe_max_nfev=12, **FIT)
    c = oe.fit.model.constraints_
    assert c.violation(oe.fit.model.weights_) < 1e-6
    assert not np.array_equal(oe.fit.model.weights_, ls.fit.model.weights_)  # it did refine
    info = oe.models[0].oe
    # the least-squares start is not the simulation optimum: the refinement must lower the
    # criterion, not merely keep it (measured 5.83e-5 -> 1.30e-5, a factor 4.5)
    assert info.cost_end < 0.5 * info.cost_start


BRAKE = Path(__file__).resolve().parents[1] / "datasets" / "brake_wheel.csv"
TWO_STAGE = dict(target="tau_Nm", inputs=["velocity"], linear=["acceleration"], time="t_s",
                 position="q_rad", cutoff=50.0, form="tensor", jump=["velocity"], jump_kind="stribeck",
                 exclude_transitions=0.05, stick_band="events", curve_input="omega_rad_s")


@pytest.mark.slow
def test_selection_with_the_two_stage_fit_never_sees_the_held_back_part(tmp_path):
    """--select with exclude_transitions and stick_band: each fold is the whole two-stage fit
    with the block held out; the held-back part's torque (after the estimation part's end) can
    be replaced by noise without changing a score (its motion stays: the exclusions and the
    80 % split count the rows the motion decides)."""
    from fsnn_toolbox.ident.select import default_criterion

    assert default_criterion("t_s", "q_rad", ["acceleration"], "events") == "equation"
    cand = {"harmonics": [2, 5]}
    a = select_hyperparameters(BRAKE, cand, criterion="equation", n_folds=3, **TWO_STAGE)
    assert a.best["n_harmonics"] in (2, 5) and len(a.table) == 2
    assert all(len(r["folds"]) == 3 and all(math.isfinite(x) for x in r["folds"]) for r in a.table)
    assert a.table[0]["score"] != a.table[1]["score"]
    t_end = a.estimation_span[1]
    assert t_end < 0.8 * 25.0
    lines = BRAKE.read_text().splitlines()
    t = np.array([float(ln.split(",", 1)[0]) for ln in lines[1:]])
    # the torque (and the true friction) after the estimation part's end replaced by noise
    first = 1 + int(np.searchsorted(t, t_end, side="right"))
    rng = np.random.default_rng(1)
    rest = [",".join(lines[i].split(",")[:3]) + f",{rng.normal():.6f},{rng.normal():.6f}"
            for i in range(first, len(lines))]
    other = tmp_path / "scrambled.csv"
    other.write_text("\n".join(lines[:first] + rest) + "\n")
    b = select_hyperparameters(other, cand, criterion="equation", n_folds=3, **TWO_STAGE)
    assert b.estimation_span == a.estimation_span
    assert [r["score"] for r in a.table] == pytest.approx([r["score"] for r in b.table], rel=1e-6)


def test_holdout_leaves_a_block_out_of_both_stages():
    from fsnn_toolbox.model.workflow import fit_dataset, load_fit_data

    kw = {k: v for k, v in TWO_STAGE.items() if k not in ("time", "position", "cutoff")}
    ds = load_fit_data(BRAKE, target="tau_Nm", inputs=["velocity"], linear=["acceleration"], time="t_s",
                       position="q_rad", cutoff=50.0, extra_columns=["omega_rad_s"])
    kw["n_harmonics"] = 3
    whole = fit_dataset(ds, **kw)
    part = fit_dataset(ds, **kw, holdout=(2.0, 8.0))
    assert part.n_estimation < whole.n_estimation
    assert part.stages["inertia"]["rows"] < whole.stages["inertia"]["rows"]
    assert part.stick_band.n_plus + part.stick_band.n_minus < whole.stick_band.n_plus + whole.stick_band.n_minus
    assert part.n_validation == whole.n_validation
    assert part.model.linear_coef_[0] != whole.model.linear_coef_[0]
    with pytest.raises(ParameterError, match="holdout"):
        fit_dataset(ds, **kw, holdout=(3.0, 1.0))
