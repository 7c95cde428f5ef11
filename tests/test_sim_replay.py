"""Replay validation (issue 14 part 5): the logged run's loop simulated and compared with
the measured force and position, and the EMPS estimation run replayed with the fitted FSNN
plant against the published IDIM model."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.sim import scenario_from_dict, simulate
from tests._support import toml_text as _toml

ROOT = Path(__file__).resolve().parents[1]
EMPS = ROOT / "datasets" / "DATA_EMPS.csv"
KP, KV, GTAU = 160.18, 243.45, 35.15065188


def _machine(inertia: float = 0.05, fc: float = 2.0) -> dict:
    return {
        "plant": {"inertia": inertia},
        "friction": {"model": "tanh", "fc": fc, "vt": 0.05, "fv": 0.5},
        "controller": {"kind": "cascade", "kp": 20.0, "kv": 2.0, "gain": 1.0},
        "time": {"duration": 3.0, "step": 1e-3, "log_interval": 1e-3, "mode": "sampled",
                 "sample_period": 1e-3},
        "metrics": {"first_window": 1.0, "last_window": 1.0},
    }


@pytest.fixture(scope="module")
def machine_log(tmp_path_factory) -> Path:
    """A 'measured' log: the machine's own loop, run once (reference, force, position)."""
    d = _machine()
    d["reference"] = {"kind": "sine", "amplitude": 0.4, "frequency": 1.0}
    res = simulate(scenario_from_dict(d))
    p = tmp_path_factory.mktemp("replay") / "machine.csv"
    rows = [f"{float(a)!r},{float(b)!r},{float(c)!r},{float(e)!r}"
            for a, b, c, e in zip(res["t"], res["q_d"], res["tau"], res["q"])]
    p.write_text("t_s,qd_m,force_N,q_m\n" + "\n".join(rows) + "\n")
    return p


def _replay(log: Path, inertia: float = 0.05, fc: float = 2.0, **rp) -> dict:
    d = _machine(inertia, fc)
    d["time"]["duration"] = 2.9
    d["reference"] = {"kind": "log", "file": str(log), "time": "t_s", "column": "qd_m"}
    d["replay"] = {"force": "force_N", "position": "q_m", **rp}
    return d


def test_replay_of_the_machine_itself_is_exact_and_a_wrong_plant_is_not(machine_log):
    # the cascade uses q_d only (no reference derivative): the replay reproduces the log
    res = simulate(scenario_from_dict(_replay(machine_log)))
    rp = res.extra["replay"]
    assert rp["force"]["rel_error_pct"] < 1e-8 and rp["position"]["rel_error_pct"] < 1e-8
    pdir = rp["force"]["per_direction"]
    assert sum(pdir[k]["n"] for k in ("positive", "negative", "rest")) == rp["force"]["n"]
    assert pdir["positive"]["n"] > 100 and pdir["negative"]["n"] > 100
    # the same replay on a plant with the friction level off by half says no
    bad = simulate(scenario_from_dict(_replay(machine_log, fc=3.0))).extra["replay"]
    assert bad["force"]["rel_error_pct"] > 10.0
    # skip leaves out the start
    sk = simulate(scenario_from_dict(_replay(machine_log, fc=3.0, skip=1.0))).extra["replay"]
    assert sk["force"]["n"] == pytest.approx(bad["force"]["n"] - 1000, abs=1)


def test_cli_writes_the_replay(machine_log, tmp_path, capsys):
    from fsnn_toolbox.cli import main

    toml = tmp_path / "r.toml"
    toml.write_text(_toml(_replay(machine_log)))
    assert main(["simulate", str(toml), "--out", str(tmp_path / "o"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["replay"]["force"]["column"] == "force_N"
    import pandas as pd

    r = pd.read_csv(tmp_path / "o" / "r_replay.csv")
    assert list(r.columns) == ["t", "force_sim", "force_controller", "force_disturbance", "force_measured",
                               "q_sim", "q_measured"]
    np.testing.assert_allclose(r["force_sim"], r["force_measured"], atol=1e-9)


@pytest.mark.parametrize("change, needle", [
    ({"force": "nope"}, "'nope'"),
    ({"force": "", "position": ""}, "force and/or position"),
    ({"colour": 1}, "replay.colour"),
    ({"skip": -1}, "replay.skip"),
])
def test_bad_replay_input_exits_2_with_one_line(machine_log, tmp_path, capsys, change, needle):
    from fsnn_toolbox.cli import main

    d = _replay(machine_log)
    d["replay"].update(change)
    toml = tmp_path / "r.toml"
    toml.write_text(_toml(d))
    assert main(["simulate", str(toml)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err


def _emps(plant: dict) -> dict:
    return {
        **plant,
        "reference": {"kind": "log", "file": str(EMPS), "time": "t_s", "column": "qg_m"},
        "controller": {"kind": "cascade", "kp": KP, "kv": KV, "gain": GTAU},
        "time": {"duration": 24.8, "step": 1e-4, "mode": "sampled", "sample_period": 1e-3,
                 "log_interval": 1e-3},
        "initial": {"q": 7.45e-06},
        "metrics": {"first_window": 1.0, "last_window": 5.0},
        "replay": {"force": "force_N", "position": "qm_m"},
    }


def test_emps_replay_with_the_fitted_fsnn_beats_the_idim_model(tmp_path):
    from fsnn_toolbox.cli import main

    mf = tmp_path / "m.json"
    assert main(["fit", str(EMPS), "--target", "force_N", "--input", "velocity", "--linear",
                 "acceleration", "--time", "t_s", "--position", "qm_m", "--cutoff", "100",
                 "--edge", "49", "--decimate", "10", "--harmonics", "5", "--jump", "velocity",
                 "-o", str(mf)]) == 0
    fsnn = simulate(scenario_from_dict(_emps({"plant": {"model": str(mf)}}))).extra["replay"]
    idim = simulate(scenario_from_dict(_emps({
        "plant": {"inertia": 95.1089, "damping": 203.5034},
        "friction": {"model": "coulomb", "fc": 20.3935},
        "disturbance": {"kind": "ramp", "rate": 0.0, "offset": 3.1648}}))).extra["replay"]
    f, i = fsnn["force"]["rel_error_pct"], idim["force"]["rel_error_pct"]
    assert 5.0 < i < 5.6  # the IDIM replay of the issue (about 5.3 %)
    assert f < i - 0.5  # measured 4.33 % against 5.34 %
    assert fsnn["position"]["rms"] < 1e-4 and idim["position"]["rms"] < 1e-4
