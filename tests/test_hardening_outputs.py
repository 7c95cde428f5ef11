"""Issue 25 parts 4 and 6: --log-weights writes its file; outputs never overwrite the files
a scenario reads; warnings before an error are not printed."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SCEN = """\
[plant]
inertia = 1.0
[reference]
kind = "sine"
amplitude = 1.0
frequency = 1.0
[controller]
kind = "pd_fsnn"
n_harmonics = 1
inputs = ["q_d", "q_d_dot"]
[time]
duration = 1.0
step = 0.001
"""


def _log_cascade(log, duration: float, extra: str = "") -> str:
    """A cascade loop following the column ``qd_m`` of the log ``log`` (a scenario's text)."""
    return f"""\
[plant]
inertia = 1.0
[reference]
kind = "log"
file = "{log}"
time = "t_s"
column = "qd_m"
[controller]
kind = "cascade"
kp = 10.0
kv = 5.0
[time]
duration = {duration}
step = 0.001
{extra}"""


def _fsnn(*args: str, cwd=None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", *args], capture_output=True,
                          text=True, timeout=600, env=env, cwd=cwd)


def test_log_weights_writes_the_weights_csv(tmp_path):
    toml = tmp_path / "lw.toml"
    toml.write_text(SCEN)
    r = _fsnn("simulate", str(toml), "--out", str(tmp_path / "o"), "--log-weights", "--json")
    assert r.returncode == 0, r.stderr
    import pandas as pd

    w = pd.read_csv(tmp_path / "o" / "lw_weights.csv")
    s = pd.read_csv(tmp_path / "o" / "lw.csv")
    assert w.columns[0] == "t" and w.shape[1] == 1 + 5  # 1 + 4 products of N = 1 over two inputs
    assert w.columns[1].startswith("W[0]")
    np.testing.assert_array_equal(w["t"], s["t"])
    assert np.all(w.iloc[0, 1:] == 0.0) and np.any(w.iloc[-1, 1:] != 0.0)
    assert str(tmp_path / "o" / "lw_weights.csv") in r.stdout


@pytest.mark.parametrize("args, needle", [
    (["--log-weights"], "give --out"),
    (["--out", ""], "--out"),
])
def test_options_that_would_do_nothing_are_refused(tmp_path, args, needle):
    toml = tmp_path / "lw.toml"
    toml.write_text(SCEN)
    r = _fsnn("simulate", str(toml), *args)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr


def test_log_weights_without_adaptive_weights_is_refused(tmp_path):
    toml = tmp_path / "pd.toml"
    toml.write_text(SCEN.replace('kind = "pd_fsnn"\nn_harmonics = 1\ninputs = ["q_d", "q_d_dot"]', 'kind = "pd"'))
    r = _fsnn("simulate", str(toml), "--out", str(tmp_path / "o"), "--log-weights")
    assert r.returncode == 2 and "no adaptive weights" in r.stderr
    assert not (tmp_path / "o").exists()


def _log(path, n=1200):
    k = np.arange(n)
    rows = "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(k * 1e-3, np.sin(k * 1e-3)))
    path.write_text("t_s,qd_m\n" + rows + "\n")


@pytest.mark.parametrize("how", ["same-name", "symlink"])
def test_an_output_never_overwrites_a_file_the_scenario_reads(tmp_path, how):
    out = tmp_path / "o"
    out.mkdir()
    # the scenario's log sits in --out under the name of the run's replay output, or an
    # output name is a symlink to it
    log = out / "rp_replay.csv" if how == "same-name" else tmp_path / "log.csv"
    _log(log)
    if how == "symlink":
        os.symlink(log, out / "rp.csv")
    before = log.read_bytes()
    toml = tmp_path / "rp.toml"
    toml.write_text(_log_cascade(log, 1.0, '[replay]\nposition = "qd_m"\n'))
    r = _fsnn("simulate", str(toml), "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "reference.file" in r.stderr
    assert log.read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == sorted(["rp_replay.csv"] if how == "same-name"
                                                           else ["rp.csv"])


def test_warnings_before_an_error_are_not_printed(tmp_path):
    # a log with a gap warns (non-uniform time) and its grid is too large: one line only
    k = np.r_[np.arange(100), 10**9 + np.arange(100)]
    p = tmp_path / "gap.csv"
    p.write_text("t_s,d_N\n" + "\n".join(f"{float(a) * 1e-3!r},1.0" for a in k) + "\n")
    toml = tmp_path / "g.toml"
    toml.write_text(f"""\
[plant]
inertia = 1.0
[disturbance]
kind = "log"
file = "{p}"
time = "t_s"
column = "d_N"
[controller]
kind = "pd"
kp = 1.0
kd = 1.0
[time]
duration = 0.05
step = 0.001
""")
    r = _fsnn("simulate", str(toml))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "largest gap" in lines[0], r.stderr


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_a_termination_during_a_write_removes_the_temporary_file(tmp_path, signame):
    import argparse
    import signal

    from fsnn_toolbox._files import atomic_write
    from fsnn_toolbox.cli._common import run_command

    dest = tmp_path / "big.csv"

    def work(args):  # noqa: ANN001
        with atomic_write(dest) as fh:
            fh.write("t,q\n" * 1000)
            os.kill(os.getpid(), getattr(signal, signame))
            fh.write("never\n")
        return 0

    old = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        for s in old:
            signal.signal(s, signal.SIG_DFL)
        code = run_command(argparse.Namespace(command="x", _run=work))
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    assert code == 128 + getattr(signal, signame)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_fifo_as_a_scenario_log_is_read_with_the_silence_limit(tmp_path):
    import threading

    fifo = tmp_path / "ref.fifo"
    os.mkfifo(fifo)
    toml = tmp_path / "f.toml"
    toml.write_text(_log_cascade(fifo, 0.5))
    env = dict(os.environ, PYTHONPATH=ROOT, FSNN_STREAM_TIMEOUT="1")
    # nobody writes: refused after the silence limit, one line
    r = subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", "simulate", str(toml)], capture_output=True,
                       text=True, timeout=120, env=env)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "reference.file" in r.stderr
    # a writer: the stream is read once and the run succeeds
    k = np.arange(800)
    text = "t_s,qd_m\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(k * 1e-3, np.sin(k * 1e-3))) + "\n"
    th = threading.Thread(target=lambda: fifo.write_text(text), daemon=True)
    th.start()
    r = subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", "simulate", str(toml), "--json"],
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_a_sweep_of_a_model_plant_writes_nothing(tmp_path):
    log = tmp_path / "log.csv"
    k = np.arange(400)
    v = np.sin(k * 0.02)
    log.write_text("t_s,v_m_s,a_m_s2,f_N\n" + "\n".join(
        f"{float(a)!r},{float(b)!r},{float(c)!r},{float(2 * c + 0.5 * b + np.sign(b))!r}"
        for a, b, c in zip(k * 1e-2, v, np.cos(k * 0.02) * 2.0)) + "\n")
    r = _fsnn("fit", str(log), "--target", "f_N", "--input", "v_m_s", "--linear", "a_m_s2", "--harmonics", "2",
              "-o", str(tmp_path / "m.json"))
    assert r.returncode == 0, r.stderr
    (tmp_path / "s.toml").write_text(f'[plant]\nmodel = "{tmp_path / "m.json"}"\n[reference]\nkind = "sine"\n'
                                     'amplitude = 0.1\nfrequency = 1.0\n[controller]\nkind = "pd"\nkv = 1.0\n'
                                     'lam = 1.0\n[time]\nduration = 0.5\nstep = 0.001\n')
    (tmp_path / "w.toml").write_text(f'[sweep]\nname = "w"\nscenario = "{tmp_path / "s.toml"}"\n'
                                     '[grid]\n"controller.kv" = [1.0, 2.0]\n')
    r = _fsnn("sweep", str(tmp_path / "w.toml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "model plant" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o" / "w").exists()


def _velocity_model(tmp_path, weights=None):
    import json

    from fsnn_toolbox.model.modelfile import _digest

    log = tmp_path / "v.csv"
    k = np.arange(400)
    v = np.sin(k * 0.02)
    log.write_text("t_s,velocity,a,f_N\n" + "\n".join(
        f"{float(a)!r},{float(b)!r},{float(c)!r},{float(2 * c + 0.5 * b + np.sign(b))!r}"
        for a, b, c in zip(k * 1e-2, v, np.cos(k * 0.02) * 2.0)) + "\n")
    m = tmp_path / "mv.json"
    r = _fsnn("fit", str(log), "--target", "f_N", "--input", "velocity", "--linear", "a", "--harmonics", "2",
              "--jump", "velocity", "-o", str(m))
    assert r.returncode == 0, r.stderr
    if weights is not None:
        d = json.loads(m.read_text())
        d["weights"] = [weights] * len(d["weights"])
        d["content_sha256"] = _digest(d)
        m.write_text(json.dumps(d))
    return m


@pytest.mark.slow
@pytest.mark.parametrize("w, needle", [(0.0, "friction is zero"), (1e300, "not finite numbers")])
def test_hunting_predictions_of_a_degenerate_model_say_nothing_to_predict(tmp_path, w, needle):
    m = _velocity_model(tmp_path, w)
    r = _fsnn("hunting", "hunting_lugre_pid", "--model", str(m), "--predict-only")
    assert r.returncode == 0, r.stderr
    assert needle in r.stdout and "no prediction" in r.stdout


@pytest.mark.slow
def test_hunting_reads_its_model_from_a_stream_and_prints_progress(tmp_path):
    m = _velocity_model(tmp_path)
    env = dict(os.environ, PYTHONPATH=ROOT, FSNN_PROGRESS="1")
    with open(m, "rb") as fh:
        r = subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", "hunting", "hunting_lugre_pid", "--model",
                            "/dev/stdin", "--duration", "20"], stdin=fh, capture_output=True, text=True,
                           timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    assert "fitted model" in r.stdout and "fsnn hunting hunting_lugre_pid: simulating 20 s" in r.stderr


def test_fit_and_compare_say_their_phase_with_fsnn_progress(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("t,q,tau\n" + "\n".join(f"{i * 0.01:.2f},{np.sin(i * 0.1):.4f},{np.cos(i * 0.1):.4f}"
                                           for i in range(200)) + "\n")
    env = dict(os.environ, PYTHONPATH=ROOT, FSNN_PROGRESS="1")
    run = [sys.executable, "-m", "fsnn_toolbox.cli"]
    m = str(tmp_path / "m.json")
    r = subprocess.run(run + ["fit", str(log), "--target", "tau", "--input", "q", "--harmonics", "2", "-o", m],
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0 and "fsnn fit: fitting" in r.stderr, r.stderr
    r = subprocess.run(run + ["compare", m, str(log), "--mode", "prediction"], capture_output=True, text=True,
                       timeout=300, env=env)
    assert r.returncode == 0 and "fsnn compare: prediction of" in r.stderr, r.stderr
    env["FSNN_PROGRESS"] = "0"
    r = subprocess.run(run + ["compare", m, str(log), "--mode", "prediction"], capture_output=True, text=True,
                       timeout=300, env=env)
    assert r.returncode == 0 and "fsnn compare:" not in r.stderr
