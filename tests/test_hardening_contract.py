"""The bad-input contract of issue 15, one table per part.

Every row of a table runs a real ``fsnn`` command (in process, or in a subprocess where a
stream or a signal needs one) and checks the contract: exit status 2 with exactly one line
on stderr and no traceback, nothing overwritten or written outside ``--out``, nothing that
hangs (each stream or server case has a stated timeout of a second or two); or success where
the input is valid.  Nothing here allocates more than a few tens of MB.
"""

from __future__ import annotations

import copy
import errno
import json
import os
import socket
import stat
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from fsnn_toolbox.cli import main
from tests.conftest import DATASETS, ROOT
from tests.test_hardening_badinput import GOOD_SCENARIO

LOG = "t,q,tau\n" + "\n".join(f"{i * 0.01:.2f},{(i % 7) * 0.1:.1f},{(i % 5) * 0.3:.1f}" for i in range(60)) + "\n"
FIT = ["--target", "tau", "--input", "q", "--harmonics", "1"]
# the bad-input table's scenario, shorter and coarser (a run takes milliseconds)
SCENARIO = GOOD_SCENARIO.replace("duration = 0.5", "duration = 0.2").replace("step = 1e-4", "step = 1e-3")


def run(capsys, argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_bad(code, err, fragment=None):
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    if fragment is not None:
        assert fragment in lines[0], lines[0]


@pytest.fixture
def d(tmp_path):
    (tmp_path / "log.csv").write_text(LOG)
    return tmp_path


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("model") / "m.json"
    (p.parent / "log.csv").write_text(LOG)
    assert main(["fit", str(p.parent / "log.csv"), *FIT, "-o", str(p)]) == 0
    return p


# ---------------------------------------------------------------- 1. outputs never destroy

def test_output_onto_a_character_device_is_written_through(d, capsys):
    if os.geteuid() != 0:
        pytest.skip("mknod needs root; /dev/null itself is never used as a test target")
    dev = d / "null"
    os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT, "-o", dev])
    assert code == 0, err
    assert stat.S_ISCHR(os.stat(dev).st_mode)


def test_output_onto_dev_full_is_one_line_enospc(d, capsys):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT, "-o", "/dev/full"])
    assert_bad(code, err, "/dev/full")
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_output_onto_a_fifo_with_a_reader_is_written_through(d, capsys):
    fifo = d / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    time.sleep(0.2)
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT, "-o", fifo])
    reader.join(10)
    assert code == 0, err
    assert json.loads(got[0])["kind"] == "fsnn_toolbox.fsnn_model"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_output_onto_a_fifo_without_reader_fails_at_once(d, capsys):
    fifo = d / "pipe"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT, "-o", fifo])
    assert_bad(code, err, "no reader")
    assert time.monotonic() - t0 < 30 and stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_output_onto_a_symlink_replaces_its_target_and_keeps_the_link(d, capsys):
    (d / "target.json").write_text("old")
    (d / "link.json").symlink_to("target.json")
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT, "-o", d / "link.json"])
    assert code == 0, err
    assert (d / "link.json").is_symlink()
    assert json.loads((d / "target.json").read_text())["kind"] == "fsnn_toolbox.fsnn_model"


SAME_FILE = [
    # how the output names an input
    ("plain", lambda d: (d / "log.csv", d / "log.csv")),
    ("relative-dots", lambda d: (d / "log.csv", d / "." / ".." / d.name / "log.csv")),
    ("symlink", lambda d: (d / "log.csv", _link(d / "log.csv", d / "alias.csv"))),
    ("hard-link", lambda d: (d / "log.csv", _hard(d / "log.csv", d / "hard.csv"))),
]


def _link(src, dst):
    dst.symlink_to(src.name)
    return dst


def _hard(src, dst):
    os.link(src, dst)
    return dst


@pytest.mark.parametrize("how", [r[1] for r in SAME_FILE], ids=[r[0] for r in SAME_FILE])
def test_fit_output_that_is_its_input_is_refused_before_running(d, capsys, how):
    data, out = how(d)
    before = (d / "log.csv").read_bytes()
    code, _, err = run(capsys, ["fit", data, *FIT, "-o", out])
    assert_bad(code, err, "refusing to overwrite an input")
    assert (d / "log.csv").read_bytes() == before


@pytest.mark.parametrize("which", ["model", "data"])
def test_predict_output_that_is_an_input_is_refused(d, capsys, model_file, which):
    m = d / "m.json"
    m.write_bytes(model_file.read_bytes())
    out = m if which == "model" else d / "log.csv"
    before = out.read_bytes()
    code, _, err = run(capsys, ["predict", m, d / "log.csv", "-o", out])
    assert_bad(code, err, "refusing to overwrite an input")
    assert out.read_bytes() == before


def test_simulate_and_export_outputs_that_are_inputs_are_refused(d, capsys, model_file):
    sc = d / "s.csv"  # a scenario file named like the CSV simulate writes for name "s"
    sc.write_text(SCENARIO)
    code, _, err = run(capsys, ["simulate", sc, "--out", d])
    assert_bad(code, err, "refusing to overwrite an input")
    assert sc.read_text() == SCENARIO
    m = d / "fsnn.c"
    m.write_bytes(model_file.read_bytes())
    code, _, err = run(capsys, ["export", m, "--out", d])
    assert_bad(code, err, "refusing to overwrite an input")


@pytest.mark.parametrize("argv", [
    ["fit", "{d}/log.csv", *FIT, "-o", "{d}/log.csv/m.json"],
    ["simulate", "{d}/s.toml", "--out", "{d}/log.csv"],
    ["simulate", "{d}/s.toml", "--out", "{d}/log.csv/sub"],
    ["export", "{m}", "--out", "{d}/log.csv"],
    ["paper", "--out", "{d}/log.csv"],
    ["sweep", str(ROOT / "reports/sweeps/quick_grid.toml"), "--out", "{d}/log.csv"],
    ["fit", "{d}/log.csv", *FIT, "-o", "{d}"],
], ids=["fit-under-file", "simulate-out-is-file", "simulate-under-file", "export-out-is-file",
        "paper-out-is-file", "sweep-out-is-file", "fit-onto-folder"])
def test_output_under_a_regular_file_is_one_line(d, capsys, model_file, argv):
    (d / "s.toml").write_text(SCENARIO)
    before = (d / "log.csv").read_bytes()
    t0 = time.monotonic()
    code, _, err = run(capsys, [a.format(d=d, m=model_file) for a in argv])
    assert_bad(code, err)
    assert (d / "log.csv").read_bytes() == before
    assert time.monotonic() - t0 < 60  # refused before any simulation


@pytest.mark.parametrize("where,err_no", [("fsync", errno.ENOSPC), ("replace", errno.EROFS),
                                          ("fsync", errno.EDQUOT), ("replace", errno.EACCES)])
def test_full_disk_or_read_only_folder_leaves_the_old_file(d, capsys, monkeypatch, where, err_no):
    out = d / "m.json"
    out.write_text("old model")

    def boom(*a, **k):
        raise OSError(err_no, os.strerror(err_no))

    monkeypatch.setattr(os, where, boom)
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT, "-o", out])
    assert_bad(code, err, str(out))
    assert out.read_text() == "old model"
    assert [p.name for p in d.iterdir() if p.name.endswith(".tmp")] == []


def test_read_only_file_system_is_refused_before_running(d, capsys, monkeypatch):
    real = os.statvfs

    class RO:
        def __init__(self, st):
            self.f_flag = st.f_flag | os.ST_RDONLY

    monkeypatch.setattr(os, "statvfs", lambda p: RO(real(p)))
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT, "-o", d / "m.json"])
    assert_bad(code, err, "read-only")


def test_temporary_files_of_a_killed_run_are_removed_by_the_next(d, capsys):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    dead_pid = int(dead.stdout)
    stale = d / f".m.json.{dead_pid}.abc123.tmp"
    stale.write_text("half")
    live = d / f".m.json.{os.getppid()}.xyz789.tmp"  # a writer that is still running
    live.write_text("in progress")
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT, "-o", d / "m.json"])
    assert code == 0, err
    assert not stale.exists() and live.exists()


def test_a_writer_killed_mid_write_leaves_the_old_file_and_its_temp_is_cleaned(d, capsys):
    # the child dies inside atomic_write (as under SIGKILL: no cleanup runs)
    child = ("import os, sys; from fsnn_toolbox._files import atomic_write\n"
             "with atomic_write(sys.argv[1]) as fh:\n"
             "    fh.write('half'); fh.flush(); os.kill(os.getpid(), 9)\n")
    (d / "m.json").write_text("old")
    r = subprocess.run([sys.executable, "-c", child, str(d / "m.json")], env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == -9
    assert (d / "m.json").read_text() == "old"
    assert len(list(d.glob(".m.json.*.tmp"))) == 1
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT, "-o", d / "m.json"])
    assert code == 0, err
    assert list(d.glob(".m.json.*.tmp")) == []


# ---------------------------------------------------------------- 2. names never escape

BAD_NAMES = ["../evil", "a/b", ".hidden", "..", ".", "", "x\\u0001y", "a\\\\b", "x" * 101, "-rf", " lead"]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_scenario_name_must_be_one_safe_file_name(d, capsys, name):
    (d / "s.toml").write_text(SCENARIO.replace('name = "s"', f'name = "{name}"'))
    out = d / "out"
    code, _, err = run(capsys, ["simulate", d / "s.toml", "--out", out])
    assert_bad(code, err, "name must be one file name")
    assert not out.exists() and sorted(p.name for p in d.iterdir()) == ["log.csv", "s.toml"]


@pytest.mark.parametrize("name", ["../evil", "..", ".x", "a/b"])
def test_sweep_name_must_be_one_safe_file_name(d, capsys, name):
    spec = (ROOT / "reports/sweeps/quick_grid.toml").read_text()
    (d / "w.toml").write_text(spec.replace('name = "quick_grid"', f'name = "{name}"'))
    code, _, err = run(capsys, ["sweep", d / "w.toml", "--out", d / "out"])
    assert_bad(code, err, "sweep.name must be one file name")
    assert not (d / "out").exists() and not (d / "evil").exists()


def test_names_from_file_stems_are_made_safe(d, capsys):
    p = d / "my run (v2).toml"
    p.write_text(SCENARIO.replace('name = "s"\n', ""))
    code, _, err = run(capsys, ["simulate", p, "--out", d / "out"])
    assert code == 0, err
    assert sorted(x.name for x in (d / "out").iterdir()) == ["my_run__v2_.csv", "my_run__v2_.json"]


# ---------------------------------------------------------------- 3. inputs never hang

def test_fifo_input_with_a_writer_is_read_once(d, capsys):
    fifo = d / "in.csv"
    os.mkfifo(fifo)
    w = threading.Thread(target=lambda: fifo.write_text(LOG))
    w.start()
    code, _, err = run(capsys, ["fit", fifo, *FIT, "-o", d / "m.json"])
    w.join(10)
    assert code == 0, err
    assert json.loads((d / "m.json").read_text())["fit"]["n_samples"] > 0


def test_fifo_input_without_writer_is_refused_within_the_timeout(d, capsys, monkeypatch):
    monkeypatch.setenv("FSNN_STREAM_TIMEOUT", "1")
    fifo = d / "in.csv"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    code, _, err = run(capsys, ["fit", fifo, *FIT, "-o", d / "m.json"])
    assert_bad(code, err, "sent nothing for 1 s")
    assert time.monotonic() - t0 < 10 and not (d / "m.json").exists()


@pytest.mark.parametrize("source,fragment", [("/dev/zero", "binary"), ("/dev/urandom", None)])
def test_endless_device_input_is_refused_at_once(d, capsys, monkeypatch, source, fragment):
    if not os.path.exists(source):
        pytest.skip(source)
    monkeypatch.setenv("FSNN_MAX_STREAM_BYTES", "1000000")
    code, _, err = run(capsys, ["fit", source, *FIT, "-o", d / "m.json"])
    assert_bad(code, err, fragment)


@pytest.mark.slow
def test_dev_stdin_and_process_substitution_are_read_as_streams(d):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "fsnn_toolbox.cli", "fit", "/dev/stdin", *FIT, "-o", str(d / "a.json")]
    r = subprocess.run(cmd, input=LOG, text=True, capture_output=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    shell = (f"{sys.executable} -m fsnn_toolbox.cli fit <(cat {d / 'log.csv'}) "
             f"{' '.join(FIT)} -o {d / 'b.json'}")
    r = subprocess.run(["bash", "-c", shell], text=True, capture_output=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    a, b = (json.loads((d / n).read_text())["weights"] for n in ("a.json", "b.json"))
    assert a == b


def _server(kind):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    conns = []

    def serve():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            conns.append(c)
            if kind == "http":
                def answer(c=c):
                    try:
                        c.recv(65536)
                        c.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 2\r\n\r\nok")
                    except OSError:
                        pass
                threading.Thread(target=answer, daemon=True).start()
            elif kind == "banner":
                c.sendall(b"SSH-2.0-OpenSSH_9.6\r\n")

    threading.Thread(target=serve, daemon=True).start()
    return srv, conns


@pytest.mark.parametrize("kind,fragment", [("silent", "sent no Dask handshake within 2 s"),
                                           ("http", "sent no Dask handshake within 2 s"),
                                           ("banner", "does not speak the Dask protocol")])
def test_a_scheduler_that_is_not_dask_fails_within_the_timeout(d, capsys, kind, fragment):
    pytest.importorskip("distributed")
    srv, conns = _server(kind)
    port = srv.getsockname()[1]
    t0 = time.monotonic()
    try:
        code, _, err = run(capsys, ["sweep", ROOT / "reports/sweeps/quick_grid.toml", "--out", d / "out",
                                    "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "2"])
    finally:
        srv.close()
        for c in conns:
            c.close()
    assert_bad(code, err, fragment)
    assert time.monotonic() - t0 < 30


def _rows(n=60, sep="\n"):
    return sep.join(f"{i * 0.01:.2f},{(i % 7) * 0.1:.1f},{(i % 5) * 0.3:.1f}" for i in range(n))


CSV_CASES = [
    # name, file text, expected fragment of the error (None: must load)
    ("header-over-1MiB", "t,q,tau," + ",".join(f"c{k:07d}" for k in range(120_000)) + "\n"
     + "\n".join(r + "," * 120_000 for r in _rows().split("\n")) + "\n", None),
    ("name-over-1MiB", "t,q,tau," + "x" * (1 << 21) + "\n" + "\n".join(r + ",1" for r in _rows().split("\n")) + "\n",
     None),
    ("text-cell-over-131072", "t,q,tau,note\n" + "\n".join(r + "," + ("y" * 200_000 if k == 9 else "n")
                                                        for k, r in enumerate(_rows().split("\n"))) + "\n", None),
    ("number-cell-over-131072", "t,q,tau\n" + _rows(30) + "\n0.30,0.1," + "1" * 200_000 + "\n", "line 32"),
    ("cr-only", "t,q,tau\r" + _rows(sep="\r") + "\r", "line 1 ends with a carriage return (CR) alone"),
    ("stray-cr-in-row", "t,q,tau\n" + _rows(20) + "\n0.20,0.\r1,0.3\n" + _rows(5) + "\n", "line 22 has a carriage return"),
    ("stray-cr-in-header", "t,q\r,tau\n" + _rows() + "\n", "line 1 has a carriage return"),
    ("cr-duplicated-header", "t,q,tau\rt,q,tau\n" + _rows() + "\n", "line 1 has a carriage return"),
    ("crlf", "t,q,tau\r\n" + _rows(sep="\r\n") + "\r\n", None),
    ("mixed-crlf-lf", "t,q,tau\r\n" + _rows() + "\n", None),
]


@pytest.mark.parametrize("text,fragment", [c[1:] for c in CSV_CASES], ids=[c[0] for c in CSV_CASES])
@pytest.mark.slow
def test_long_lines_and_carriage_returns(d, capsys, text, fragment):
    p = d / "x.csv"
    p.write_bytes(text.encode())
    code, _, err = run(capsys, ["fit", p, *FIT, "--time", "t", "-o", d / "m.json"])
    if fragment is None:
        assert code == 0, err[-500:]
    else:
        assert_bad(code, err, fragment)
        assert len(err) < 2000  # a huge cell is shortened in the message


# ---------------------------------------------------------------- 4. malformed values

def _deep_json(n):
    return "[" * n + "]" * n


VALUE_CASES = [
    (["fit", "{d}/log.csv", *FIT[:4], "--harmonics", str(10**30), "-o", "{d}/m.json"], "--harmonics"),
    (["fit", "{d}/log.csv", *FIT[:4], "--harmonics", "1e3", "-o", "{d}/m.json"], "--harmonics"),
    (["fit", "{d}/log.csv", *FIT, "--method", "delta", "--seed", "-1", "-o", "{d}/m.json"], "--seed"),
    (["fit", "{d}/log.csv", *FIT, "--method", "delta", "--seed", str(2**64), "-o", "{d}/m.json"], "--seed"),
    (["fit", "{d}/log.csv", *FIT, "--method", "delta", "--epochs", "0", "-o", "{d}/m.json"], "--epochs"),
    (["fit", "{d}/log.csv", *FIT, "--ridge", "nan", "-o", "{d}/m.json"], "finite"),
    (["fit", "{d}/log.csv", *FIT, "--valid-fraction", "1e999", "-o", "{d}/m.json"], "finite"),
    (["fit", "{d}/log.csv", *FIT, "--decimate", "-3", "-o", "{d}/m.json"], "--decimate"),
    (["lr", "--inputs", "1000", "--harmonics", "1000"], "--inputs"),
    (["lr", "--inputs", "64", "--harmonics", "1000"], "neurons, over the limit"),
    (["lr", "--inputs", "2", "--harmonics", str(10**30)], "--harmonics"),
    (["lr", "--inputs", "1", "--harmonics", "2", "--fraction", "inf"], "finite"),
    (["check-gains", "--inertia", "1e200", "--kv", "1e-300", "--lambda", "1e308", "--eps-bound", "1e200"], "--inertia"),
    (["check-gains", "--inertia", "1e-300", "--kv", "1e308", "--lambda", "1e200", "--eps-bound", "1e-300"], "--inertia"),
    (["check-gains", "--inertia", "0.003", "--kv", "2", "--lambda", "15", "--eps-bound", "1e308"], "--eps-bound"),
    (["check-gains", "--inertia", "0.003", "--kv", "1e-300", "--lambda", "15", "--eps-bound", "1"], "--kv"),
    (["check-gains", "--inertia", "1e9", "--kv", "1e-9", "--lambda", "1e9", "--eps-bound", "1"], "too stiff"),
    (["check-gains", "--inertia", "0.003", "--kv", "2", "--lambda", "15", "--eps-bound", "1",
      "--sample-time", "1e-300", "--adaptation-gain", "1"], "--sample-time"),
    (["simulate", "{d}/harm.toml"], "n_harmonics"),
    (["simulate", "{d}/wide.toml"], "neurons, over the limit"),
    (["simulate", "{d}/deep.toml"], "nested more than"),
    (["predict", "{d}/deep.json", "{d}/log.csv"], "nested more than"),
    (["sweep", "{d}/deep.toml"], "nested more than"),
    (["report", "{d}/deep.toml"], "nested more than"),
]


def _value_files(d):
    fsnn = SCENARIO.replace('kind = "pd"', 'kind = "pd_fsnn"\ninputs = ["q_d", "q_d_dot"]')
    (d / "harm.toml").write_text(fsnn.replace("lam = 15.0", "lam = 15.0\nn_harmonics = 1000000"))
    (d / "wide.toml").write_text(fsnn.replace("lam = 15.0", "lam = 15.0\nn_harmonics = 3000"))
    (d / "deep.toml").write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    (d / "deep.json").write_text(_deep_json(100_000))


@pytest.mark.parametrize("argv,fragment", VALUE_CASES, ids=[f"{c[0][0]}-{i}" for i, c in enumerate(VALUE_CASES)])
def test_malformed_values_are_one_line(d, capsys, argv, fragment):
    _value_files(d)
    code, _, err = run(capsys, [a.format(d=d) for a in argv])
    assert_bad(code, err, fragment)
    assert not (d / "m.json").exists()


def test_check_gains_extremes_in_range_answer(capsys):
    # the edges of the accepted range give an answer (0 or 3), never a traceback
    for args in (["1e9", "1e9", "1e9", "1e9"], ["1e-9", "1e-9", "1e-9", "1e-9"], ["1e-9", "1e9", "1e9", "1e-9"]):
        code, _, err = run(capsys, ["check-gains", "--inertia", args[0], "--kv", args[1], "--lambda", args[2],
                                    "--eps-bound", args[3], "--no-certificate"])
        assert code in (0, 3) and "Traceback" not in err, err


def _rehashed(doc, path, value):
    from fsnn_toolbox.model.modelfile import _digest

    doc = copy.deepcopy(doc)
    x = doc
    for k in path[:-1]:
        x = x[k]
    if value is KeyError:
        del x[path[-1]]
    else:
        x[path[-1]] = value
    doc["content_sha256"] = _digest(doc)
    return doc


SCHEMA_CASES = [
    (("weights", 0), "0.5", "key 'weights[0]': input should be a valid number"),
    (("weights", 1), True, "key 'weights[1]'"),
    (("weights", 0), None, "key 'weights[0]'"),
    (("weights",), [1.0], "weights has 1 numbers"),
    (("schema_version",), 1.0, "key 'schema_version': input should be a valid integer"),
    (("schema_version",), True, "key 'schema_version'"),
    (("basis", "n_harmonics"), [1.5], "key 'basis.n_harmonics[0]': input should be a valid integer"),
    (("basis", "n_harmonics"), ["1"], "key 'basis.n_harmonics[0]'"),
    (("basis", "n_harmonics"), [2], "basis.n_neurons is 3, but product form"),
    (("basis", "n_neurons"), 4, "basis.n_neurons is 4"),
    (("basis", "domain"), [[1.0, 0.0]], "basis.domain[0]"),
    (("basis", "domain"), [[0.0]], "key 'basis.domain[0]'"),
    (("basis", "base_frequency"), [0.0], "key 'basis.base_frequency[0]': input should be greater than 0"),
    (("basis", "form"), "wavelet", "key 'basis.form'"),
    (("basis", "jump"), ["v"], "basis.jump names 'v'"),
    (("inputs",), ["v"], "inputs ['v'] differ from basis.inputs"),
    (("inputs",), "q", "key 'inputs': input should be a valid list"),
    (("linear_coefficients",), [1.0], "linear_coefficients has 1 numbers"),
    (("target",), "prediction", "target 'prediction' is reserved"),
    (("target",), "q", "target 'q' is also a regressor"),
    (("target",), 3, "key 'target'"),
    (("estimator", "epochs"), 1.5, "key 'estimator.epochs'"),
    (("estimator", "shuffle"), 0, "key 'estimator.shuffle'"),
    (("estimator", "ridge"), -1.0, "key 'estimator.ridge'"),
    (("estimator", "n_linear"), 1, "estimator.n_linear is 1"),
    (("estimator", "extra"), 1, "key 'estimator.extra'"),
    (("units", "q"), 5, "key 'units.q'"),
    (("fit", "loss_history"), ["x"], "key 'fit.loss_history[0]'"),
    (("metrics", "estimation", "rmse"), "low", "key 'metrics.estimation.rmse'"),
    (("feature_names",), ["1"], "feature_names has 1 names"),
    (("toolbox_version",), 0.1, "key 'toolbox_version'"),
    (("extra_key",), 1, "unknown key(s) ['extra_key']"),
    (("basis",), KeyError, "missing key 'basis'"),
]


@pytest.mark.parametrize("path,value,fragment", SCHEMA_CASES,
                         ids=[".".join(map(str, c[0])) + f"={c[1]!r}"[:20] for c in SCHEMA_CASES])
def test_mistyped_model_file_with_recomputed_hash_is_refused(d, capsys, model_file, path, value, fragment):
    doc = json.loads(model_file.read_text())
    (d / "m2.json").write_text(json.dumps(_rehashed(doc, path, value)))
    code, _, err = run(capsys, ["predict", d / "m2.json", d / "log.csv", "-o", d / "p.csv"])
    assert_bad(code, err, fragment)
    assert not (d / "p.csv").exists()


def test_the_schema_accepts_every_file_the_toolbox_writes(tmp_path):
    from fsnn_toolbox.model import FSNNRegressor, save_model
    from fsnn_toolbox.model.modelfile import load_model

    rng = np.random.default_rng(1)
    X = np.c_[rng.uniform(-1, 1, 200), rng.uniform(-1, 1, 200), rng.normal(size=200)]
    y = np.sign(X[:, 0]) + 0.3 * X[:, 2]
    for kw in ({}, {"form": "tensor"}, {"jump": [0], "jump_kind": "stribeck"}, {"method": "delta", "epochs": 2},
               {"n_harmonics": [1, 3], "ridge": 0.1}):
        m = FSNNRegressor(**{"n_harmonics": 2, **kw}, n_linear=1).fit(X, y)
        save_model(m, tmp_path / "m.json", target="y")
        np.testing.assert_allclose(load_model(tmp_path / "m.json").predict(X[:5]), m.predict(X[:5]))


# ---------------------------------------------------------------- 5. size limits

@pytest.mark.slow
def test_memory_guard_estimate_is_within_1_5x_of_the_measured_peak():
    import tracemalloc
    import warnings

    from fsnn_toolbox.model import FSNNRegressor
    from fsnn_toolbox.model import basis as B

    rng = np.random.default_rng(0)
    for rows, harmonics in ((300, 300), (300, 500), (4000, 250)):
        X = rng.uniform(-1, 1, (rows, 1))
        y = np.sign(X[:, 0])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            FSNNRegressor(2).fit(X, y)
            tracemalloc.start()
            m = FSNNRegressor(harmonics).fit(X, y)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
        n = m.basis_.n_neurons
        est = 8 * max(rows * n + 2 * n * n, B._GRAM_COPIES * n * n)
        assert peak / 1.5 <= est <= 1.5 * peak, (rows, harmonics, est, peak)


def test_fit_past_the_memory_limit_is_refused_before_allocating(d, capsys, monkeypatch):
    monkeypatch.setenv("FSNN_MEMORY_LIMIT", str(200 * 2**20))
    code, _, err = run(capsys, ["fit", d / "log.csv", *FIT[:4], "--harmonics", "3000", "-o", d / "m.json"])
    assert_bad(code, err, "GiB to fit, over the limit")
    assert not (d / "m.json").exists()


@pytest.mark.slow
def test_closed_loop_basis_too_large_for_the_run_is_refused(d, capsys, monkeypatch):
    fsnn = SCENARIO.replace('kind = "pd"', 'kind = "pd_fsnn"\ninputs = ["q_d", "q_d_dot"]\nn_harmonics = 20')
    (d / "f.toml").write_text(fsnn)
    monkeypatch.setenv("FSNN_MAX_NEURON_STEPS", "1e5")
    code, _, err = run(capsys, ["simulate", d / "f.toml"])
    assert_bad(code, err, "neuron-steps, over the limit")
    monkeypatch.setenv("FSNN_MAX_NEURON_STEPS", "1e9")
    code, _, err = run(capsys, ["simulate", d / "f.toml"])
    assert code == 0, err


@pytest.mark.parametrize("env,fragment", [("FSNN_MAX_STEPS", "steps, over the limit of 1000"),
                                          ("FSNN_MAX_LOG_VALUES", "would log"),
                                          ("FSNN_MAX_SWEEP_STEPS", "in total, over the limit")])
def test_sweep_applies_the_run_limits_per_run_and_in_total(d, capsys, monkeypatch, env, fragment):
    monkeypatch.setenv(env, "1000")
    code, _, err = run(capsys, ["sweep", ROOT / "reports/sweeps/quick_grid.toml", "--out", d / "out"])
    assert_bad(code, err, fragment)
    assert not (d / "out").exists()


# ---------------------------------------------------------------- 6. silent accepts

SILENT = [
    (["fit", "{d}/log.csv", *FIT, "--learning-rate", "0.1", "-o", "{d}/m.json"], "--learning-rate is an option of the delta"),
    (["fit", "{d}/log.csv", *FIT, "--epochs", "5", "-o", "{d}/m.json"], "--epochs is an option of the delta"),
    (["fit", "{d}/log.csv", *FIT, "--seed", "5", "-o", "{d}/m.json"], "--seed is an option of the delta"),
    (["fit", "{d}/log.csv", *FIT, "--method", "delta", "--learning-rate", "0.1", "--learning-rate-fraction",
      "0.2", "-o", "{d}/m.json"], "not both"),
    (["fit", "{d}/log.csv", *FIT, "--jump-kind", "stribeck", "-o", "{d}/m.json"], "--jump-kind needs --jump"),
    (["fit", "{d}/pred.csv", "--target", "prediction", "--input", "q", "-o", "{d}/m.json"], "reserved"),
    (["fit", "{d}/log.csv", "--target", "q", "--input", "q", "-o", "{d}/m.json"], "also an --input"),
    (["simulate", "{d}/neg.toml"], "metrics.first_window must be a window length > 0"),
    (["simulate", "{d}/long.toml"], "metrics.last_window = 50 s is longer than the run"),
]


@pytest.mark.parametrize("argv,fragment", SILENT, ids=[f"{c[0][0]}-{i}" for i, c in enumerate(SILENT)])
def test_silent_accepts_are_errors(d, capsys, argv, fragment):
    (d / "pred.csv").write_text(LOG.replace("tau", "prediction"))
    (d / "neg.toml").write_text(SCENARIO + "[metrics]\nfirst_window = -1.0\n")
    (d / "long.toml").write_text(SCENARIO + "[metrics]\nlast_window = 50.0\n")
    code, _, err = run(capsys, [a.format(d=d) for a in argv])
    assert_bad(code, err, fragment)
    assert not (d / "m.json").exists()


def test_metric_windows_of_an_overridden_run_are_clipped_not_refused():
    from fsnn_toolbox.sim import load_scenario

    sc = load_scenario("paper_pd").with_overrides({"time.duration": 1.0})
    assert sc.metrics["last_window"] == 5.0 and sc.time.duration == 1.0


def test_every_shipped_file_still_loads():
    from fsnn_toolbox.report import load_recipe
    from fsnn_toolbox.sim import builtin_scenarios, load_scenario
    from fsnn_toolbox.sweep import load_sweep

    for name in builtin_scenarios():
        load_scenario(name)
    for p in sorted((ROOT / "reports").glob("*.toml")):
        load_recipe(p)
    for p in sorted((ROOT / "reports" / "scenarios").glob("*.toml")):
        load_scenario(p)
    for p in sorted((ROOT / "reports" / "sweeps").glob("*.toml")):
        load_sweep(p)
    assert (DATASETS / "brake_wheel.csv").exists()


@pytest.mark.slow
def test_output_to_a_closed_pipe_stops_quietly(d):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    shell = (f"{sys.executable} -m fsnn_toolbox.cli fit {d / 'log.csv'} {' '.join(FIT)} -o /dev/stdout --json "
             "| head -c 10 > /dev/null; echo \"status ${PIPESTATUS[0]}\" >&2")
    r = subprocess.run(["bash", "-c", shell], text=True, capture_output=True, env=env, timeout=120)
    # whether the reader is already gone when the fit writes is a race: a quiet stop (141), a
    # complete write (0), or one line naming the broken output (2) — never a traceback
    lines = r.stderr.strip().splitlines()
    assert "Traceback" not in r.stderr and lines[-1] in ("status 141", "status 0", "status 2"), r.stderr
    assert len(lines) <= 2 and (lines[-1] != "status 2" or "Broken pipe" in lines[0]), r.stderr


def test_report_moments_after_the_run_and_long_windows_are_warnings():
    import types
    import warnings

    from fsnn_toolbox.errors import FSNNWarning
    from fsnn_toolbox.report.recipe import ClosedLoopSpec, RunSpec
    from fsnn_toolbox.report.study import _closed_loop

    rec = types.SimpleNamespace(source="r.toml", closed_loop=ClosedLoopSpec(
        runs=[RunSpec(scenario="paper_n2", label="n2", overrides={})], duration=1.0,
        moments=[0.5, 50.0], window=10.0))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parts = _closed_loop(rec, lambda _m: None)
    msgs = [str(w.message) for w in caught if issubclass(w.category, FSNNWarning)]
    assert any("closed_loop.moments: 50 s is after the end of run 'n2'" in m for m in msgs), msgs
    assert any("closed_loop.window = 10 s is longer than run 'n2'" in m for m in msgs), msgs
    assert [round(m[0], 6) for m in parts[0].moments] == [0.5]
