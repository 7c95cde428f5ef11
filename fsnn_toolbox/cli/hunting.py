"""``fsnn hunting``: does a loop with integral action hunt (stick-slip limit cycle)?"""

from __future__ import annotations

import argparse

from ._common import check_scenario_exists, emit, input_path, scenario_arg

HELP = "stick-slip hunting of a loop (PID, PI cascade): simulated steady state and predictions"
DESCRIPTION = (
    "Run the scenario past its transient and characterise the steady state from its slip "
    "onsets (a Poincare section at breakaway): hunting, amplitude (half the peak-to-peak of q "
    "about its mean), slip interval, period, stick fraction and the transient discarded. "
    "Beside it: the describing-function prediction of the static friction curve "
    "(python-control; df_prediction, df_agrees) and the exact cycle of the Coulomb + static "
    "band (switch) model. With --model, the fitted model's static band and curve feed the "
    "predictions."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=scenario_arg, metavar="SCENARIO.toml",
                   help="scenario file, or the name of a shipped scenario")
    p.add_argument("--duration", type=float, metavar="S",
                   help="first run length (default the scenario's; doubled while not yet repeating)")
    p.add_argument("--transient", type=float, metavar="S",
                   help="discard this much (default: until the slip onsets repeat)")
    p.add_argument("--model", metavar="MODEL.json", type=input_path,
                   help="a fitted model file: its static band and curve feed the predictions "
                        "(default: the scenario's plant model, when its plant is one)")
    p.add_argument("--velocity-input", metavar="NAME", help="the model's velocity input (default its only one)")
    p.add_argument("--predict-only", action="store_true",
                   help="no simulation: the describing function and the switch model only")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    import math

    from ..design.hunting import hunting_check
    from ..errors import ConfigError
    from ..sim import load_scenario

    name = args.scenario
    check_scenario_exists(name)
    for opt in ("duration", "transient"):
        v = getattr(args, opt)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ConfigError(f"--{opt} must be a finite number > 0, got {v!r}")
    sc = load_scenario(name)
    from .._progress import say
    from ._common import compile_notice

    if not args.predict_only:
        compile_notice("sim")

    import os
    import time

    t0 = time.perf_counter()
    from .._progress import _env_float

    after = 0.0 if os.environ.get("FSNN_PROGRESS") == "1" else _env_float("FSNN_PROGRESS_AFTER", 2.0)

    def on_run(d: float) -> None:
        # as every progress line: from the start with FSNN_PROGRESS=1, else once the command
        # has lasted FSNN_PROGRESS_AFTER seconds (short runs print nothing)
        if os.environ.get("FSNN_PROGRESS") != "0" and time.perf_counter() - t0 >= after:
            say(f"fsnn hunting {sc.name}: simulating {d:g} s ({time.perf_counter() - t0:.1f} s elapsed; "
                "lengthened while the slip onsets do not repeat)")

    chk = hunting_check(sc, model_file=args.model, velocity_input=args.velocity_input,
                        duration=args.duration, transient_s=args.transient, simulate=not args.predict_only,
                        progress=on_run)
    payload = {"scenario": sc.name, **chk.to_dict()}

    def human() -> str:
        s = chk.simulation
        lines = [f"{sc.name}: {s.reason if s is not None else 'not simulated (--predict-only)'}"]
        if s is not None and s.hunting and s.amplitude is not None:
            lines.append(f"  amplitude {s.amplitude:.6g} about {s.mean:.6g}, slip every {s.slip_interval_s:.6g} s, "
                         f"period {s.period_s:.6g} s, stuck {100 * s.stick_fraction:.1f} % of the time "
                         f"(transient {s.transient_s:.6g} s of {s.duration_s:.6g} s; figures over the "
                         f"cycles from {s.window_start_s:.6g} s)")
        if chk.df_prediction:
            for p in chk.df_prediction:
                lines.append(f"  describing function: a cycle of amplitude {p['position_amplitude']:.4g}, "
                             f"period {p['period_s']:.4g} s")
        elif chk.df_prediction is not None:
            lines.append("  describing function: predicts no limit cycle")
        if chk.df_agrees is not None:
            lines.append(f"  describing function agrees with the simulation: {chk.df_agrees}")
        sw = chk.switch_model
        if sw is not None:
            if sw.hunting:
                lines.append(f"  switch model (Coulomb + static band): amplitude {sw.amplitude:.4g}, slip every "
                             f"{sw.slip_interval_s:.4g} s, period {sw.period_s:.4g} s")
            else:
                lines.append(f"  switch model: {sw.reason}")
        lines.append(f"  friction: {chk.friction_source}")
        lines += [f"  note: {n}" for n in chk.notes]
        lines.append(f"  {chk.expectation}")
        return "\n".join(lines)

    emit(args, payload, human)
    return 0
