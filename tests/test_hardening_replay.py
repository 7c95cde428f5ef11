"""Issue 25 part 2: ``[replay]`` scores the applied drive (controller + the disturbance the
drive injects), and reproduces an independent replay of a closed-loop log whose drive
injected a pulse train with jittered time stamps."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from fsnn_toolbox.sim import scenario_from_dict, simulate
from tests._support import toml_text

T = 1e-3  # the drive's sample period
KP, KV = 20.0, 40.0
DURATION = 4.0


def _pulses(n: int) -> np.ndarray:
    rng = np.random.default_rng(11)
    edges = np.sort(rng.choice(np.arange(50, n - 50), size=49, replace=False))
    d = np.zeros(n)
    for j, e in enumerate(edges):
        d[e:] = 40.0 if j % 2 == 0 else 0.0
    return d


def _loop(J: float, B: float, f0: float, qd: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The drive's loop, by hand: tau_k = kv (kp (qd_k - q_k) - v_k), applied u_k = tau_k + d_k
    held over [k T, (k + 1) T) on J q'' = u - B q' - f0 (integrated exactly: the plant is
    linear); returns (applied drive u_k, position q_k)."""
    from scipy.linalg import expm

    M = np.zeros((3, 3))
    M[0, 1] = 1.0
    M[1, 1] = -B / J
    M[1, 2] = 1.0 / J
    E = expm(M * T)
    Ad, Bd = E[:2, :2], E[:2, 2]
    n = qd.size
    x = np.zeros(2)
    u = np.empty(n)
    q = np.empty(n)
    for k in range(n):
        q[k] = x[0]
        tau = KV * (KP * (qd[k] - x[0]) - x[1])
        u[k] = tau + d[k]
        x = Ad @ x + Bd * (u[k] - f0)
    return u, q


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return 100.0 * float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.fixture(scope="module")
def drive_log(tmp_path_factory):
    """A closed-loop log of the machine J = 2 kg, B = 15 N s/m, offset 3 N under its drive,
    with 49 switches of a 40 N pulse train and stamps jittering about the 1 ms grid (+-2e-8 s,
    then stored as float32)."""
    n = int(round(DURATION / T)) + 1
    k = np.arange(n)
    qd = 0.05 * np.sin(2 * np.pi * 0.5 * k * T) + 0.02 * np.sin(2 * np.pi * 1.3 * k * T)
    d = _pulses(n)
    u, q = _loop(2.0, 15.0, 3.0, qd, d)
    jitter = np.random.default_rng(2).uniform(-2e-8, 2e-8, n)
    t = np.asarray(np.float32(k * T + jitter), dtype=float)
    p = tmp_path_factory.mktemp("drive") / "drive.csv"
    rows = (f"{a!r},{b!r},{c!r},{e!r},{f!r}" for a, b, c, e, f in
            zip(t.tolist(), qd.tolist(), d.tolist(), u.tolist(), q.tolist()))
    p.write_text("t_s,qd_m,pulse_N,force_N,q_m\n" + "\n".join(rows) + "\n")
    return p, qd, d, u, q


def _scenario(log, J: float, B: float, f0: float, **replay) -> dict:
    return {
        "plant": {"inertia": J, "damping": B},
        "reference": {"kind": "log", "file": str(log), "time": "t_s", "column": "qd_m"},
        # the pulses the drive injected, and the model's constant offset beside them
        "disturbance": {"kind": "log", "file": str(log), "time": "t_s", "column": "pulse_N",
                        "offset": -f0},
        "controller": {"kind": "cascade", "kp": KP, "kv": KV},
        "time": {"duration": DURATION - T, "step": 1e-4, "mode": "sampled", "sample_period": T,
                 "log_interval": T},
        "replay": {"force": "force_N", "position": "q_m", **replay},
    }


@pytest.mark.parametrize("J, B, f0", [(2.0, 15.0, 3.0), (2.3, 12.0, 2.0), (1.6, 20.0, 5.0)])
def test_replay_reproduces_an_independent_replay_within_half_a_point(drive_log, J, B, f0):
    log, qd, d, u, q = drive_log
    u_ind, q_ind = _loop(J, B, f0, qd, d)
    n = int(round((DURATION - T) / T)) + 1
    ind = _rel(u_ind[:n], u[:n])
    rp = simulate(scenario_from_dict(_scenario(log, J, B, f0))).extra["replay"]
    got = rp["force"]["rel_error_pct"]
    assert rp["force"]["includes_disturbance"] is True
    assert abs(got - ind) < 0.5, (got, ind)
    # tighter than the contract: the same loop, to rounding
    assert got == pytest.approx(ind, abs=1e-4)
    if (J, B, f0) == (2.0, 15.0, 3.0):
        assert got < 1e-4 and rp["position"]["rms"] < 1e-9
    else:
        assert got > 1.0  # a wrong plant is seen
    for key in ("positive", "negative"):
        pd = rp["force"]["per_direction"][key]
        assert pd["n"] > 500


def test_scoring_the_controller_alone_is_what_the_issue_saw(drive_log):
    log, qd, d, u, q = drive_log
    exact = simulate(scenario_from_dict(_scenario(log, 2.0, 15.0, 3.0, includes_disturbance=False)))
    # the controller's output against the applied drive: wrong by the pulses
    assert exact.extra["replay"]["force"]["rel_error_pct"] > 20.0


@pytest.mark.slow
def test_printed_figure_equals_the_csv_figure(drive_log, tmp_path):
    log, *_ = drive_log
    toml = tmp_path / "rp.toml"
    toml.write_text(toml_text(_scenario(log, 2.3, 12.0, 2.0, skip=0.5)))
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "fsnn_toolbox.cli", "simulate", str(toml), "--out", str(out)]
    js = subprocess.run(cmd + ["--json"], capture_output=True, text=True, timeout=600)
    assert js.returncode == 0, js.stderr
    fig = json.loads(js.stdout)["replay"]["force"]
    import pandas as pd

    r = pd.read_csv(out / "rp_replay.csv")
    np.testing.assert_allclose(r["force_sim"], r["force_controller"] + r["force_disturbance"], rtol=1e-12,
                               atol=1e-9)
    keep = r["t"] >= 0.5 - 1e-12
    from_csv = _rel(r["force_sim"][keep].to_numpy(), r["force_measured"][keep].to_numpy())
    assert from_csv == pytest.approx(fig["rel_error_pct"], rel=1e-9)
    human = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert human.returncode == 0, human.stderr
    assert f"rel. error {from_csv:.3f} %" in human.stdout


def test_includes_disturbance_is_checked(drive_log, tmp_path):
    from fsnn_toolbox.errors import ConfigError

    log, *_ = drive_log
    d = _scenario(log, 2.0, 15.0, 3.0, includes_disturbance="yes")
    with pytest.raises(ConfigError, match="includes_disturbance must be true or false"):
        scenario_from_dict(d)
    d = _scenario(log, 2.0, 15.0, 3.0, includes_disturbance=True)
    d["disturbance"] = {"kind": "none"}
    with pytest.raises(ConfigError, match="no \\[disturbance\\]"):
        scenario_from_dict(d)
    d = _scenario(log, 2.0, 15.0, 3.0, skip=100.0)
    with pytest.raises(ConfigError, match="leaves no sample"):
        simulate(scenario_from_dict(d))
    # an analytic disturbance acts on the plant: not in the drive unless said
    d = _scenario(log, 2.0, 15.0, 3.0)
    d["disturbance"] = {"kind": "step", "value": 1.0, "time": 1.0}
    rp = simulate(scenario_from_dict(d)).extra["replay"]
    assert rp["force"]["includes_disturbance"] is False
