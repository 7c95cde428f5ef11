"""The Dask path: a two-worker LocalCluster on this machine gives the local table bit for bit."""

from __future__ import annotations

import os

import pandas as pd
import pytest

from fsnn_toolbox.sweep import run_chunk, run_sweep, sweep_from_dict
from tests._support import REQUIRE_ALL, have_module

HAVE_DASK = have_module("distributed") and have_module("pyarrow")
if not HAVE_DASK and REQUIRE_ALL:
    raise RuntimeError("FSNN_REQUIRE_ALL=1 but dask.distributed is not installed: pip install 'fsnn_toolbox[dask]'")

pytestmark = [
    pytest.mark.skipif(not HAVE_DASK, reason="dask.distributed is not installed (pip install 'fsnn_toolbox[dask]')"),
    pytest.mark.slow,
]

SPEC = {
    "sweep": {"name": "d", "scenario": "paper_n2", "seed": 9, "samples": 4, "chunk_size": 3},
    "overrides": {"time.step": 1e-3, "time.duration": 0.4, "metrics.first_window": 0.1,
                  "metrics.last_window": 0.2},
    "grid": {"controller.kv": [1.5, 3.0]},
    "random": {"friction.fc": {"dist": "uniform", "low": 5.0, "high": 15.0, "also": ["friction.fs"]},
               "controller.lam": {"dist": "normal", "mean": 15.0, "std": 2.0}},
    "spec": {"e_max": 0.05},
}


@pytest.mark.slow
def test_local_cluster_two_workers_matches_local(tmp_path):
    from dask.distributed import Client, LocalCluster

    spec = sweep_from_dict(SPEC, source="d.toml")
    local = run_sweep(spec, tmp_path / "local")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            # the workers are separate processes
            pids = client.run(os.getpid)
            assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()
        remote = run_sweep(spec, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert remote.chunks_run == spec.n_chunks == 3
    assert remote.scheduler.startswith("dask scheduler tcp://") and "(2 workers)" in remote.scheduler
    pd.testing.assert_frame_equal(remote.runs, local.runs, check_exact=True)
    assert (tmp_path / "dask" / "d" / "runs.parquet").read_bytes() == (tmp_path / "local" / "d" / "runs.parquet").read_bytes()
    # resuming a Dask sweep locally reuses its chunks (same spec hash, same files)
    again = run_sweep(spec, tmp_path / "dask")
    assert again.chunks_reused == 3 and again.chunks_run == 0
    pd.testing.assert_frame_equal(again.runs, run_chunk(spec, 0, spec.n_runs), check_exact=True)


@pytest.mark.slow
def test_scheduler_local_starts_and_stops_a_cluster(tmp_path):
    spec = sweep_from_dict({**SPEC, "sweep": {**SPEC["sweep"], "samples": 1, "chunk_size": 1}}, source="d.toml")
    res = run_sweep(spec, tmp_path, scheduler="local", workers=2, processes=True)
    assert res.scheduler == "dask LocalCluster (2 worker processes x 1 thread)"
    ref = run_chunk(spec, 0, spec.n_runs)
    pd.testing.assert_frame_equal(res.runs, ref, check_exact=True)
    # the default: worker threads in this process (the kernel runs without the GIL)
    thr = run_sweep(spec, tmp_path / "threads", scheduler="local", workers=3)
    assert thr.scheduler == "dask LocalCluster (3 worker threads in this process)" and thr.chunks_run == spec.n_chunks
    pd.testing.assert_frame_equal(thr.runs, ref, check_exact=True)


def test_unreachable_scheduler_is_a_config_error(tmp_path):
    from fsnn_toolbox.errors import ConfigError

    spec = sweep_from_dict({**SPEC, "sweep": {**SPEC["sweep"], "samples": 1}}, source="d.toml")
    with pytest.raises(ConfigError, match="--scheduler tcp://127.0.0.1:1: cannot reach a Dask scheduler"):
        run_sweep(spec, tmp_path, scheduler="tcp://127.0.0.1:1", connect_timeout=1.0)
