"""``fsnn sweep``: JSON contract, resume, exit statuses and one-line errors."""

from __future__ import annotations

import json

import pytest

from fsnn_toolbox.cli import main
from tests._support import require_module

SPEC = """
[sweep]
name = "cli"
scenario = "paper_n2"
seed = 2
samples = 2
chunk_size = 2

[overrides]
"time.step" = 1e-3
"time.duration" = 0.3
"metrics.first_window" = 0.1
"metrics.last_window" = 0.1

[grid]
"controller.kv" = [1.0, 2.0]

[random]
"friction.fc" = { dist = "uniform", low = 9.0, high = 11.0, also = ["friction.fs"] }

[spec]
e_max = 0.05
"""


@pytest.fixture
def spec(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SPEC)
    return p


def test_json_run_then_resume(spec, tmp_path, capsys):
    require_module("pyarrow", "parquet")
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_runs"] == 4 and d["chunks_run"] == 2 and d["chunks_reused"] == 0
    assert d["scheduler"] == "local (numba, 1 threads)"
    assert (out / "cli" / "runs.parquet").exists() and d["runs_path"].endswith("runs.parquet")
    s = d["summary"]
    assert s["n_runs"] == 4 and [x["parameter"] for x in s["sensitivity"]] != []
    assert main(["sweep", str(spec), "--out", str(out), "--json"]) == 0
    d2 = json.loads(capsys.readouterr().out)
    assert d2["chunks_run"] == 0 and d2["chunks_reused"] == 2 and d2["summary"] == s


def test_human_output_and_csv(spec, tmp_path, capsys):
    assert main(["sweep", str(spec), "--out", str(tmp_path), "--format", "csv"]) == 0
    text = capsys.readouterr().out
    assert "4 runs in 2 chunks" in text and "meeting the spec" in text and "runs.csv" in text
    assert (tmp_path / "cli" / "runs.csv").exists()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--workers", "0"], "--workers must be an int >= 1"),
        (["--scheduler", "somewhere"], "--scheduler must be 'local' or a Dask scheduler address"),
    ],
)
def test_bad_options_exit_2(spec, tmp_path, capsys, args, needle):
    assert main(["sweep", str(spec), "--out", str(tmp_path), *args]) == 2
    assert needle in capsys.readouterr().err


def test_bad_spec_exits_2_with_one_line_naming_the_key(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(SPEC.replace('dist = "uniform"', 'dist = "beta"'))
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    err = cap.err.strip()
    assert err.count("\n") == 0 and "random.friction.fc.dist must be one of" in err
    assert not (tmp_path / "o").exists()


def test_missing_spec_exits_2(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "none.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_processes_flag_reaches_run_sweep(spec, tmp_path, monkeypatch):
    """--processes (worker processes for --scheduler local) is passed to run_sweep; without
    it the LocalCluster is of worker threads."""
    import fsnn_toolbox.sweep as S

    seen = []

    def fake(*args, **kwargs):
        seen.append(kwargs)
        raise KeyboardInterrupt  # stop before any work (the CLI exits 130)

    monkeypatch.setattr(S, "run_sweep", fake)
    for extra, want in (([], False), (["--processes"], True)):
        assert main(["sweep", str(spec), "--out", str(tmp_path), "--scheduler", "local", *extra]) == 130
        assert seen[-1]["processes"] is want and seen[-1]["scheduler"] == "local"
