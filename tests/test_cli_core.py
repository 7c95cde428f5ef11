"""The fsnn fit / predict / lr commands: contract, JSON, exit statuses, bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from fsnn_toolbox.cli import main

EMPS_ARGS = [
    "--target",
    "force_N",
    "--input",
    "velocity",
    "--linear",
    "acceleration",
    "--time",
    "t_s",
    "--position",
    "qm_m",
    "--cutoff",
    "100",
    "--edge",
    "49",
    "--decimate",
    "10",
    "--harmonics",
    "5",
    "--jump",
    "velocity",
]


@pytest.fixture
def log(tmp_path):
    """A small synthetic friction log with position only (velocity must be derived)."""
    t = np.arange(0, 20, 0.002)
    q = 0.4 * np.sin(1.3 * t) + 0.2 * np.sin(0.37 * t)
    v = np.gradient(q, t)
    a = np.gradient(v, t)
    tau = 0.05 * a + 0.8 * np.tanh(v / 0.01) + 0.3 * v
    p = tmp_path / "log.csv"
    np.savetxt(p, np.c_[t, q, tau], delimiter=",", header="t,q,tau", comments="", fmt="%.17g")
    return p


def run(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.slow
def test_fit_predict_round_trip(log, tmp_path, capsys):
    model = tmp_path / "m.json"
    code, out, err = run(
        [
            "fit",
            str(log),
            "--target",
            "tau",
            "--input",
            "velocity",
            "--linear",
            "acceleration",
            "--time",
            "t",
            "--position",
            "q",
            "--harmonics",
            "4",
            "--jump",
            "velocity",
            "-o",
            str(model),
            "--json",
        ],
        capsys,
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["n_neurons"] == 1 + 2 * 4 + 1
    assert d["linear"]["acceleration"] == pytest.approx(0.05, rel=0.05)
    assert d["metrics"]["validation"]["fit_percent"] > 90
    # structural ||phi||^2 = 1 + 4, the jump adds 1, the linear term adds max(acceleration^2)
    lb = d["learning_rate_bounds"]
    assert lb["phi_norm_sq"] == 5.0 and 0 < lb["eta_max_sample"] < 2 / 6
    pred = tmp_path / "p.csv"
    code, out, err = run(["predict", str(model), str(log), "-o", str(pred), "--json"], capsys)
    assert code == 0, err
    d2 = json.loads(out)
    assert d2["metrics"]["fit_percent"] > 90
    header = pred.read_text().splitlines()[0].split(",")
    assert header[-1] == "prediction" and "velocity" in header


def test_fit_delta_rule_reports_rate(log, tmp_path, capsys):
    code, out, err = run(
        [
            "fit",
            str(log),
            "--target",
            "tau",
            "--input",
            "velocity",
            "--time",
            "t",
            "--position",
            "q",
            "--method",
            "delta",
            "--epochs",
            "5",
            "--learning-rate-fraction",
            "0.5",
            "-o",
            str(tmp_path / "m.json"),
            "--json",
        ],
        capsys,
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["learning_rate"] == pytest.approx(0.5 * 2 / 3)
    assert len(d["loss_history"]) == d["epochs_run"] <= 5


def test_lr_contract(capsys):
    for n, expected in ((2, 17), (5, 101)):
        code, out, _ = run(["lr", "--inputs", "2", "--harmonics", str(n), "--json"], capsys)
        assert code == 0
        d = json.loads(out)
        assert d["n_neurons"] == expected
        assert d["eta_max_sample"] == pytest.approx(2 / (1 + n**2))


def test_lr_with_data(log, capsys):
    code, out, _ = run(
        [
            "lr",
            "--inputs",
            "1",
            "--harmonics",
            "3",
            "--data",
            str(log),
            "--input",
            "velocity",
            "--time",
            "t",
            "--position",
            "q",
            "--json",
        ],
        capsys,
    )
    assert code == 0
    d = json.loads(out)
    assert d["eta_max_trace"] == pytest.approx(d["eta_max_sample"])
    assert d["eta_max_mean"] >= d["eta_max_trace"]


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


BAD = [
    ("empty.csv", "", "empty"),
    ("header.csv", "t,q,tau\n", "no data rows"),
    ("few.csv", "t,q,tau\n0,0,1\n0.1,0.2,1\n", "rows"),
    ("missing.csv", "t,q,force\n0,0,1\n1,1,2\n2,3,4\n3,5,1\n", "tau"),
    ("text.csv", "t,q,tau\n0,0,1\n1,1,x\n2,3,4\n3,5,1\n", "line 3"),
    ("nan.csv", "t,q,tau\n0,0,1\n1,1,nan\n2,3,4\n3,5,1\n", "line 3"),
    ("inf.csv", "t,q,tau\n0,0,1\n1,1,inf\n2,3,4\n3,5,1\n", "line 3"),
    ("back.csv", "t,q,tau\n0,0,1\n1,1,1\n0.5,3,4\n3,5,1\n", "line 4"),
    ("repeat.csv", "t,q,tau\n0,0,1\n1,1,1\n1,3,4\n3,5,1\n", "line 4"),
    ("ragged.csv", "t,q,tau\n0,0,1\n1,1,1,7\n2,3,4\n3,5,1\n", "line 3"),
    ("dup.csv", "t,q,q\n0,0,1\n1,1,1\n2,3,4\n3,5,1\n", "'q'"),
    ("binary.csv", b"\x00\x01\x02\xff\xfe" * 50, "binary"),
    ("flat.csv", "t,q,tau,v\n0,0,1,2\n1,1,1,2\n2,3,4,2\n3,5,1,2\n", "no variation"),
]


@pytest.mark.parametrize("name,text,needle", BAD, ids=[b[0] for b in BAD])
def test_fit_bad_input_exit_2_one_line_no_output(tmp_path, capsys, name, text, needle):
    p = _write(tmp_path, name, text)
    out_model = tmp_path / "m.json"
    inputs = ["--input", "v"] if name == "flat.csv" else ["--input", "q"]
    code, out, err = run(
        [
            "fit",
            str(p),
            "--target",
            "tau",
            *inputs,
            "--time",
            "t",
            "--min-rows" if False else "--harmonics",
            "1",
            "-o",
            str(out_model),
        ],
        capsys,
    )
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert name in lines[0] and needle in lines[0], lines[0]
    assert "Traceback" not in err
    assert not out_model.exists()
    assert not list(tmp_path.glob(".m.json*"))


def test_bad_option_values_exit_2(log, tmp_path, capsys):
    for extra in (
        ["--valid-fraction", "1.5"],
        ["--harmonics", "0"],
        ["--jump", "nope"],
        ["--cutoff", "1e6"],
        ["--exclude-below", "-1"],
    ):
        code, _, err = run(
            [
                "fit",
                str(log),
                "--target",
                "tau",
                "--input",
                "velocity",
                "--time",
                "t",
                "--position",
                "q",
                "-o",
                str(tmp_path / "m.json"),
                *extra,
            ],
            capsys,
        )
        assert code == 2, (extra, err)
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "m.json").exists()


def test_predict_bad_model_exit_2(log, tmp_path, capsys):
    bad = _write(tmp_path, "m.json", "{}")
    code, _, err = run(["predict", str(bad), str(log)], capsys)
    assert code == 2 and "schema_version" in err


def test_missing_file_is_usage_error(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "fsnn_toolbox.cli",
            "fit",
            str(tmp_path / "no.csv"),
            "--target",
            "a",
            "--input",
            "b",
            "-o",
            str(tmp_path / "m.json"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert "no such file" in r.stderr and "Traceback" not in r.stderr


def test_help_does_not_import_heavy_modules():
    code = (
        "import sys; from fsnn_toolbox.cli import build_parser; build_parser(); "
        "heavy = [m for m in ('numpy', 'pandas', 'control', 'casadi', 'matplotlib', 'numba', 'scipy') "
        "if m in sys.modules]; print(','.join(heavy))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == ""


def test_fit_output_over_validate_log_refused(log, tmp_path, capsys):
    """``-o`` naming a ``--validate`` log is refused (exit 2) and the log is left as it was."""
    other = tmp_path / "b.csv"
    other.write_bytes(log.read_bytes())
    before = other.read_bytes()
    code, out, err = run(["fit", str(log), "--target", "tau", "--input", "q", "--harmonics", "2",
                          "--validate", str(other), "-o", str(other)], capsys)
    assert code == 2 and "--validate" in err and len(err.strip().splitlines()) == 1, err
    assert other.read_bytes() == before


def test_fit_json_reports_the_selected_smoothness(log, tmp_path, capsys):
    """``shape.smoothness`` in ``--json`` is the fitted model's (here chosen by ``--select``),
    not the ``--smoothness`` option's default 0."""
    code, out, err = run(["fit", str(log), "--target", "tau", "--input", "q", "--harmonics", "2",
                          "--select", "smoothness=0.01", "--select-folds", "2",
                          "-o", str(tmp_path / "m.json"), "--json"], capsys)
    assert code == 0, err
    d = json.loads(out)
    assert d["selection"]["best"]["smoothness"] == pytest.approx(0.01)
    assert d["shape"]["smoothness"] == pytest.approx(0.01)


def test_default_select_criterion_needs_time_position_and_acceleration():
    from fsnn_toolbox.ident.select import default_criterion

    assert default_criterion("t", "q", ["acceleration"]) == "simulation"
    assert default_criterion("t", "q", []) == "equation"        # no inertia to integrate
    assert default_criterion("t", None, ["acceleration"]) == "equation"
    assert default_criterion(None, "q", ["acceleration"]) == "equation"
