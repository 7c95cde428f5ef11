"""Benchmark: the paper's report end to end from the CLI (``fsnn report``), against the bare
closed-loop runs of the same study (``fsnn paper --no-alternatives``) measured in the same run.

Run from the repository root::

    python benchmarks/bench_report.py [--repeat 3] [--recipe reports/paper_wheel.toml]

Prints the wall time of each repeat (a fresh process each time, imports and numba cache
loads included), the median, the stages reported by ``fsnn report --json``, the sizes of the
files, and the ratio to the baseline.  The issue's target is under 20 s for the paper report.

``--cpu-breakdown`` instead builds the recipe once in this process and prints where its CPU
time goes: each stage of the main thread (``time.thread_time``) and each closed-loop run in
its thread, beside the process's total (the main job:
``python benchmarks/bench_report.py --cpu-breakdown --recipe reports/brake_wheel.toml``).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _fsnn(*args: str) -> list[str]:
    exe = shutil.which("fsnn")
    return [exe, *args] if exe else [sys.executable, "-m", "fsnn_toolbox.cli", *args]


_CPU: list[float] = []


def _timed(cmd: list[str], ok: tuple[int, ...] = (0,)) -> tuple[float, str]:
    """Wall time of a child process; its CPU time (user + sys) is appended to ``_CPU``.
    ``ok``: the exit statuses that count as run (``fsnn report`` exits 3 on a FAIL verdict)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    dt = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    _CPU.append((r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
    if proc.returncode not in ok:
        sys.exit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    return dt, proc.stdout


def cpu_breakdown(recipe: str, out: str) -> dict:
    """CPU time of one in-process build of ``recipe``: per main-thread stage and per run."""
    import threading

    def cpu() -> float:
        r = resource.getrusage(resource.RUSAGE_SELF)
        return r.ru_utime + r.ru_stime

    c0, w0 = cpu(), time.perf_counter()
    import fsnn_toolbox.report.figures as figures
    import fsnn_toolbox.report.render as render
    import fsnn_toolbox.report.study as study

    stages: dict[str, list[float]] = {}
    runs: list[tuple[int, float]] = []
    lock = threading.Lock()

    def timed(mod, name: str, per_run: bool = False) -> None:
        f = getattr(mod, name)

        def g(*a, **k):
            t, w = time.thread_time(), time.perf_counter()
            r = f(*a, **k)
            with lock:
                if per_run:
                    runs.append((a[1], time.thread_time() - t))
                else:
                    s = stages.setdefault(name, [0.0, 0.0])
                    s[0] += time.thread_time() - t
                    s[1] += time.perf_counter() - w
            return r

        setattr(mod, name, g)

    timed(study, "_closed_loop_run", per_run=True)
    for n in ("_fit", "_ident", "_baselines", "_gains", "identification_evidence"):
        timed(study, n)
    for n in ("make_figures", "render_html", "html_to_pdf"):
        timed(figures if n == "make_figures" else render, n)
    t = time.thread_time()
    res = render.build_report(recipe, out_dir=out)
    main_cpu = time.thread_time() - t
    return {"recipe": recipe, "wall_s": time.perf_counter() - w0, "cpu_s": cpu() - c0,
            "main_thread_build_cpu_s": main_cpu,
            "stages_cpu_wall_s": {k: [round(v[0], 3), round(v[1], 3)] for k, v in stages.items()},
            "closed_loop_runs_cpu_s": [round(c, 3) for _i, c in sorted(runs)],
            "timings": res.seconds, "load": os.getloadavg()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--recipe", default="reports/paper_wheel.toml")
    ap.add_argument("--out", default="benchmarks/out/report")
    ap.add_argument("--cpu-breakdown", action="store_true",
                    help="one in-process build: CPU time per stage and per closed-loop run")
    args = ap.parse_args()
    if args.cpu_breakdown:
        d = cpu_breakdown(args.recipe, args.out)
        runs = d["closed_loop_runs_cpu_s"]
        print(f"machine: {os.cpu_count()} cores, load average {d['load'][0]:.2f}")
        print(f"{d['recipe']}: {d['wall_s']:.1f} s wall, {d['cpu_s']:.1f} s CPU in all; main thread "
              f"{d['main_thread_build_cpu_s']:.1f} s CPU while building; closed loops {sum(runs):.1f} s CPU "
              f"in their threads ({', '.join(f'{c:.2f}' for c in runs)})")
        for k, (c, w) in d["stages_cpu_wall_s"].items():
            print(f"  {k:26s} {c:7.2f} s CPU  {w:7.2f} s wall")
        print(json.dumps(d))
        return
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} "
          "(timings grow with other work on the machine)")
    # exit 3: the report was written, its verdict is FAIL (the recipe's, not the benchmark's)
    _timed(_fsnn("report", args.recipe, "--out", args.out, "--json", "--quiet"), (0, 3))  # warm caches
    base = []
    for _ in range(args.repeat):
        base.append(_timed(_fsnn("paper", "--no-alternatives", "--json"))[0])
    runs = []
    last: dict = {}
    for i in range(args.repeat):
        dt, out = _timed(_fsnn("report", args.recipe, "--out", args.out, "--json", "--quiet"), (0, 3))
        last = json.loads(out)
        runs.append(dt)
        t = last["timings"]
        print(f"  report run {i + 1}: {dt:6.2f} s end to end, {_CPU[-1]:5.2f} s CPU (study {t['study']:.2f}, figures "
              f"{t['figures']:.2f}, html {t['html']:.2f}, pdf {t.get('pdf', float('nan')):.2f}; "
              f"in-process total {t['total']:.2f})")
    med, bmed = statistics.median(runs), statistics.median(base)
    cpu = statistics.median(_CPU[-args.repeat:])
    html, pdf = Path(last["html"]), Path(last["pdf"])
    print(f"baseline `fsnn paper --no-alternatives` (4 closed-loop runs, same imports): "
          f"median {bmed:.2f} s over {args.repeat}")
    print(f"`fsnn report {args.recipe}`: median {med:.2f} s over {args.repeat} "
          f"(min {min(runs):.2f}, max {max(runs):.2f}); {med / bmed:.2f}x the baseline; "
          f"median CPU time {cpu:.2f} s (what an idle machine would need, roughly)")
    print(f"files: {html.name} {html.stat().st_size / 1e6:.2f} MB, {pdf.name} "
          f"{pdf.stat().st_size / 1e6:.2f} MB; verdict {last['verdict']}")
    print(f"target < 20 s: {'met' if med < 20 else 'NOT met'}")


if __name__ == "__main__":
    main()
