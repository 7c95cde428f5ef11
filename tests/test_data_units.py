"""Units from the log (issue 13 part 1): suffixes, overrides, axis kind, coefficient units."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fsnn_toolbox.data import load_log
from fsnn_toolbox.data.units import (
    UNKNOWN_UNIT,
    axis_kind,
    axis_units,
    infer_units,
    ratio_unit,
    show_unit,
    unit_from_name,
)
from tests._support import fsnn
from tests.conftest import DATASETS


@pytest.mark.parametrize("name, unit", [
    ("t_s", "s"), ("qm_m", "m"), ("x_mm", "mm"), ("q_rad", "rad"), ("angle_deg", "deg"),
    ("force_N", "N"), ("tau_Nm", "N m"), ("vir_V", "V"), ("current_A", "A"),
    ("omega_rad_s", "rad/s"), ("v_m_s", "m/s"), ("acc_m_s2", "m/s^2"), ("alpha_rad_s2", "rad/s^2"),
    ("friction_true_Nm", "N m"), ("velocity", ""), ("force", ""), ("_N", ""), ("posm", ""),
])
def test_unit_from_name(name, unit):
    assert unit_from_name(name) == unit


def test_explicit_unit_wins_and_unknown_is_said():
    assert infer_units(["qm_m", "f"], {"qm_m": "mm"}) == {"qm_m": "mm", "f": ""}
    assert show_unit("") == UNKNOWN_UNIT == "unknown unit"
    assert show_unit("kg") == "kg"


def test_axis_kind_agrees_or_says_unknown():
    assert axis_kind({"q": "m", "f": "N"}, "q", "f") == "translational"
    assert axis_kind({"q": "rad", "f": "N m"}, "q", "f") == "rotational"
    assert axis_kind({"q": "m", "f": "N m"}, "q", "f") is None  # contradiction: never guess
    assert axis_kind({"q": "", "f": ""}, "q", "f") is None
    assert axis_units(None)["inertia"] == ""
    assert axis_units("translational")["inertia"] == "kg"
    assert axis_units("rotational")["damping"] == "N m s/rad"
    with pytest.raises(ValueError):
        axis_units("linear")


def test_ratio_units():
    assert ratio_unit("N", "m/s^2") == "kg"
    assert ratio_unit("N m", "rad/s^2") == "kg m^2"
    assert ratio_unit("N", "m/s") == "N s/m"
    assert ratio_unit("N m", "rad/s") == "N m s/rad"
    assert ratio_unit("V", "m/s^2") == "V/(m/s^2)"
    assert ratio_unit("", "m/s^2") == ""


def test_loader_reads_units_from_names_emps():
    ds = load_log(DATASETS / "DATA_EMPS.csv", columns=["force_N"], time="t_s", position="qm_m",
                  cutoff=100, edge=49, decimate=10)
    assert ds.units == {"t_s": "s", "qm_m": "m", "force_N": "N", "velocity": "m/s",
                        "acceleration": "m/s^2"}


def test_loader_reads_units_from_names_brake_wheel():
    ds = load_log(DATASETS / "brake_wheel.csv", columns=["tau_Nm", "omega_rad_s"], time="t_s",
                  position="q_rad", edge=10)
    assert ds.units["velocity"] == "rad/s" and ds.units["tau_Nm"] == "N m"
    assert ds.units["omega_rad_s"] == "rad/s"


def _fsnn(*args):
    return fsnn(*args)  # in process: the commands' output is tested, not the program's start


def test_fit_prints_translational_units_for_emps(tmp_path):
    out = tmp_path / "m.json"
    p = _fsnn("fit", str(DATASETS / "DATA_EMPS.csv"), "--target", "force_N", "--input", "velocity",
              "--linear", "acceleration", "--time", "t_s", "--position", "qm_m", "--cutoff", "100",
              "--edge", "49", "--decimate", "10", "--harmonics", "3", "--jump", "velocity",
              "--no-baselines", "-o", str(out))
    assert p.returncode == 0, p.stderr
    assert "linear term acceleration: 9" in p.stdout and " kg\n" in p.stdout
    assert "RMSE [N]" in p.stdout and "position RMSE [m]" in p.stdout
    assert "axis translational" in p.stdout
    import re

    assert not re.search(r"\brad\b|\bN m\b", p.stdout)
    doc = json.loads(out.read_text())
    assert doc["axis"] == "translational" and doc["units"]["velocity"] == "m/s"


def test_fit_prints_rotational_units_for_brake_wheel(tmp_path):
    out = tmp_path / "m.json"
    p = _fsnn("fit", str(DATASETS / "brake_wheel.csv"), "--target", "tau_Nm", "--input", "velocity",
              "--linear", "acceleration", "--time", "t_s", "--position", "q_rad", "--harmonics", "3",
              "--jump", "velocity", "--no-baselines", "-o", str(out))
    assert p.returncode == 0, p.stderr
    assert "kg m^2" in p.stdout and "RMSE [N m]" in p.stdout and "RMSE [rad]" in p.stdout
    assert "axis rotational" in p.stdout
    assert json.loads(out.read_text())["axis"] == "rotational"


def test_fit_says_unknown_unit_without_suffixes(tmp_path):
    rng = np.random.default_rng(0)
    v = rng.uniform(-1, 1, 400)
    f = 2 * np.sign(v) + v
    csv = tmp_path / "log.csv"
    csv.write_text("vel,f\n" + "\n".join(f"{a!r},{b!r}" for a, b in zip(v.tolist(), f.tolist())) + "\n")
    p = _fsnn("fit", str(csv), "--target", "f", "--input", "vel", "-o", str(tmp_path / "m.json"))
    assert p.returncode == 0, p.stderr
    assert "RMSE [unknown unit]" in p.stdout and "axis unknown" in p.stdout
    for wrong in ("[N]", "N m", "rad", "kg"):
        assert wrong not in p.stdout


def test_old_model_file_without_axis_is_inferred(tmp_path):
    from fsnn_toolbox.model.modelfile import _digest, load_model
    from fsnn_toolbox.model.workflow import fit_log

    r = fit_log(DATASETS / "DATA_EMPS.csv", target="force_N", inputs=["velocity"], linear=["acceleration"],
                time="t_s", position="qm_m", cutoff=100, edge=49, decimate=10, n_harmonics=2)
    doc = dict(r.document)
    doc.pop("axis")
    doc["content_sha256"] = _digest(doc)
    (tmp_path / "old.json").write_text(json.dumps(doc))
    assert load_model(tmp_path / "old.json").axis == "translational"
    doc["axis"] = "sideways"
    doc["content_sha256"] = _digest(doc)
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    from fsnn_toolbox.errors import ModelFileError

    with pytest.raises(ModelFileError, match="axis"):
        load_model(tmp_path / "bad.json")


@pytest.mark.slow
def test_check_gains_units_follow_the_axis(tmp_path):
    base = ["check-gains", "--inertia", "95", "--kv", "2000", "--lambda", "50", "--eps-bound", "5",
            "--no-certificate"]
    rot = _fsnn(*base)
    assert rot.returncode == 0 and "kg m^2" in rot.stdout and "N m s/rad" in rot.stdout
    tr = _fsnn(*base, "--axis", "translational")
    assert tr.returncode == 0, tr.stderr
    assert "J = 95 kg," in tr.stdout and "N s/m" in tr.stdout and " m/s" in tr.stdout
    import re

    assert not re.search(r"\brad\b|\bN m\b|kg m\^2", tr.stdout)
    d = json.loads(_fsnn(*base, "--axis", "translational", "--json").stdout)
    assert d["axis"] == "translational" and d["units"]["damping"] == "N s/m"


@pytest.mark.slow
def test_check_gains_reads_the_axis_from_the_model_file(tmp_path):
    out = tmp_path / "m.json"
    assert _fsnn("fit", str(DATASETS / "DATA_EMPS.csv"), "--target", "force_N", "--input", "velocity",
                 "--linear", "acceleration", "--time", "t_s", "--position", "qm_m", "--cutoff", "100",
                 "--edge", "49", "--decimate", "10", "--harmonics", "2", "--no-baselines",
                 "-o", str(out)).returncode == 0
    p = _fsnn("check-gains", "--inertia", "95", "--kv", "2000", "--lambda", "50", "--model", str(out),
              "--data", str(DATASETS / "DATA_EMPS.csv"), "--no-certificate", "--json")
    assert p.returncode in (0, 3), p.stderr
    d = json.loads(p.stdout)
    assert d["axis"] == "translational" and d["units"]["inertia"] == "kg"
    assert all("rad" not in c["unit"] for c in d["checks"])


def test_translate_units_unknown_axis_never_guesses():
    from fsnn_toolbox.data.units import translate_units

    t = translate_units("J = 2 kg m^2, |e| <= 0.1 rad, lambda = 3 1/s", None)
    assert t == "J = 2 unknown unit, |e| <= 0.1 unknown unit, lambda = 3 1/s"


@pytest.mark.slow
def test_simulate_json_carries_units():
    d = json.loads(_fsnn("simulate", "paper_pd", "--json").stdout)
    assert d["axis"] == "rotational" and d["units"]["position"] == "rad" and d["units"]["force"] == "N m"
