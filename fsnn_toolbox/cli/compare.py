"""``fsnn compare``: simulate a model file on a log and compare with the measured output."""

from __future__ import annotations

import argparse

from ._common import emit, input_path, int_in

#: most RK4 sub-steps per sample interval (the work is rows x sub-steps: a bound, not a hang)
MAX_SUBSTEPS = 10_000

HELP = "simulate a model file on a log (or predict one step) and compare with the measurement"
DESCRIPTION = (
    "simulation (default): the model's forward dynamics (mass or inertia from the acceleration "
    "coefficient, damping from a velocity coefficient, friction from the FSNN with its jump "
    "neurons; stuck at rest while the drive lies between the friction's one-sided limits) "
    "driven by the logged drive from the log's first position and velocity, against the logged "
    "position: RMSE, FIT (MATLAB's compare) and max error, beside the parametric baselines "
    "stored in the model file. prediction: the one-step score of the force. Time, position and "
    "drive columns default to those recorded in the model file."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", type=input_path, metavar="MODEL.json", help="model file from fsnn fit")
    p.add_argument("data", type=input_path, nargs="+", metavar="DATA.csv",
                   help="the CSV log (several: each scored, one JSON object with a 'logs' list)")
    p.add_argument("--mode", choices=["simulation", "prediction"], default="simulation",
                   help="free-run simulation of the position, or the one-step force (default simulation)")
    p.add_argument("--drive", metavar="COL", help="drive column (default the model's target)")
    p.add_argument("--time", metavar="COL", help="time column (default the model file's)")
    p.add_argument("--position", metavar="COL", help="position column (default the model file's)")
    p.add_argument("--skip", type=int, default=0, metavar="K",
                   help="leave the first K samples out of the figures (default 0)")
    p.add_argument("--substeps", type=int_in("--substeps", 1, MAX_SUBSTEPS), default=1, metavar="S",
                   help="RK4 sub-steps per sample interval (default 1)")
    p.add_argument("-o", "--output", metavar="OUT.csv",
                   help="write the log with simulated_position and simulated_velocity columns")
    p.add_argument("--plot", metavar="FILE.svg", help="draw measured against simulated and the error (.svg or .png)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _human(res, args) -> str:  # noqa: ANN001
    from ..data.units import show_unit

    m = res.metrics
    u = show_unit(res.units.get("output", ""))
    what = "simulated" if res.mode == "simulation" else "one-step predicted"
    lines = [f"{what} {res.output} on {res.n_rows} rows (skip {res.skip}; axis {res.axis or 'unknown'})",
             f"  {'model':<26}{'RMSE [' + u + ']':>18}{'FIT %':>9}{'max|err| [' + u + ']':>22}",
             f"  {'FSNN':<26}{m.rmse:>18.5g}{m.fit_percent:>9.2f}{m.max_abs_error:>22.5g}"]
    for name, b in res.baselines.items():
        if b is None:
            lines.append(f"  {name:<26}{'blew up':>18}")
        else:
            lines.append(f"  {name:<26}{b.rmse:>18.5g}{b.fit_percent:>9.2f}{b.max_abs_error:>22.5g}")
    if res.static_band:
        fu = show_unit(res.units.get("drive", ""))
        lines.append(f"  static band at rest: F(0-) = {res.static_band[0]:.5g} {fu}, "
                     f"F(0+) = {res.static_band[1]:.5g} {fu}")
    if res.resid is not None:
        lines.append("  " + res.resid.verdict())
    od = res.outside_domain
    if od:
        lines.append(f"  outside the model's domain (edge value held): {100 * od.get('logged', 0.0):.3g} % of "
                     "the logged samples" + (f", {100 * od['simulated']:.3g} % of the simulated ones"
                                             if "simulated" in od else ""))
    if args.output:
        lines.append(f"  written to {args.output}")
    if args.plot:
        lines.append(f"  figure written to {args.plot}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from ..errors import ParameterError
    from ..ident import compare_log

    if args.plot and not args.plot.lower().endswith((".svg", ".png")):
        raise ParameterError(f"--plot {args.plot}: the figure must be .svg or .png")
    if args.substeps < 1:
        raise ParameterError(f"--substeps must be >= 1, got {args.substeps}")
    if args.drive is not None and args.mode == "prediction":
        raise ParameterError("--drive is the simulation's input: it does nothing with --mode prediction "
                             "(the one-step score uses the model's own inputs)")
    from ._guard import guard_outputs

    outs = [(opt, path) for opt, path in (("-o", args.output), ("--plot", args.plot)) if path is not None]
    if len(args.data) > 1 and outs:
        raise ParameterError("-o and --plot take one log; give one DATA.csv with them")
    guard_outputs(outs, [("MODEL.json", args.model)] + [("DATA.csv", d) for d in args.data])
    if len(args.data) > 1:
        results = [compare_log(args.model, d, mode=args.mode, drive=args.drive, time=args.time,
                               position=args.position, skip=args.skip, substeps=args.substeps)
                   for d in args.data]
        payload = {"model": str(args.model), "mode": args.mode,
                   "logs": [{"data": str(d), **r.to_dict()} for d, r in zip(args.data, results)]}

        def human() -> str:
            parts = []
            for d, r in zip(args.data, results):
                args.output = args.plot = None
                parts.append(f"{d}:\n" + _human(r, args))
            return "\n".join(parts)

        emit(args, payload, human)
        return 0
    args.data = args.data[0]
    from ._common import phase

    phase(f"fsnn compare: {args.mode} of {args.model} on {args.data}")
    res = compare_log(args.model, args.data, mode=args.mode, drive=args.drive, time=args.time,
                      position=args.position, skip=args.skip, substeps=args.substeps)
    if args.plot:
        from ..report.ident_figures import compare_figure, save_figure

        save_figure(compare_figure(res), args.plot)
    if args.output:
        from ..data import write_log

        write_log(res.frame, args.output)
    payload = {"model": str(args.model), "data": str(args.data), "output_file": args.output, **res.to_dict()}
    emit(args, payload, lambda: _human(res, args))
    return 0
