"""Benchmark: a new user's first run against the second, for the commands a user starts with.

Run from the repository root::

    python benchmarks/bench_compile.py [--only report,simulate,fit] [--json]

Each job runs twice in a fresh process: first **cold**, with ``NUMBA_CACHE_DIR`` pointing at
a new empty folder (numba compiles every kernel the command needs, as on a fresh clone),
then **warm**, with the same folder (numba loads what the first run cached).  The difference
is the compile time the command costs a new user once; the compiled variants (one ``.nbc``
file per jitted function and signature in the cache after the first run) are counted per
function.  The jobs:

* ``report``: the main job, ``fsnn report reports/brake_wheel.toml`` (exit 0 or 3, the
  verdict, both count as run); its ``--json`` stage timings are printed for the warm run;
* ``simulate``: ``fsnn simulate NAME`` for each shipped scenario, each with its own cold
  cache (what that command alone costs);
* ``fit``: the README's EMPS fit (``fsnn fit datasets/DATA_EMPS.csv ...``).

Prints the machine's load average before and after (the machine may be shared: the ratios
within one run are what carry over), wall and CPU time per run, and the goals of issue 28
(main job cold <= 60 s, warm <= 20 s on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

FIT = ["fit", "datasets/DATA_EMPS.csv", "--target", "force_N", "--input", "velocity",
       "--linear", "acceleration", "--time", "t_s", "--position", "qm_m", "--cutoff", "100",
       "--edge", "49", "--decimate", "10", "--harmonics", "5", "--jump", "velocity"]


def _fsnn(*args: str) -> list[str]:
    return [sys.executable, "-m", "fsnn_toolbox.cli", *args]


def _run(cmd: list[str], cache: str, ok: tuple[int, ...] = (0,),
         extra_env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """Wall and CPU time (user + sys) of ``cmd`` in a child with ``NUMBA_CACHE_DIR=cache``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, **(extra_env or {})}
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=1800)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in ok:
        sys.exit(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr[-2000:]}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, proc.stdout


def _by_function(variants: list[str]) -> dict[str, int]:
    """Compiled variants per jitted function (numba names a cache file
    ``<module>.<function>-<line>.py<ver>.<n>.nbc``)."""
    out: dict[str, int] = {}
    for v in variants:
        name = v.rsplit("/", 1)[-1].split(".py", 1)[0]
        out[name] = out.get(name, 0) + 1
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def _jobs(only: set[str], out: str) -> list[tuple[str, list[str], tuple[int, ...]]]:
    from fsnn_toolbox.sim import builtin_scenarios

    jobs: list[tuple[str, list[str], tuple[int, ...]]] = []
    if "report" in only:
        jobs.append(("report brake_wheel", _fsnn("report", "reports/brake_wheel.toml", "--out", out,
                                                 "--json", "--quiet"), (0, 3)))
    if "simulate" in only:
        for name in builtin_scenarios():
            jobs.append((f"simulate {name}", _fsnn("simulate", name, "--json", "--quiet"), (0,)))
    if "fit" in only:
        jobs.append(("fit EMPS", _fsnn(*FIT, "-o", os.path.join(out, "emps_model.json"),
                                       "--json", "--quiet"), (0,)))
    return jobs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="report,simulate,fit",
                    help="comma-separated jobs among report, simulate, fit")
    ap.add_argument("--json", action="store_true", help="also print the results as one JSON object")
    ap.add_argument("--compare-specialised", action="store_true",
                    help="also run each job with every closed loop compiled for its basis shape "
                         "(FSNN_SPECIALISE_NEURON_STEPS=0, the policy before issue 28), in the same run")
    args = ap.parse_args()
    only = set(args.only.split(","))
    load0 = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load average {load0[0]:.2f} {load0[1]:.2f} "
          f"{load0[2]:.2f} (timings grow with other work on the machine)")
    rows = []
    with tempfile.TemporaryDirectory(prefix="fsnn-bench-compile-") as tmp:
        out = os.path.join(tmp, "out")
        os.makedirs(out)
        variants = [("", {})]
        if args.compare_specialised:
            variants.append((" [specialised]", {"FSNN_SPECIALISE_NEURON_STEPS": "0"}))
        for (label0, cmd, ok), (tag, extra) in ((j, v) for j in _jobs(only, out) for v in variants):
            label = label0 + tag
            cache = tempfile.mkdtemp(prefix="numba-", dir=tmp)
            cold, cold_cpu, _ = _run(cmd, cache, ok, extra)
            # what the first run compiled: one .nbc file per compiled variant (signature)
            variants = sorted(p.relative_to(cache).as_posix() for p in Path(cache).rglob("*.nbc"))
            warm, warm_cpu, stdout = _run(cmd, cache, ok, extra)
            row = {"job": label, "cold_s": cold, "cold_cpu_s": cold_cpu, "warm_s": warm,
                   "warm_cpu_s": warm_cpu, "compile_s": cold - warm,
                   "compile_cpu_s": cold_cpu - warm_cpu, "compiled_variants": len(variants),
                   "variants_by_function": _by_function(variants)}
            if label.startswith("report"):
                try:
                    row["stages"] = json.loads(stdout).get("timings", {})
                except json.JSONDecodeError:
                    pass
            rows.append(row)
            print(f"  {label:45s} cold {cold:7.1f} s ({cold_cpu:6.1f} s CPU)   warm {warm:6.1f} s "
                  f"({warm_cpu:5.1f} s CPU)   first run costs {cold - warm:6.1f} s more "
                  f"({cold_cpu - warm_cpu:.1f} s CPU: {len(variants)} compiled variants)", flush=True)
            print("      compiled: " + ", ".join(f"{k} x{v}" for k, v in row["variants_by_function"].items()))
            if "stages" in row:
                print("      warm stages (s): " + ", ".join(f"{k} {v:.2f}" for k, v in row["stages"].items()))
            shutil.rmtree(cache, ignore_errors=True)
    load1 = os.getloadavg()
    print(f"load average after: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    main_job = next((r for r in rows if r["job"] == "report brake_wheel"), None)
    if main_job is not None:
        print(f"main job: first run {main_job['cold_s']:.1f} s (goal <= 60 s: "
              f"{'met' if main_job['cold_s'] <= 60 else 'NOT met'}), second {main_job['warm_s']:.1f} s "
              f"(goal <= 20 s: {'met' if main_job['warm_s'] <= 20 else 'NOT met'})")
    if args.json:
        print(json.dumps({"load_before": load0, "load_after": load1, "jobs": rows}))


if __name__ == "__main__":
    main()
