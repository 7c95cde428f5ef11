"""Progress on stderr: plain periodic lines when stderr is not a terminal, tqdm on one,
nothing with --quiet, never a NaN estimate; the first-run compilation notice."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fsnn_toolbox import _progress as P

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _not_quiet(monkeypatch):
    for k in ("FSNN_PROGRESS", "FSNN_PROGRESS_AFTER", "FSNN_PROGRESS_INTERVAL"):
        monkeypatch.delenv(k, raising=False)
    P.set_quiet(False)
    yield
    P.set_quiet(False)


def test_plain_lines_with_estimates_and_a_last_line(monkeypatch, capsys):
    monkeypatch.setenv("FSNN_PROGRESS_AFTER", "0")
    monkeypatch.setenv("FSNN_PROGRESS_INTERVAL", "0")
    update = P.progress(10, "fsnn sweep demo", "runs")
    for done in range(0, 11, 2):
        update(done)
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("fsnn sweep demo: 0% (0/10 runs), ")
    assert "left" not in lines[0]  # nothing to estimate from yet: no estimate, not NaN
    assert any("about" in ln and "left" in ln for ln in lines[1:-1])
    assert lines[-1].startswith("fsnn sweep demo: 100% (10/10 runs)") and "left" not in lines[-1]
    assert not any("nan" in ln.lower() for ln in lines)


def test_short_runs_say_nothing_and_lines_are_spaced(monkeypatch, capsys):
    update = P.progress(1.0, "fast")
    update(0.5)
    update(1.0)
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("FSNN_PROGRESS_AFTER", "0")
    monkeypatch.setenv("FSNN_PROGRESS_INTERVAL", "3600")
    update = P.progress(1.0, "spaced")
    for f in (0.1, 0.2, 0.3, 1.0):
        update(f)
    assert len(capsys.readouterr().err.splitlines()) == 2  # the first, then the last


def test_quiet_and_fsnn_progress_0_print_nothing(monkeypatch, capsys):
    monkeypatch.setenv("FSNN_PROGRESS", "1")
    P.set_quiet(True)
    P.progress(4, "q", "runs")(4)
    P.say("hello")
    P.set_quiet(False)
    monkeypatch.setenv("FSNN_PROGRESS", "0")
    P.progress(4, "q", "runs")(4)
    assert capsys.readouterr().err == ""


def test_a_terminal_gets_a_tqdm_bar(monkeypatch, capsys):
    class Tty:
        def __init__(self):
            self.text = ""

        def write(self, s):
            self.text += s

        def flush(self):
            pass

        def isatty(self):
            return True

    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    update = P.progress(5, "bar", "runs")
    for i in range(6):
        update(i)
    assert "bar: 100%" in tty.text and "5/5" in tty.text and "nan" not in tty.text.lower()


def _stderr_lines(proc):
    return [ln for ln in proc.stderr.splitlines() if ln.strip()]


@pytest.mark.slow
def test_sweep_progress_lines_with_stderr_redirected(tmp_path):
    env = dict(os.environ, FSNN_PROGRESS_AFTER="0", FSNN_PROGRESS_INTERVAL="0")
    env.pop("FSNN_PROGRESS", None)
    with open(tmp_path / "err.txt", "w") as err:  # a file, not a terminal
        proc = subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", "sweep", "reports/sweeps/quick_grid.toml",
                               "--out", str(tmp_path / "out"), "--json"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                              stderr=err, text=True, timeout=600)
    assert proc.returncode == 0
    lines = [ln for ln in (tmp_path / "err.txt").read_text().splitlines() if ln.startswith("fsnn sweep")]
    assert lines[0].startswith("fsnn sweep quick_grid: 0% (0/36 runs)")
    assert lines[-1].startswith("fsnn sweep quick_grid: 100% (36/36 runs)")
    assert len(lines) >= 3 and not any("nan" in ln.lower() for ln in lines)
    assert proc.stdout.count("\n") == 1  # --json: one object on stdout, progress elsewhere
    quiet = subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", "sweep", "reports/sweeps/quick_grid.toml",
                            "--out", str(tmp_path / "out2"), "--quiet"], cwd=ROOT, env=env,
                           capture_output=True, text=True, timeout=600)
    assert quiet.returncode == 0 and quiet.stderr == ""


def test_every_command_takes_quiet():
    from fsnn_toolbox.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        assert "--quiet" in p._option_string_actions, name


def test_compile_notice_only_when_numba_will_compile(tmp_path, monkeypatch, capsys):
    pytest.importorskip("numba")
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        pytest.skip("JIT off")
    (tmp_path / "eco_kern.py").write_text(textwrap.dedent("""
        import numba
        @numba.njit(cache=True)
        def plus_one(x):
            return x + 1
        def plain(x):
            return x
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("eco_kern")
    assert P.kernels_to_compile([mod]) == ["plus_one"]
    monkeypatch.setattr(P, "_NOTICE_SHOWN", False)
    assert P.compile_notice([mod]) is True
    assert "compiling kernels, first run only" in capsys.readouterr().err
    assert P.compile_notice([mod]) is False  # once per process
    mod.plus_one(1)
    assert P.kernels_to_compile([mod]) == []  # compiled in this process
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import eco_kern; "
            "from fsnn_toolbox._progress import kernels_to_compile as k; print(k([eco_kern]))")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # the cache beside the module
    again = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True,
                           env=env, cwd=ROOT)
    assert again.stdout.strip() == "[]", again.stderr  # cached on disk: no notice next time


@pytest.mark.slow
def test_first_run_of_simulate_says_it_compiles(tmp_path):
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        pytest.skip("JIT off")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "fresh_cache"))
    proc = subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", "simulate", "paper_n2"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert _stderr_lines(proc)[0].startswith("fsnn: compiling kernels, first run only (up to a minute")
    second = subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", "simulate", "paper_n2"], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=600)
    assert "compiling" not in second.stderr and second.stdout == proc.stdout


def test_hunting_bad_progress_after_is_ignored_like_everywhere(tmp_path, monkeypatch, capsys):
    """``FSNN_PROGRESS_AFTER=abc`` falls back to the default in ``fsnn hunting`` as in every
    other progress line (it was a ValueError traceback)."""
    import numpy as np

    from fsnn_toolbox.cli import main

    k = np.arange(2000)
    v = np.sin(k * 0.02)
    log = tmp_path / "v.csv"
    np.savetxt(log, np.c_[k * 1e-2, v, 0.5 * v + np.sign(v)], delimiter=",", header="t_s,velocity,f_N",
               comments="", fmt="%.17g")
    m = tmp_path / "m.json"
    assert main(["fit", str(log), "--target", "f_N", "--input", "velocity", "--harmonics", "2",
                 "--jump", "velocity", "-o", str(m)]) == 0
    monkeypatch.setenv("FSNN_PROGRESS_AFTER", "abc")
    capsys.readouterr()
    assert main(["hunting", "hunting_lugre_pid", "--model", str(m), "--predict-only"]) == 0
    assert "Traceback" not in capsys.readouterr().err
