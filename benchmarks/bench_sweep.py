"""Benchmarks of the sweep stage (issue 8); every ratio is measured in the same run.

The sweep is ``reports/sweeps/paper_friction_gains.toml``: the paper's scenario
(``paper_n2``, 40 s, 17 neurons, h = 1e-3 s, 40 000 steps per loop) over the friction
level, K_v, lambda, the learning-rate fraction and the plant inertia.

1. Scaling: the first ``--scaling-runs`` runs through :func:`run_chunk` with
   ``numba.set_num_threads(1)`` and ``(2)`` (no file output); the rows must be identical.
2. Local: the whole sweep (``--runs``, default 10^4) with :func:`run_sweep` on every core
   (chunk files, resume bookkeeping and the summary included): runs/s; then the same chunks
   one after the other through :func:`run_chunk` on every core (the local path before
   issue 28 overlapped one chunk's Python work with the others' kernels).
3. Dask: the same sweep on a two-worker LocalCluster (processes, one thread each) that is
   already running (its address passed as ``scheduler``), so the figure is the per-chunk
   overhead (serialisation, scheduling, result transfer); the local sweep is timed again
   after it (the machine is shared) and the overhead is against the mean of both local
   times; then once more with ``scheduler="local"`` (cluster start included: worker threads
   in this process, the default) and with ``processes=True`` (worker processes).
   the issue's goal is < 10 % at 10^4 runs.  The tables must be identical bit for bit.
4. Interrupt and resume: ``fsnn sweep`` in a subprocess, SIGINT once 40 % of the chunk
   files are on disk, then the same command again: the finished chunks are reused and the table
   equals the uninterrupted one.

Run: ``python benchmarks/bench_sweep.py [--runs 10000] [--scaling-runs 1000] [--quick]``
(``--quick``: 400 runs, for a smoke test).  Writes under ``benchmarks/out/sweep/``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

SPEC = Path(__file__).resolve().parent.parent / "reports" / "sweeps" / "paper_friction_gains.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--scaling-runs", type=int, default=1000)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "out" / "sweep"))
    ap.add_argument("--skip-resume", action="store_true")
    a = ap.parse_args()
    if a.quick:
        a.runs, a.scaling_runs = 400, 100
    import numba
    import pandas as pd
    from dask.distributed import Client, LocalCluster

    from fsnn_toolbox.sweep import load_sweep, run_chunk, run_sweep

    out = Path(a.out)
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    text = SPEC.read_text().replace("samples = 10000", f"samples = {a.runs}")
    spec_file = out / "paper_friction_gains.toml"
    spec_file.write_text(text)
    spec = load_sweep(spec_file)
    spec = dataclasses.replace(spec, source=str(spec_file))
    ncores = numba.config.NUMBA_NUM_THREADS
    print(f"sweep {spec.name}: {spec.n_runs} runs x {spec.scenario.time.n_steps} steps "
          f"({spec.scenario.time.duration:g} s at h = {spec.scenario.time.step:g} s), "
          f"{spec.n_chunks} chunks of {spec.chunk_size}; {ncores} cores; "
          f"load average {os.getloadavg()[0]:.2f} at start")
    t = time.perf_counter()
    run_chunk(spec, 0, 2, threads=1)
    print(f"warm-up (numba cache load or compile): {time.perf_counter() - t:.2f} s")

    # 1. scaling
    m = min(a.scaling_runs, spec.n_runs)
    times = {}
    frames = {}
    cpu = {}
    for th in (1, 2):
        t, c = time.perf_counter(), time.process_time()
        frames[th] = run_chunk(spec, 0, m, threads=th)
        times[th] = time.perf_counter() - t
        cpu[th] = (time.process_time() - c) / times[th]
    same = frames[1].equals(frames[2])
    print(f"\n1. scaling over {m} runs: 1 thread {times[1]:.2f} s ({m / times[1]:.1f} runs/s), "
          f"2 threads {times[2]:.2f} s ({m / times[2]:.1f} runs/s): speed-up x{times[1] / times[2]:.2f}; "
          f"rows identical: {same}")
    print(f"   cores actually obtained (process CPU time / wall time): {cpu[1]:.2f} with 1 thread, "
          f"{cpu[2]:.2f} with 2; CPU time per run {1e3 * cpu[1] * times[1] / m:.1f} ms (1 thread), "
          f"{1e3 * cpu[2] * times[2] / m:.1f} ms (2 threads); load average {os.getloadavg()[0]:.2f}")
    steps = spec.scenario.time.n_steps
    print(f"   CPU time per run-step: {1e9 * cpu[1] * times[1] / (m * steps):.1f} ns (1 thread), "
          f"{1e9 * cpu[2] * times[2] / (m * steps):.1f} ns (2 threads)")

    # 2. local
    t, c = time.perf_counter(), time.process_time()
    loc = run_sweep(spec, out / "local")
    t_loc = time.perf_counter() - t
    c_loc = (time.process_time() - c) / t_loc
    print(f"\n2. local, {ncores} threads: {spec.n_runs} runs in {t_loc:.1f} s = "
          f"{spec.n_runs / t_loc:.1f} runs/s ({1e3 * t_loc / spec.n_runs * ncores:.1f} ms per "
          f"run per core, {spec.n_runs * spec.scenario.time.n_steps / t_loc / 1e6:.1f} M steps/s); "
          f"cores obtained {c_loc:.2f}; load average {os.getloadavg()[0]:.2f}")

    # 2b. the chunks one after the other on every core (the local path before issue 28):
    # the kernel only, no files, so a lower bound of that path's time
    t, c = time.perf_counter(), time.process_time()
    for i in range(spec.n_chunks):
        run_chunk(spec, *spec.chunk_bounds(i), threads=ncores)
    t_seq = time.perf_counter() - t
    print(f"   chunks one after the other ({ncores} numba threads each, no files): {t_seq:.1f} s = "
          f"{spec.n_runs / t_seq:.1f} runs/s, CPU {time.process_time() - c:.1f} s; the overlapped "
          f"local path {t_loc:.1f} s, CPU {c_loc * t_loc:.1f} s: x{t_seq / t_loc:.2f}; load average "
          f"{os.getloadavg()[0]:.2f}")

    # 3. dask, on a running cluster, then with the cluster start
    import dask

    with dask.config.set({"distributed.worker.profile.enabled": False}):  # as run_sweep does
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    warm = dataclasses.replace(spec, samples=4, chunk_size=2)
    run_sweep(warm, out / "dask_warm", scheduler=cluster.scheduler_address)
    w0 = client.run(time.process_time)
    t, c = time.perf_counter(), time.process_time()
    dsk = run_sweep(spec, out / "dask", scheduler=cluster.scheduler_address)
    t_dask = time.perf_counter() - t
    c_client = time.process_time() - c
    w1 = client.run(time.process_time)
    c_workers = sum(w1[k] - w0[k] for k in w0)
    client.close()
    cluster.close()
    ident = dsk.runs.equals(loc.runs)
    pd.testing.assert_frame_equal(dsk.runs, loc.runs, check_exact=True)
    # the machine is shared: time the local path again after Dask and compare with the mean
    t, c = time.perf_counter(), time.process_time()
    run_sweep(spec, out / "local2")
    t_loc2 = time.perf_counter() - t
    c_loc2 = time.process_time() - c
    c_ref = 0.5 * (c_loc * t_loc + c_loc2)
    t_ref = 0.5 * (t_loc + t_loc2)
    print(f"\n3. dask, running 2-worker LocalCluster: {t_dask:.1f} s = {spec.n_runs / t_dask:.1f} runs/s; "
          f"local again after it: {t_loc2:.1f} s; overhead vs the mean local time {t_ref:.1f} s: "
          f"{100 * (t_dask / t_ref - 1):+.1f} % (goal < 10 %); tables identical: {ident}; "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"   CPU time: local {c_ref:.1f} s (mean of both), Dask {c_workers:.1f} s in the workers + "
          f"{c_client:.1f} s in the client = {c_workers + c_client:.1f} s: CPU overhead "
          f"{100 * ((c_workers + c_client) / c_ref - 1):+.1f} %")
    import resource

    def cpu_all() -> float:
        # this process and its finished children (a LocalCluster's worker processes, once
        # closed and reaped)
        ch = resource.getrusage(resource.RUSAGE_CHILDREN)
        return time.process_time() + ch.ru_utime + ch.ru_stime

    t, c = time.perf_counter(), cpu_all()
    dsk2 = run_sweep(spec, out / "dask_start", scheduler="local")
    t_dask2, c_dask2 = time.perf_counter() - t, cpu_all() - c
    print(f"   with --scheduler local (cluster start included; {dsk2.scheduler}): {t_dask2:.1f} s, "
          f"overhead {100 * (t_dask2 / t_ref - 1):+.1f} % (goal < 10 %); CPU {c_dask2:.1f} s, "
          f"{100 * (c_dask2 / c_ref - 1):+.1f} %; tables identical: {dsk2.runs.equals(loc.runs)}")
    t, c = time.perf_counter(), cpu_all()
    dsk3 = run_sweep(spec, out / "dask_start_proc", scheduler="local", workers=2, processes=True)
    t_dask3, c_dask3 = time.perf_counter() - t, cpu_all() - c
    print(f"   with --scheduler local --processes (cluster start included; {dsk3.scheduler}): "
          f"{t_dask3:.1f} s, overhead {100 * (t_dask3 / t_ref - 1):+.1f} %; CPU {c_dask3:.1f} s "
          f"(this process and the workers), {100 * (c_dask3 / c_ref - 1):+.1f} %; tables identical: "
          f"{dsk3.runs.equals(loc.runs)}; load average {os.getloadavg()[0]:.2f}")

    # 4. interrupt and resume through the CLI
    if not a.skip_resume:
        cmd = [sys.executable, "-m", "fsnn_toolbox.cli", "sweep", str(spec_file), "--out",
               str(out / "resume"), "--json"]
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        cdir = out / "resume" / spec.name / "chunks"
        t = time.perf_counter()
        # interrupt once 40 % of the chunks are on disk
        while p.poll() is None and len(list(cdir.glob("*.parquet"))) < max(1, int(0.4 * spec.n_chunks)):
            time.sleep(0.05)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate()
        t_int = time.perf_counter() - t
        chunks = sorted(cdir.glob("*.parquet"))
        print(f"\n4. interrupted after {t_int:.0f} s: exit {p.returncode} "
              f"({err.decode().strip().splitlines()[-1] if err else ''}); {len(chunks)} of "
              f"{spec.n_chunks} chunks on disk")
        t = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, check=True)
        t_res = time.perf_counter() - t
        d = json.loads(r.stdout)
        from fsnn_toolbox.sweep import read_runs

        res = read_runs(out / "resume" / spec.name)
        print(f"   rerun: {d['chunks_reused']} chunks reused, {d['chunks_run']} run, {t_res:.1f} s; "
              f"table identical to the uninterrupted one: {res.equals(loc.runs)}")
    s = loc.summary
    print(f"\nsummary: {s.text()}")


if __name__ == "__main__":
    main()
