"""check_gains / GainCheck and the `fsnn check-gains` command (contract and exit codes)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fsnn_toolbox.cli import main
from fsnn_toolbox.design import GainCheck, check_gains

PAPER = ["--inertia", "0.003164", "--kv", "2", "--lambda", "15"]


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_done_means_paper_case(capsys):
    code, out, err = run(capsys, "check-gains", *PAPER, "--eps-bound", "1", "--e-max", "0.01",
                         "--json")
    assert code == 3
    d = json.loads(out)
    assert d["r_bound"] == pytest.approx(0.5)
    assert d["e_bound"] == pytest.approx(0.0333, abs=1e-4)
    assert d["kv_min"] == pytest.approx(6.67, abs=0.01)
    assert d["passed"] is False
    assert sorted(d["poles"]) == pytest.approx([-632.111, -15.0], abs=1e-3)
    assert d["damping_ratios"] == pytest.approx([1.0, 1.0])
    assert d["critically_damped"] is False
    assert "NOT critically damped" in d["damping_verdict"]
    assert d["lyapunov_max_derivative"] <= 1e-6
    checks = {c["name"]: c for c in d["checks"]}
    assert set(checks["tracking_spec"]) >= {"name", "passed", "value", "limit"}
    assert checks["tracking_spec"]["passed"] is False
    assert checks["tracking_spec"]["limit"] == 0.01
    assert checks["lyapunov_certificate"]["passed"] is True
    assert "tracking_spec" in err


def test_passing_spec_exits_0_and_prints_human_text(capsys):
    code, out, _ = run(capsys, "check-gains", *PAPER, "--eps-bound", "1", "--e-max", "0.05")
    assert code == 0
    assert "PASSED" in out and "not critically damped".upper() in out.upper()
    assert "0.5 rad/s" in out


def test_sampled_and_torque_checks(capsys):
    code, out, _ = run(capsys, "check-gains", *PAPER, "--eps-bound", "1", "--sample-time",
                       "0.01", "--phi-norm-sq", "5", "--adaptation-gain", "10", "--json")
    d = json.loads(out)
    assert code == 3
    checks = {c["name"]: c for c in d["checks"]}
    assert checks["sampled_pd_stable"]["passed"] is False
    assert d["sampled"]["adaptation_gain_max"] == 0.0
    code, out, _ = run(capsys, "check-gains", *PAPER, "--eps-bound", "1", "--sample-time",
                       "0.001", "--phi-norm-sq", "5", "--adaptation-gain", "100",
                       "--torque-limit", "20", "--friction-max", "10", "--json")
    d = json.loads(out)
    assert code == 0, d["checks"]
    assert d["sampled"]["learning_rate_max"] == pytest.approx(0.4, rel=0.01)
    assert {c["name"] for c in d["checks"]} >= {"sampled_adaptation", "torque_limit"}


@pytest.mark.parametrize("law,extra", [
    ("sigma", ["--sigma", "0.5", "--w-max", "10"]),
    ("emod", ["--kappa", "0.1", "--w-max", "10"]),
    ("projection", ["--w-max", "10"]),
    ("deadzone", []),
])
@pytest.mark.slow
def test_every_law_certifies(capsys, law, extra):
    code, out, _ = run(capsys, "check-gains", *PAPER, "--eps-bound", "1", "--law", law,
                       *extra, "--json")
    d = json.loads(out)
    assert code == 0, d["checks"]
    assert d["law"] == law
    assert d["certificate"]["passed"] is True


@pytest.mark.parametrize("argv,match", [
    ([*PAPER], "--eps-bound"),
    ([*PAPER, "--eps-bound", "1", "--model", __file__], "--model and --data"),
    (["--inertia", "0", "--kv", "2", "--lambda", "15", "--eps-bound", "1"], "--inertia"),
    ([*PAPER, "--eps-bound", "1", "--law", "sigma"], "--sigma"),
    ([*PAPER, "--eps-bound", "1", "--law", "sigma", "--sigma", "1"], "--w-max"),
    ([*PAPER, "--eps-bound", "1", "--law", "projection"], "--w-max"),
    ([*PAPER, "--eps-bound", "-1"], "--eps-bound"),
    ([*PAPER, "--eps-bound", "1", "--sample-time", "0"], "--sample-time"),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, match):
    code, out, err = run(capsys, "check-gains", *argv, "--json")
    assert code == 2
    assert out == ""
    assert match in err
    assert len(err.strip().splitlines()) == 1


def test_bad_number_is_usage_error(capsys):
    assert main(["check-gains", *PAPER, "--eps-bound", "nan"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "eps-bound" in err


def test_model_and_data(tmp_path, capsys):
    from fsnn_toolbox.model.workflow import fit_log

    rng = np.random.default_rng(2)
    v = rng.uniform(-1, 1, 2000)
    y = 3.0 * np.tanh(v / 0.2) + rng.normal(0, 0.02, v.size)
    csv = tmp_path / "log.csv"
    csv.write_text("v,tau\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(v, y)) + "\n")
    fit_log(csv, target="tau", inputs=["v"], n_harmonics=4).save(tmp_path / "m.json")
    code, out, _ = run(capsys, "check-gains", *PAPER, "--model", str(tmp_path / "m.json"),
                       "--data", str(csv), "--law", "sigma", "--sigma", "0.1",
                       "--sample-time", "0.001", "--json")
    d = json.loads(out)
    assert d["eps"]["source"] == "residuals"
    assert d["eps_bound"] == pytest.approx(d["eps"]["max_abs"])
    assert d["eps"]["w_bound"] > 0
    assert d["sampled"]["phi_norm_sq"] == pytest.approx(5.0)
    assert code in (0, 3)


def test_gaincheck_object():
    gc = check_gains(inertia=0.003164, kv=2, lam=15, eps_bound=1, e_max=0.01,
                     static_friction=10, certificate=False)
    assert isinstance(gc, GainCheck)
    assert gc.failed == ["tracking_spec", "stick_band"]
    df = gc.to_frame()
    assert list(df.columns) == ["name", "passed", "value", "limit", "unit", "detail"]
    assert df.set_index("name").loc["stick_band", "value"] == pytest.approx(10 / 30)
    d = gc.to_dict()
    assert d["lyapunov_max_derivative"] is None and d["certificate"] is None
    assert d["e_bound_l1"] == pytest.approx(gc.e_bound)
    assert d["edot_bound_l1"] < gc.edot_bound
    assert "FAILED" in gc.summary()


def test_design_flag_reports_gains_and_active_constraints(capsys):
    code, out, _ = run(capsys, "check-gains", *PAPER, "--eps-bound", "5", "--e-max", "0.01",
                       "--torque-limit", "30", "--friction-max", "10", "--static-friction", "10",
                       "--sample-time", "0.001", "--phi-norm-sq", "5", "--design", "--json")
    d = json.loads(out)
    assert code == 3          # the given gains fail; the design is a suggestion
    des = d["design"]
    assert des["feasible"] is True
    assert "stick_band" in des["active"]
    assert des["kp"] == pytest.approx(des["kv"] * des["lam"])
    # re-checking the designed gains passes every check
    code2, out2, _ = run(capsys, "check-gains", "--inertia", "0.003164", "--kv", str(des["kv"]),
                         "--lambda", str(des["lam"]), "--eps-bound", "5", "--e-max", "0.01",
                         "--torque-limit", "30", "--friction-max", "10",
                         "--static-friction", "10.0", "--sample-time", "0.001",
                         "--phi-norm-sq", "5", "--adaptation-gain",
                         str(des["adaptation_gain"]), "--json")
    d2 = json.loads(out2)
    assert code2 == 0, [c for c in d2["checks"] if not c["passed"]]


def test_design_flag_needs_e_max(capsys):
    code, _, err = run(capsys, "check-gains", *PAPER, "--eps-bound", "1", "--design")
    assert code == 2 and "--e-max" in err
