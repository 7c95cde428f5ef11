"""``fsnn export``: a fitted FSNN, or a scenario's PD + FSNN control law, as dependency-free C."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .._lawtable import LAW_NAMES
from ._common import check_scenario_exists, emit, finite_float

HELP = "export a fitted FSNN (or a scenario's PD + FSNN law) as dependency-free C (.h/.c)"
DESCRIPTION = (
    "Write PREFIX.h and PREFIX.c: C99, only <math.h>, no allocation, the weights as constants, "
    "input clipping to the model's domain, the basis by recurrence (one sin/cos per input), the "
    "linear and jump terms. --online-law adds one step of an online weight law (weights in a "
    "caller-owned struct). --scenario exports the scenario's whole control law as "
    "PREFIX_step(state, measurement, reference) -> torque; MODEL.json is then optional and, if "
    "given, sets the initial weights (same basis required). --verify compiles the code with "
    "the system C compiler (-std=c99 -Wall -Wextra -Werror -O2) and compares it with Python."
)

_LAWS = LAW_NAMES


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", nargs="?", metavar="MODEL.json",
                   help="model file (fsnn fit -o); optional with --scenario")
    p.add_argument("--lang", choices=["c"], default="c", help="target language (default c)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write PREFIX.h and PREFIX.c into")
    p.add_argument("--name", metavar="PREFIX", help="prefix of every C name (default fsnn, fsnn_ctrl with --scenario)")
    p.add_argument("--float32", action="store_true", help="single precision (float) instead of double")
    p.add_argument("--scenario", metavar="SCENARIO.toml",
                   help="export this scenario's control law (a TOML file or a shipped scenario's name)")
    p.add_argument("--online-law", choices=_LAWS,
                   help="compile in one step of this weight law: gradient (W' = F phi r) or with a "
                        "robust modification (needs --sigma, --kappa, --w-max or --dead-zone)")
    p.add_argument("--adaptation-gain", type=finite_float, metavar="F", help="online law: adaptation gain F")
    p.add_argument("--learning-rate-fraction", type=finite_float, metavar="X",
                   help="online law: F as this fraction of 2/sup||phi||^2 per --learning-period")
    p.add_argument("--learning-period", type=finite_float, metavar="S", help="online law: control period, s")
    p.add_argument("--sigma", type=finite_float, help="sigma-modification (with --online-law sigma)")
    p.add_argument("--kappa", type=finite_float, help="e-modification (with --online-law emod)")
    p.add_argument("--w-max", type=finite_float, metavar="R", help="projection radius on ||W|| (with projection)")
    p.add_argument("--dead-zone", type=finite_float, metavar="D0", help="no adaptation while |r| < D0 (with deadzone)")
    p.add_argument("--verify", action="store_true",
                   help="compile with the strict flags and compare with Python on 10^5 inputs (model export)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _law(args: argparse.Namespace) -> Any:
    from ..errors import ParameterError
    from ..export import weight_law_for

    params = {
        "adaptation_gain": args.adaptation_gain,
        "learning_rate_fraction": args.learning_rate_fraction,
        "learning_period": args.learning_period,
        "sigma": args.sigma,
        "kappa": args.kappa,
        "w_max": args.w_max,
        "dead_zone": args.dead_zone,
    }
    given = [k for k, v in params.items() if v is not None]
    if args.online_law is None:
        if given:
            flag = "--" + given[0].replace("_", "-")
            raise ParameterError(f"{flag} is a parameter of an online law: give --online-law too")
        return None
    if args.scenario:
        raise ParameterError("--online-law applies to a model export; with --scenario the law is the "
                             "scenario's [law] table")
    return weight_law_for(args.online_law, **params)


def run(args: argparse.Namespace) -> int:
    from ..errors import ParameterError
    from ..export import export_c, export_controller_c

    law = _law(args)
    from ._guard import guard_outputs

    prefix = args.name or ("fsnn_ctrl" if args.scenario else "fsnn")
    if args.model is not None and Path(args.model).exists() and not Path(args.model).is_dir():
        from .._inputs import regular_input

        args.model = str(regular_input(args.model))  # a stream is read once here
    out_dir = Path(args.out)
    guard_outputs([("--out", out_dir / f"{prefix}.h"), ("--out", out_dir / f"{prefix}.c")],
                  [("MODEL.json", args.model),
                   ("--scenario", args.scenario if args.scenario and Path(args.scenario).exists() else None)],
                  folder=("--out", args.out))
    if args.scenario:
        check_scenario_exists(args.scenario)
        if args.model is not None and not Path(args.model).is_file():
            raise ParameterError(f"{args.model}: no such model file")
        if args.verify:
            raise ParameterError("--verify checks a model export; a controller export is verified "
                                 "in closed loop by the test suite (tests/test_export_controller.py)")
        res = export_controller_c(args.scenario, args.out, name=args.name or "fsnn_ctrl",
                                  float32=args.float32, initial_weights=args.model)
        payload: dict[str, Any] = res.to_dict()
        what = f"control law of scenario {res.info['scenario']} ({res.info['controller']})"
    else:
        if args.model is None:
            raise ParameterError("give MODEL.json (a model file) or --scenario SCENARIO.toml")
        from ..model import load_model

        saved = load_model(args.model)
        res = export_c(saved, args.out, name=args.name or "fsnn", float32=args.float32, online_law=law)
        payload = res.to_dict()
        what = f"FSNN model {args.model}"
        if args.verify:
            import tempfile

            from ..export import verify_model_export

            with tempfile.TemporaryDirectory(prefix="fsnn_export_") as tmp:
                v = verify_model_export(saved, res, tmp)
            payload["verify"] = v.to_dict()
    lines = [
        f"exported {what} as C to {res.header} and {res.source}",
        f"  {res.n_neurons} neurons, {res.n_inputs} input(s), {res.n_linear} linear term(s), "
        f"{'float' if res.float32 else 'double'}",
        "  flops per call: " + ", ".join(f"{k} {v}" for k, v in res.flops.items())
        + f"; {res.transcendentals['sin']} sin, {res.transcendentals['cos']} cos, "
          f"{res.transcendentals['exp']} exp",
        f"  sizes: {res.header.name} {res.header_bytes} B, {res.source.name} {res.source_bytes} B",
    ]
    if res.kind == "controller":
        f = res.info["sampled_loop_factor"]
        lines.append(f"  call {res.name}_step every {res.info['sample_period_s']:g} s; sampled r-loop factor "
                     f"(K_v + J_hat lam + B) T / J = {f:.3g}" + (" (< 2: stable)" if f < 2 else " >= 2: UNSTABLE"))
    if "verify" in payload:
        v = payload["verify"]
        lines.append(
            f"  verified: compiled warning-free; max relative difference {v['max_relative_difference']:.3g} "
            f"(pointwise), {v['max_range_relative_difference']:.3g} (of the output range) on "
            f"{v['n_points']} inputs; tolerance {v['tolerance']:g} on {v['criterion']}: "
            f"{'PASS' if v['passed'] else 'FAIL'}"
        )
    emit(args, payload, "\n".join(lines))
    if "verify" in payload and not payload["verify"]["passed"]:
        from ..errors import DesignCheckFailed

        raise DesignCheckFailed(
            f"the exported code differs from Python by {payload['verify'][payload['verify']['criterion']]:.3g} "
            f"> {payload['verify']['tolerance']:g}"
        )
    return 0
