"""``fsnn paper``: the paper's section 6 study (PD, PD + FSNN 17/101 neurons, exact)."""

from __future__ import annotations

import argparse

from ._common import compile_notice, emit, progress

HELP = "run the paper's section 6 study: PD alone, PD + FSNN (17 and 101 neurons), exact"
DESCRIPTION = (
    "Runs the shipped scenarios paper_pd, paper_n2, paper_n5 and paper_exact (J = 0.003164, "
    "F = 10 sign(q'), q_d = 0.5 sin t, 40 s, K_v = 2, lambda = 15, learning rate at 25 % of "
    "the maximum, mapped to the continuous gain F = eta / 0.01 s), the alternatives behind the "
    "choices the paper leaves open, a learning-rate sweep (settle time against F) and a "
    "transfer test (weights frozen, another trajectory; inputs (q_d, q_d'), (q_d'), (q')). "
    "Every adaptive run reports weights_converged, settle_time_s (the converged time: the "
    "weights and the error settled; null when not converged) and weights_settle_time_s (the "
    "weights' test alone; null when it does not settle) by a criterion independent of the run "
    "length. JSON: "
    '{"duration_s", "runs": [...], "alternatives": [...], "choices": {...}, '
    '"learning_rate_sweep": [...], "transfer": [...]}. With --out DIR, writes one CSV '
    "of signals per run and paper.json, atomically."
)


def _duration(value: str) -> float:
    import argparse
    import math

    try:
        d = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--duration must be a number of seconds, got {value!r}") from None
    if not (math.isfinite(d) and 10.0 <= d <= 10_000.0):
        raise argparse.ArgumentTypeError(f"--duration must be in [10, 10000] s, got {value!r}")
    if abs(d * 100 - round(d * 100)) > 1e-6 * d * 100:
        raise argparse.ArgumentTypeError(f"--duration must be a multiple of the 0.01 s log interval, got {value!r}")
    return d


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", help="write <run>.csv files and paper.json here")
    p.add_argument("--duration", type=_duration, metavar="S", default=None,
                   help="length of every run in s (default: the paper's 40; 10 to 10000)")
    p.add_argument("--no-alternatives", action="store_true",
                   help="skip the alternatives (the main runs, the sweep and the transfer test still run)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    from ..sim.paper import run_paper_study, write_paper_study

    if args.out:
        from ._guard import guard_outputs

        guard_outputs([], [], folder=("--out", args.out))
    compile_notice("sim")
    bar = progress(1.0, "fsnn paper")
    study = run_paper_study(alternatives=not args.no_alternatives, duration=args.duration, progress=bar)
    payload = study.to_dict()
    if args.out:
        payload["files"] = [str(p) for p in write_paper_study(study, args.out)]

    def human() -> str:
        text = study.summary_text()
        if args.out:
            text += "\nwrote " + ", ".join(payload["files"])
        return text

    emit(args, payload, human)
    return 0
