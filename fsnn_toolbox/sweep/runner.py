"""Run a sweep: chunks of runs on the compiled batch, locally or on Dask, written as they finish.

A sweep's output folder ``OUT/<name>/`` holds

* ``spec.json`` — the canonical spec and its hash;
* ``chunks/<hash16>-<index>.parquet`` (``.csv`` without pyarrow) — one file per finished
  chunk, written atomically (temporary file, then rename), so an interrupted sweep keeps
  every finished chunk and a rerun of the same spec skips them (a chunk is reused only when
  its file name carries the spec's hash and its ``run`` column is the chunk's runs);
* ``runs.parquet`` (or ``runs.csv``) — one row per run: its index, its parameter values
  (one column per dotted key) and its figures (:data:`~fsnn_toolbox.sweep.spec.FIGURES`);
* ``summary.json`` — the :class:`~fsnn_toolbox.sweep.summary.RobustnessSummary`.

Local and Dask execution call the same :func:`run_chunk`, whose rows depend only on the
spec and the run indices (seeds from ``(seed, run)``, per-run reductions in the kernel), so
both give the same table bit for bit.
"""

from __future__ import annotations

import io
import json
import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._files import write_bytes_atomic, write_text_atomic
from .._json import to_jsonable
from .._repr import short_repr
from ..errors import ConfigError, MissingExtraError, ParameterError
from .spec import SweepSpec

__all__ = ["run_chunk", "run_sweep", "SweepResult", "read_runs", "result_format"]

_DASK_HINT = "Dask execution needs dask.distributed: pip install 'fsnn_toolbox[dask]'"


def result_format() -> str:
    """``"parquet"`` when pyarrow is installed, else ``"csv"``."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return "csv"
    return "parquet"


def _bound(spec: SweepSpec, sc: Any) -> tuple[float, float, float]:
    """``(r_bound, e_bound, slack scale)`` of one run's scenario (NaN when not computable)."""
    from ..design import LoopDescription, ultimate_bounds

    pl, c = sc.plant, sc.controller
    fr = pl.effective_friction
    brk = 0.0 if fr is None else float(fr.breakaway)
    eps = brk if spec.eps_bound == "breakaway" else float(spec.eps_bound)
    wb = None if not math.isfinite(spec.w_bound) else spec.w_bound
    try:
        b = ultimate_bounds(LoopDescription.from_scenario(
            sc, eps_bound=eps, disturbance_bound=spec.disturbance_bound, w_bound=wb, owner="sweep"))
    except ParameterError:
        return math.nan, math.nan, math.nan
    a = c.kv + pl.damping
    return b.r_radius, b.e_bound, (max(brk, eps) + spec.disturbance_bound) / a if a > 0 else math.nan


def run_chunk(spec: SweepSpec, start: int, stop: int, *, threads: int | None = None) -> Any:
    """Simulate runs ``start <= i < stop`` of a sweep and return their rows.

    The runs go to the sim stage's batch runner (:func:`fsnn_toolbox.sim.batch.run_families`:
    one compiled call per group of runs sharing a time base and an FSNN basis); each run's
    figures are the kernel's accumulators for it (no log is kept).

    Parameters
    ----------
    spec : SweepSpec
    start, stop : int
        Run indices (``stop`` excluded).
    threads : int, optional
        numba threads for this call (Dask workers use 1); default: numba's setting.

    Returns
    -------
    pandas.DataFrame
        One row per run, columns ``run, grid_point, sample``, the swept keys, then the
        figures (see :data:`~fsnn_toolbox.sweep.spec.FIGURES`) and ``status``.
    """
    import pandas as pd

    from ..sim import layout as L
    from ..sim.batch import run_families
    from ..sim.layout import STATUS_TEXT
    from ..sim.simulator import pack_scenario

    vals = spec.run_values(start, stop)
    n = stop - start
    scenarios = [spec.scenario_for(vals, j) for j in range(n)]
    packs = [pack_scenario(s) for s in scenarios]
    for s, p in zip(scenarios, packs):
        if p.pm is not None:
            raise ConfigError(f"sweep: run {s.name!r} has a model plant (plant.model), which the sweep's "
                              "batch does not run; simulate it with fsnn simulate")
    out = run_families(packs, threads=threads)
    acc, status = out.acc, out.status

    def rms(s: np.ndarray, c: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(c > 0, np.sqrt(s / np.where(c > 0, c, 1.0)), np.nan)

    def fig(name: str) -> np.ndarray:
        return acc[:, L.ACC_NAMES.index(name)]

    rows = fig("n")  # log instants of each run
    codes = status[:, L.ST_CODE].astype(int)
    diverged = codes != 0
    cols: dict[str, Any] = {k: vals[k] for k in ("run", "grid_point", "sample")}
    for par in spec.parameters:
        # the value applied to the key (factor x scenario value when relative)
        cols[par.column] = vals[par.column] * spec._base[par.key] if par.relative else vals[par.column]
    slips = fig("slips_last")
    with np.errstate(invalid="ignore", divide="ignore"):
        cols["rms_e_last"] = rms(fig("sse_last"), fig("n_last"))
        cols["max_e_last"] = fig("max_e_last").copy()
        cols["rms_e"] = rms(fig("sse"), rows)
        cols["max_abs_e"] = fig("max_e").copy()
        cols["rms_tau"] = np.where(rows > 0, np.sqrt(fig("ss_tau") / np.where(rows > 0, rows, 1.0)), np.nan)
        cols["max_tau"] = fig("max_tau").copy()
        cols["fsnn_friction_rmse_last"] = rms(fig("sse_friction_last"), fig("n_last"))
        cols["w_norm_final"] = out.w_norm
        cols["stick_fraction"] = np.where(rows > 0, fig("n_stuck") / np.where(rows > 0, rows, 1.0), np.nan)
        cols["sup_r_last"] = fig("sup_r_last").copy()
        cols["eps_realised"] = fig("eps_realised").copy()
        qlo, qhi = fig("q_min_last"), fig("q_max_last")
        cols["q_amplitude_last"] = np.where(qhi >= qlo, 0.5 * (qhi - qlo), np.nan)
        cols["slips_last"] = slips.astype(np.int64)
        cols["slip_interval_last"] = np.where(slips > 1, (fig("slip_last") - fig("slip_first"))
                                              / np.where(slips > 1, slips - 1, 1.0), np.nan)
    cols["hunting_last"] = cols["slips_last"] >= 2
    bounds = np.array([_bound(spec, s) for s in scenarios]).reshape(n, 3)
    a = np.array([s.controller.kv + s.plant.damping for s in scenarios])
    tol = spec.rtol
    cols["r_bound"] = bounds[:, 0]
    cols["e_bound"] = bounds[:, 1]
    sup_r = cols["sup_r_last"]
    with np.errstate(invalid="ignore", divide="ignore"):
        slack = tol * bounds[:, 2]
        cols["bound_held"] = ~diverged & np.isfinite(bounds[:, 0]) & (sup_r <= bounds[:, 0] * (1 + tol) + slack)
        real = np.where(a > 0, cols["eps_realised"] / np.where(a > 0, a, 1.0), np.nan)
        cols["realised_ratio"] = sup_r / real
        cols["realised_bound_held"] = ~diverged & (sup_r <= real * (1 + spec.realised_rtol) + slack)
        cols["design_meets_spec"] = np.isfinite(bounds[:, 1]) & (bounds[:, 1] <= spec.e_max)
    ok = ~diverged
    if math.isfinite(spec.e_max):
        ok = ok & (cols["max_e_last"] <= spec.e_max)
    if math.isfinite(spec.rms_e_max):
        ok = ok & (cols["rms_e_last"] <= spec.rms_e_max)
    cols["meets_spec"] = ok
    cols["diverged"] = diverged
    cols["stopped_at_s"] = np.where(diverged, status[:, L.ST_TIME], np.nan)
    cols["status"] = [STATUS_TEXT[c] for c in codes]
    return pd.DataFrame(cols)


# ------------------------------------------------------------------------ chunk files
class _Store:
    def __init__(self, out: Path, spec: SweepSpec, fmt: str) -> None:
        self.dir = out / spec.name
        self.chunks = self.dir / "chunks"
        self.spec = spec
        self.fmt = fmt
        self.tag = spec.hash[:16]

    def path(self, i: int) -> Path:
        return self.chunks / f"{self.tag}-{i:06d}.{self.fmt}"

    def write(self, i: int, df: Any) -> None:
        write_frame(df, self.path(i), self.fmt)

    def read(self, i: int) -> Any | None:
        p = self.path(i)
        if not p.exists():
            return None
        try:
            df = read_frame(p, self.fmt)
        except Exception:  # noqa: BLE001 - an unreadable chunk is recomputed
            return None
        start, stop = self.spec.chunk_bounds(i)
        if "run" not in df or not np.array_equal(df["run"].to_numpy(), np.arange(start, stop)):
            return None
        return df


def write_frame(df: Any, path: Path, fmt: str) -> None:
    """Write a table atomically as Parquet or CSV (floats round-trip exactly)."""
    if fmt == "parquet":
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        write_bytes_atomic(path, buf.getvalue())
    else:
        write_text_atomic(path, df.to_csv(index=False))


def read_frame(path: Path, fmt: str | None = None) -> Any:
    """Read a table written by :func:`write_frame` (format from the suffix by default)."""
    import pandas as pd

    fmt = fmt or Path(path).suffix.lstrip(".")
    if fmt == "parquet":
        return pd.read_parquet(path)
    if int(pd.__version__.split(".")[0]) < 3:
        # pandas < 3 parses floats with a fast, not always round-trip exact, parser
        return pd.read_csv(path, float_precision="round_trip")
    return pd.read_csv(path)


def read_runs(folder: str | Path) -> Any:
    """The ``runs`` table of a finished sweep folder (``OUT/<name>``) as a DataFrame.

    Parameters
    ----------
    folder : path-like
        The sweep's folder.

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ConfigError
        When the folder holds no finished sweep.
    """
    d = Path(folder)
    for fmt in ("parquet", "csv"):
        p = d / f"runs.{fmt}"
        if p.exists():
            return read_frame(p, fmt)
    raise ConfigError(f"{d}: no runs.parquet or runs.csv (not a finished sweep folder)")


@short_repr("name=spec.name", "n_runs=spec.n_runs", "chunks_run", "chunks_reused", "folder", "elapsed_s")
@dataclass
class SweepResult:
    """A finished sweep.

    Attributes
    ----------
    spec : SweepSpec
    runs : pandas.DataFrame
        One row per run (parameters and figures).
    summary : RobustnessSummary
    folder : pathlib.Path
        ``OUT/<name>``.
    runs_path, summary_path : pathlib.Path
    chunks_run, chunks_reused : int
        Chunks computed in this call, and finished chunks found from an earlier call.
    scheduler : str
        ``"local (numba, N threads)"`` or the Dask scheduler address and worker count.
    elapsed_s : float
        Wall time of the call, s.
    runs_per_s : float
        Runs computed in this call per second of wall time.
    extra : dict
        Anything else the run recorded (e.g. the Dask cluster's description).
    """

    spec: SweepSpec
    runs: Any
    summary: Any
    folder: Path
    runs_path: Path
    summary_path: Path
    chunks_run: int
    chunks_reused: int
    scheduler: str
    elapsed_s: float
    runs_per_s: float
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: where the files are, how it ran, and the summary."""
        return {
            "name": self.spec.name, "spec_hash": self.spec.hash, "n_runs": self.spec.n_runs,
            "n_chunks": self.spec.n_chunks, "chunks_run": self.chunks_run,
            "chunks_reused": self.chunks_reused, "scheduler": self.scheduler,
            "elapsed_s": self.elapsed_s, "runs_per_s": self.runs_per_s,
            "folder": str(self.folder), "runs_path": str(self.runs_path),
            "summary_path": str(self.summary_path), "summary": self.summary.to_dict(), **self.extra,
        }


def _dask_client(scheduler: str, workers: int | None, timeout: float,
                 processes: bool = False) -> tuple[Any, Any, str]:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise MissingExtraError(_DASK_HINT) from None
    if scheduler == "local":
        import dask

        # the workers' statistical profiler samples every thread every 10 ms: pure overhead
        # for long compiled tasks
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            if processes:
                nw = int(workers or 2)
                cluster = LocalCluster(n_workers=nw, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
                what = f"{nw} worker processes x 1 thread"
            else:
                # worker threads in this process: the kernel releases the GIL, so they run
                # in parallel with no worker process to start (no interpreter, imports and
                # kernel cache to load per worker); one more than the cores, so one chunk's
                # Python work overlaps the others' kernels (as the local path)
                import numba

                nw = int(workers or int(numba.config.NUMBA_NUM_THREADS) + 1)
                cluster = LocalCluster(n_workers=nw, threads_per_worker=1, processes=False,
                                       dashboard_address=None)
                what = f"{nw} worker threads in this process"
        client = Client(cluster)
        return client, cluster, f"dask LocalCluster ({what})"
    from .probe import probe_scheduler

    probe_scheduler(scheduler, timeout)  # a silent or non-Dask server fails here, in time
    try:
        client = Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({exc})") from None
    nw = len(client.scheduler_info().get("workers", {}))
    return client, None, f"dask scheduler {scheduler} ({nw} workers)"


#: chunks in flight beyond the core count on the local path (see :func:`_local_chunks`)
_EXTRA_CHUNKS = 1


def _local_chunks(spec: SweepSpec, todo: list[int], nthreads: int) -> Any:
    """Yield ``(i, rows)`` for the chunks ``todo``, computed in this process on ``nthreads``
    cores.

    With two or more cores and more than one chunk, ``nthreads + 1`` chunks run at a time in
    Python threads, each kernel on one numba thread: the compiled kernel releases the GIL,
    so one chunk's Python work (building and packing its runs, its table) overlaps the other
    chunks' kernels instead of leaving the cores idle.  A chunk's rows do not depend on the
    thread count (:func:`run_chunk`), so the table is the same bit for bit; chunks are
    yielded as they finish.  On an interrupt the chunks not started are cancelled.
    """
    conc = min(len(todo), nthreads + _EXTRA_CHUNKS) if nthreads >= 2 else 1
    if conc <= 1:
        for i in todo:
            s, e = spec.chunk_bounds(i)
            yield i, run_chunk(spec, s, e, threads=nthreads)
        return
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

    pool = ThreadPoolExecutor(max_workers=conc, thread_name_prefix="fsnn-sweep")
    pending: dict[Any, int] = {}
    queue = list(todo)
    try:
        while queue or pending:
            while queue and len(pending) < conc:
                i = queue.pop(0)
                s, e = spec.chunk_bounds(i)
                pending[pool.submit(run_chunk, spec, s, e, threads=1)] = i
            finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=lambda f: pending[f]):
                i = pending.pop(fut)
                yield i, fut.result()
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def run_sweep(spec: SweepSpec, out: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, fmt: str | None = None,
              progress: Callable[[int, int], None] | None = None,
              connect_timeout: float = 20.0, allow_long: bool = False,
              processes: bool = False) -> SweepResult:
    """Run (or resume) a sweep and write its results.

    Parameters
    ----------
    spec : SweepSpec
    out : path-like
        Output root; the sweep writes ``out/<spec.name>/``.
    scheduler : str, optional
        None: local, on the compiled batch with ``workers`` numba threads (default every
        core).  ``"local"``: a Dask LocalCluster of ``workers`` single-threaded workers,
        threads in this process (default one more than the cores) or, with ``processes``,
        worker processes (default 2).  Otherwise the address of a running Dask scheduler
        (``tcp://host:8786``); its workers need fsnn_toolbox installed.
    workers : int, optional
        Threads (local; capped at numba's ``NUMBA_NUM_THREADS``) or LocalCluster workers,
        >= 1; ignored for a running cluster.
    fmt : {"parquet", "csv"}, optional
        Table format; default Parquet when pyarrow is installed, CSV otherwise.
    progress : callable, optional
        Called as ``progress(runs_done, runs_to_do)`` after each chunk computed in this call.
    connect_timeout : float
        Seconds to wait for a Dask scheduler given by address.
    allow_long : bool
        Run even past the per-run and total size limits (:mod:`fsnn_toolbox.sweep.limits`).
    processes : bool
        With ``scheduler="local"``: worker processes instead of worker threads (each
        process starts an interpreter and loads the kernels: seconds; threads share this
        process's, and the compiled kernel runs without the GIL).

    Returns
    -------
    SweepResult

    Raises
    ------
    MissingExtraError
        A Dask scheduler was asked for without dask installed.
    KeyboardInterrupt
        Passed on after the chunks already finished are on disk (a rerun resumes).
    """
    import numba
    import pandas as pd

    from .summary import summarize

    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ParameterError(f"The 'workers' parameter of run_sweep must be an int >= 1. Got {workers!r} instead.")
    fmt = fmt or result_format()
    if fmt not in ("parquet", "csv"):
        raise ParameterError(f"The 'fmt' parameter of run_sweep must be 'parquet' or 'csv'. Got {fmt!r} instead.")
    if fmt == "parquet" and result_format() != "parquet":
        raise MissingExtraError("Parquet output needs pyarrow: pip install 'fsnn_toolbox[dask]' (or pyarrow)")
    from .limits import check_sweep_size

    check_sweep_size(spec, allow_long=allow_long)
    t0 = _time.perf_counter()
    store = _Store(Path(out), spec, fmt)
    meta = {"spec_hash": spec.hash, "n_runs": spec.n_runs, "n_chunks": spec.n_chunks,
            "format": fmt, "spec": spec.to_dict()}
    write_text_atomic(store.dir / "spec.json", json.dumps(meta, indent=2, allow_nan=False) + "\n")
    frames: dict[int, Any] = {}
    for i in range(spec.n_chunks):
        df = store.read(i)
        if df is not None:
            frames[i] = df
    reused = len(frames)
    todo = [i for i in range(spec.n_chunks) if i not in frames]
    total = sum(spec.chunk_bounds(i)[1] - spec.chunk_bounds(i)[0] for i in todo)
    done = 0
    if progress is not None:
        progress(0, total)
    if scheduler is None:
        nthreads = int(workers or numba.config.NUMBA_NUM_THREADS)
        nthreads = min(nthreads, int(numba.config.NUMBA_NUM_THREADS))
        desc = f"local (numba, {nthreads} threads)"
        for i, df in _local_chunks(spec, todo, nthreads):
            store.write(i, df)
            frames[i] = df
            s, e = spec.chunk_bounds(i)
            done += e - s
            if progress is not None:
                progress(done, total)
    else:
        client, cluster, desc = _dask_client(scheduler, workers, connect_timeout, processes)
        futures: list[Any] = []
        try:
            if todo:
                from dask.distributed import as_completed

                spec_f = client.scatter(spec, broadcast=True)
                fmap = {}
                for i in todo:
                    s, e = spec.chunk_bounds(i)
                    fut = client.submit(run_chunk, spec_f, s, e, threads=1, pure=False,
                                        key=f"fsnn-sweep-{store.tag}-{i:06d}-{_time.time_ns()}")
                    fmap[fut.key] = i
                    futures.append(fut)
                for fut in as_completed(futures):
                    i = fmap[fut.key]
                    df = fut.result()
                    store.write(i, df)
                    frames[i] = df
                    s, e = spec.chunk_bounds(i)
                    done += e - s
                    fut.release()
                    if progress is not None:
                        progress(done, total)
        finally:
            for fut in futures:
                fut.cancel()
            client.close()
            if cluster is not None:
                cluster.close()
    runs = pd.concat([frames[i] for i in range(spec.n_chunks)], ignore_index=True)
    runs_path = store.dir / f"runs.{fmt}"
    write_frame(runs, runs_path, fmt)
    summary = summarize(runs, spec)
    summary_path = store.dir / "summary.json"
    write_text_atomic(summary_path, json.dumps(to_jsonable(summary.to_dict()), indent=2, allow_nan=False) + "\n")
    el = _time.perf_counter() - t0
    return SweepResult(spec=spec, runs=runs, summary=summary, folder=store.dir, runs_path=runs_path,
                       summary_path=summary_path, chunks_run=len(todo), chunks_reused=reused,
                       scheduler=desc, elapsed_s=el, runs_per_s=done / el if el > 0 else math.nan)

