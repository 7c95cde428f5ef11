"""Stick/slip transitions: detection, the samples around them, and what excluding them does
to the inertia estimate of the shipped brake wheel."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox import fit_log
from fsnn_toolbox.cli import main
from fsnn_toolbox.data import exclude_transitions, find_transitions, load_log
from fsnn_toolbox.data.transitions import near_transitions
from fsnn_toolbox.errors import DatasetError, ParameterError

ROOT = Path(__file__).resolve().parents[1]
LOG = ROOT / "datasets" / "brake_wheel.csv"
J_TRUE = json.loads((ROOT / "datasets" / "brake_wheel_params.json").read_text())["inertia_kg_m2"]
# cutoff fs/20 = 50 Hz: the shipped log's position is a 17-bit encoder's, and at the default
# fs/10 the quantisation noise of the second derivative biases J low by errors-in-variables
# (measured -11.5 % without the transitions); the reference's top tone is 0.75 Hz
FIT = dict(target="tau_Nm", inputs=["velocity"], linear=["acceleration"], time="t_s",
           position="q_rad", cutoff=50.0, n_harmonics=5, form="tensor", jump=["velocity"],
           jump_kind="stribeck")


def test_transitions_of_a_known_stick_pattern() -> None:
    t = np.arange(1000) * 1e-3
    v = np.sin(2 * np.pi * t)             # moving, with two zero crossings
    v[200:300] = 0.0                      # a stuck stretch
    tr = find_transitions(t, v, stick_velocity=0.05)
    # entering and leaving the stuck stretch, and each crossing through the band
    brute = np.flatnonzero(np.diff((np.abs(v) < 0.05).astype(int))) + 1
    assert tr.index.tolist() == brute.tolist()
    assert 200 in tr.index.tolist() or 199 in tr.index.tolist()
    assert np.all(np.diff(tr.times) > 0) and tr.stick_velocity == 0.05
    # the default band is 2 % of max |v|
    assert find_transitions(t, v).stick_velocity == pytest.approx(0.02 * np.max(np.abs(v)))


def test_near_transitions_matches_brute_force() -> None:
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 10, 3000))
    times = np.sort(rng.uniform(0, 10, 17))
    for w in (0.0, 0.01, 0.2):
        brute = np.min(np.abs(t[:, None] - times[None, :]), axis=1) <= w
        assert np.array_equal(near_transitions(t, times, w), brute)
    assert not near_transitions(t, [], 1.0).any()


def test_bad_input_is_refused(tmp_path: Path) -> None:
    ds = load_log(LOG, columns=["tau_Nm"], time="t_s", position="q_rad")
    with pytest.raises(ParameterError, match="'seconds' parameter of exclude_transitions"):
        exclude_transitions(ds, -1.0)
    with pytest.raises(ParameterError, match="stick_velocity"):
        exclude_transitions(ds, 0.05, stick_velocity=0.0)
    with pytest.raises(DatasetError, match="would drop all"):
        exclude_transitions(ds, 100.0)
    no_time = tmp_path / "x.csv"
    no_time.write_text("v,f\n" + "\n".join(f"{np.sin(i / 9):.4f},{i}" for i in range(200)) + "\n")
    ds2 = load_log(no_time, columns=["v", "f"])
    with pytest.raises(DatasetError, match="needs a time column"):
        exclude_transitions(ds2, 0.05, column="v")
    with pytest.raises(ParameterError, match="only used with exclude_transitions"):
        fit_log(LOG, **FIT, stick_velocity=0.01)


def test_brake_wheel_inertia_within_2_percent_without_the_transitions() -> None:
    with_them = fit_log(LOG, **FIT)
    without = fit_log(LOG, **FIT, exclude_transitions=0.05)
    j0 = with_them.model.linear_coef_[0] / J_TRUE - 1
    j1 = without.model.linear_coef_[0] / J_TRUE - 1
    assert j0 > 0.2                         # +89 % with the transitions in the regression
    assert abs(j1) < 0.02                   # within 2 % without them (measured +0.33 %)
    assert without.n_transitions == 59      # the periodic log (48 on the earlier one)
    assert without.n_excluded_transitions == without.n_excluded > 0
    assert without.document["data"]["exclude_transitions"] == 0.05
    assert len(without.dataset) == len(with_them.dataset) - without.n_excluded_transitions


def test_cli_exclude_transitions(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["fit", str(LOG), "--time", "t_s", "--position", "q_rad", "--target", "tau_Nm",
            "--cutoff", "50", "--input", "velocity", "--linear", "acceleration", "--harmonics", "5", "--form",
            "tensor", "--jump", "velocity", "--jump-kind", "stribeck", "-o",
            str(tmp_path / "m.json")]
    assert main([*args, "--exclude-transitions", "0.05", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_transitions"] == 59 and d["n_excluded_transitions"] > 0
    assert abs(d["linear"]["acceleration"] / J_TRUE - 1) < 0.02
    assert main([*args, "--exclude-transitions", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "within +-0.05 s of 59 stick/slip transitions" in out
    assert main([*args, "--exclude-transitions", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "seconds" in err
