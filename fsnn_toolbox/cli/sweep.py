"""``fsnn sweep``: run (or resume) a parameter sweep / Monte Carlo study of a scenario."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import compile_notice, emit, input_path, progress

HELP = "sweep a scenario over grids and seeded random draws (locally or on Dask); robustness summary"
DESCRIPTION = (
    "Run every closed loop of SPEC.toml (grids and seeded random draws over scenario "
    "parameters) on the compiled batch kernel, in chunks written atomically to "
    "DIR/<name>/chunks/ as they finish; rerunning the same spec resumes (finished chunks of "
    "the same spec hash are skipped). Writes DIR/<name>/runs.parquet (runs.csv without "
    "pyarrow: one row per run, parameters and figures) and DIR/<name>/summary.json (worst "
    "cases, fraction meeting the spec, rank-correlation sensitivity, where the computed "
    "bounds hold). --scheduler local starts a Dask LocalCluster of --workers threads in this "
    "process (--processes: worker processes); "
    "--scheduler tcp://HOST:PORT uses a running Dask cluster; results are the same bit for "
    "bit as the local path."
)


def _workers(value: str) -> int:
    try:
        n = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--workers must be an int >= 1, got {value!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"--workers must be an int >= 1, got {value!r}")
    return n


def _timeout(value: str) -> float:
    try:
        x = float(value)
    except ValueError:
        x = float("nan")
    if not 0 < x <= 3600:
        raise argparse.ArgumentTypeError(f"--connect-timeout must be a number of seconds in (0, 3600], got {value!r}")
    return x


def _scheduler(value: str) -> str:
    if value == "local" or "://" in value or ":" in value:
        return value
    raise argparse.ArgumentTypeError(
        f"--scheduler must be 'local' or a Dask scheduler address like tcp://host:8786, got {value!r}")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", type=input_path, metavar="SPEC.toml", help="sweep spec (TOML)")
    p.add_argument("--out", metavar="DIR", default="reports/sweeps/out",
                   help="output root; the sweep writes DIR/<name>/ (default reports/sweeps/out)")
    p.add_argument("--scheduler", type=_scheduler, metavar="ADDRESS|local",
                   help="run the chunks on Dask: 'local' starts a LocalCluster, otherwise the "
                        "address of a running scheduler (needs the dask extra)")
    p.add_argument("--workers", type=_workers, metavar="N",
                   help="numba threads (local, default every core) or LocalCluster workers "
                        "(threads: default one more than the cores; --processes: default 2)")
    p.add_argument("--processes", action="store_true",
                   help="with --scheduler local: worker processes instead of threads (each starts "
                        "an interpreter and loads the kernels)")
    p.add_argument("--allow-long", action="store_true",
                   help="run even past the per-run limits of fsnn simulate and the total step limit")
    p.add_argument("--connect-timeout", type=_timeout, default=20.0, metavar="S",
                   help="seconds to reach a Dask scheduler by address and get its handshake; a "
                        "silent or non-Dask server fails after this (default 20)")
    p.add_argument("--format", choices=("parquet", "csv"), dest="fmt",
                   help="table format (default parquet when pyarrow is installed, else csv)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    from ..sweep import load_sweep, run_sweep

    spec = load_sweep(args.spec)
    from ._guard import guard_outputs

    root = Path(args.out)
    guard_outputs([("--out", root / spec.name / f) for f in ("spec.json", "summary.json", "runs.parquet", "runs.csv")],
                  [("SPEC.toml", args.spec)], folder=("--out", args.out))
    from ..sweep.limits import check_sweep_size

    # bad input is one stderr line: the size limits are checked before the compile notice
    check_sweep_size(spec, allow_long=args.allow_long)
    if spec.n_runs:
        from ..errors import ConfigError

        first = spec.scenario_for(spec.run_values(0, 1), 0)
        if getattr(first.plant, "model_info", None) is not None:
            # refused before the sweep's folder is written (the batch would refuse it later)
            raise ConfigError(f"sweep: run {first.name!r} has a model plant (plant.model), which the sweep's "
                              "batch does not run; simulate it with fsnn simulate")
    if args.scheduler in (None, "local"):  # a remote scheduler's workers compile there
        compile_notice("sweep")
    bars: list = []

    def update(done: int, total: int) -> None:
        if not bars:  # the runs still to do (a resumed sweep has fewer than spec.n_runs)
            bars.append(progress(total, f"fsnn sweep {spec.name}", "runs"))
        bars[0](done)

    res = run_sweep(spec, Path(args.out), scheduler=args.scheduler, workers=args.workers,
                    fmt=args.fmt, progress=update, connect_timeout=args.connect_timeout,
                    allow_long=args.allow_long, processes=args.processes)

    def human() -> str:
        head = (f"{spec.n_runs} runs in {spec.n_chunks} chunks ({res.chunks_run} run now, "
                f"{res.chunks_reused} resumed) on {res.scheduler}: {res.elapsed_s:.1f} s")
        if res.chunks_run:
            head += f", {res.runs_per_s:.1f} runs/s"
        return "\n".join([head, res.summary.text(), f"runs: {res.runs_path}",
                          f"summary: {res.summary_path}"])

    emit(args, res.to_dict(), human)
    return 0
