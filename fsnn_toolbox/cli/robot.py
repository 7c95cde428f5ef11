"""``fsnn robot``: identify an arm from its URDF and logs (``fit``), predict other runs (``compare``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._common import emit, finite_float, input_path

HELP = "robot arm: rigid-body dynamics from the URDF + per-joint FSNN friction (IDIM); fit, compare"
DESCRIPTION = (
    "fsnn robot fit SPEC.toml -o MODEL.json identifies the base parameters, rotor inertias and each "
    "joint's friction (FSNN, and the linear viscous + Coulomb + offset baseline) in one least squares "
    "from the runs the spec names. fsnn robot compare MODEL.json LOG... predicts every joint's torque "
    "of other runs (read with the layout stored in the model) and prints per joint rel_err_percent "
    "(100 ||tau_hat - tau|| / ||tau||) and rms (N m), with the baseline's beside them. "
    "Needs Pinocchio: pip install 'fsnn_toolbox[robot]'."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="robot_command", metavar="ACTION", required=True, parser_class=type(p))
    f = sub.add_parser("fit", help="identify the arm from the runs of a robot spec",
                       description="Identify base parameters, rotor inertias and per-joint friction.")
    f.add_argument("spec", type=input_path, metavar="SPEC.toml", help="robot spec (TOML)")
    f.add_argument("-o", "--output", required=True, metavar="MODEL.json", help="robot model file to write")
    f.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    f.add_argument("--quiet", action="store_true", help="no progress on stderr")
    c = sub.add_parser("compare", help="predict the joint torques of other runs and score them",
                       description="Predict each joint's torque of logged runs; score against the log.")
    c.add_argument("model", type=input_path, metavar="MODEL.json", help="model file from fsnn robot fit")
    c.add_argument("logs", type=input_path, nargs="+", metavar="LOG", help="runs of the same robot")
    c.add_argument("--payload", default="0", metavar="KG[,KG...]",
                   help="payload mass at the flange during these runs (kg; default 0): one value for "
                        "every log, or one per log, comma-separated")
    c.add_argument("--simulate", type=int, default=0, metavar="N",
                   help="also simulate N short windows per log from the logged state, driven by the logged "
                        "torque (forward dynamics; Pinocchio's aba for a physically consistent model)")
    c.add_argument("--window", type=finite_float, default=None, metavar="S",
                   help="window length with --simulate, s (default 0.5)")
    c.add_argument("-o", "--output", metavar="PRED.csv", help="CSV of the logged and predicted torques")
    c.add_argument("--plot", metavar="FIG.svg", help="per-joint torque curves of the first log (.svg/.png/.pdf)")
    c.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    c.add_argument("--quiet", action="store_true", help="no progress on stderr")
    e = sub.add_parser("export", help="one joint's FSNN friction as a C feed-forward compensator",
                       description="Write NAME.h / NAME.c (fsnn export's C) for one joint's friction.")
    e.add_argument("model", type=input_path, metavar="MODEL.json", help="model file from fsnn robot fit")
    e.add_argument("--joint", required=True, metavar="JOINT", help="joint name (or 0-based index)")
    e.add_argument("--out", required=True, metavar="DIR", help="folder for the .h/.c pair")
    e.add_argument("--name", default=None, metavar="NAME", help="C prefix (default: JOINT_friction)")
    e.add_argument("--float32", action="store_true", help="float instead of double")
    e.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    e.add_argument("--quiet", action="store_true", help="no progress on stderr")


def _fmt_row(values: list[float], fmt: str = "{:7.2f}") -> str:
    return " ".join(fmt.format(v) for v in values)


def _fit(args: argparse.Namespace) -> int:
    from ..robot import fit_robot, load_robot_spec
    from ._guard import guard_outputs

    spec = load_robot_spec(args.spec)
    # every file the fit reads: the spec, its URDF and each run's log
    guard_outputs([("-o", args.output)], [("SPEC.toml", args.spec), ("robot.urdf", spec.urdf),
                                          *((f"run.{i}.file", r.path) for i, r in enumerate(spec.runs))])
    from .._progress import say

    model = fit_robot(spec, progress=lambda m: say(f"fsnn robot fit: {m}"))
    model.save(args.output)
    joints = list(model.joint_names)
    fs, lin = model.fits["fsnn"], model.fits["linear"]
    payload: dict[str, Any] = {
        "output": args.output, "joints": joints, "n_base": model.n_base,
        "n_harmonics": fs.n_harmonics, "presliding": list(fs.presliding), "load": fs.load,
        "ridge": fs.ridge, "baseline_ridge": lin.ridge, "runs": model.fit_runs, "base_parameters": model.base_table("fsnn"),
        "armature_in_base": [n for n in model.base.names if n.endswith(".armature")],
    }

    def human() -> str:
        lines = [f"robot {model.name}: {len(joints)} joints, {model.n_base} base parameters; FSNN friction with "
                 f"{fs.n_harmonics} harmonics, pre-sliding "
                 f"{', '.join(f'{x:g}' for x in fs.presliding) + ' rad' if fs.presliding else 'none'}, "
                 f"load term {'yes' if fs.load else 'no'}, ridge {fs.ridge:g} (blocked CV on the fit runs); written to "
                 f"{args.output}",
                 "fit runs, relative torque error per joint (%), FSNN | linear baseline:"]
        for r in model.fit_runs:
            lines.append(f"  {r['log']}: {_fmt_row(r['rel_err_percent'])} | {_fmt_row(r['baseline_rel_err_percent'])}")
        lines.append("base parameters (value, standard deviation):")
        for b in model.base_table("fsnn"):
            lines.append(f"  {b['name']:32s} {b['value']:12.5g} +- {b['std']:.3g}")
        return "\n".join(lines)

    emit(args, payload, human)
    return 0


def _compare(args: argparse.Namespace) -> int:
    from ..robot import load_robot_model
    from ._guard import guard_outputs

    outs = [(k, v) for k, v in (("-o", args.output), ("--plot", args.plot)) if v]
    if outs:
        guard_outputs(outs, [("MODEL.json", args.model), *(("LOG", p) for p in args.logs)])
    if args.plot and Path(args.plot).suffix.lower() not in (".svg", ".png", ".pdf"):
        from ..errors import ParameterError

        raise ParameterError(f"--plot {args.plot!r}: the figure must be .svg, .png or .pdf")
    if args.window is not None and not args.simulate:
        from ..errors import ParameterError

        raise ParameterError("--window sets the length of the --simulate windows; give --simulate N with it")
    window = 0.5 if args.window is None else args.window
    masses = _payloads(args.payload, len(args.logs))
    model = load_robot_model(args.model)
    preds = [model.predict(model.read_log(p, payload_mass=m)) for p, m in zip(args.logs, masses)]
    runs = [p.to_dict() for p in preds]
    if args.simulate:
        from ..errors import ParameterError
        from ..robot.simulate import simulate_windows

        if args.simulate < 0 or not window > 0:
            raise ParameterError("--simulate must be >= 0 windows and --window > 0 s")
        for p in preds:
            # windows that fit in the log: a bound before anything is allocated
            span = float(p.log.t[-1] - p.log.t[0])
            if window > span:
                raise ParameterError(f"--window {window:g} s is longer than {p.log.label} ({span:g} s)")
            if args.simulate > p.log.t.size:
                raise ParameterError(f"--simulate {args.simulate} windows: more than the {p.log.t.size} samples "
                                     f"of {p.log.label}")
        for r, p in zip(runs, preds):
            r["simulation"] = simulate_windows(model, p.log, args.simulate, window)
    if args.output:
        import pandas as pd

        from .._files import atomic_write

        frames = []
        for p in preds:
            fr = p.to_frame()
            fr.insert(0, "log", p.log.label)
            frames.append(fr)
        with atomic_write(args.output) as fh:
            pd.concat(frames).to_csv(fh, index=False)
    if args.plot:
        from ..report.robot import prediction_figure, save_figure

        save_figure(prediction_figure(model, preds[0]), args.plot)
    pooled = _pooled(preds).to_dict() if len(preds) > 1 else runs[0]
    # the top-level figures are over every sample of the logs given; "runs" has each log's own
    payload: dict[str, Any] = {"model": str(args.model), "joints": pooled["joints"],
                               "rel_err_percent": pooled["rel_err_percent"], "rms": pooled["rms"],
                               "n_samples": pooled["n_samples"], "baseline": pooled["baseline"],
                               "mean_rel_err_percent": pooled["mean_rel_err_percent"], "runs": runs,
                               "output": args.output, "plot": args.plot}

    def human() -> str:
        lines = [f"robot {model.name}, joints: {' '.join(model.joint_names)}"]
        for r in runs:
            b = r["baseline"]
            lines.append(f"{r['log']} ({r['n_samples']} samples, payload {r['payload_mass']:g} kg)")
            lines.append(f"  rel_err_percent FSNN    {_fmt_row(r['rel_err_percent'])}   mean {r['mean_rel_err_percent']:.2f}")
            lines.append(f"  rel_err_percent linear  {_fmt_row(b['rel_err_percent'])}   mean {b['mean_rel_err_percent']:.2f}")
            lines.append(f"  rms N m         FSNN    {_fmt_row(r['rms'], '{:7.3f}')}")
            lines.append(f"  rms N m         linear  {_fmt_row(b['rms'], '{:7.3f}')}")
            if "simulation" in r:
                sm = r["simulation"]
                lines.append(f"  simulated position rms rad over {len(sm['starts'])} windows of {sm['window_s']:g} s "
                             f"({sm['method']}):")
                lines.append(f"                  FSNN    {_fmt_row(sm['fsnn']['rms_rad'], '{:7.4f}')}")
                lines.append(f"                  linear  {_fmt_row(sm['linear']['rms_rad'], '{:7.4f}')}")
        return "\n".join(lines)

    emit(args, payload, human)
    return 0


def _payloads(text: str, n: int) -> list[float]:
    """``--payload``: one mass for every log or one per log (kg, >= 0)."""
    import math

    from ..errors import ParameterError

    try:
        vals = [float(x) for x in str(text).split(",")]
    except ValueError:
        raise ParameterError(f"--payload must be masses in kg, comma-separated, got {text!r}") from None
    if not all(math.isfinite(v) and v >= 0 for v in vals):
        raise ParameterError(f"--payload must be masses >= 0 kg, got {text!r}")
    if len(vals) == 1:
        return vals * n
    if len(vals) != n:
        raise ParameterError(f"--payload gives {len(vals)} masses for {n} logs (one for all, or one per log)")
    return vals


def _pooled(preds: list[Any]) -> Any:
    """One prediction over all logs' samples (for the top-level figures)."""
    import dataclasses

    import numpy as np

    first = preds[0]
    log = dataclasses.replace(first.log, label="all", t=np.concatenate([p.log.t for p in preds]),
                              tau=np.concatenate([p.log.tau for p in preds]),
                              payload_mass=first.log.payload_mass)
    tau = {k: np.concatenate([p.tau[k] for p in preds]) for k in first.tau}
    return type(first)(log, tau, first.joint_names)


def _export(args: argparse.Namespace) -> int:
    from ..export import export_c
    from ..robot import load_robot_model
    from ._guard import guard_outputs

    model = load_robot_model(args.model)
    joint: int | str = int(args.joint) if args.joint.isdigit() else args.joint
    jname = model.joint_names[joint] if isinstance(joint, int) and joint < len(model.joint_names) else str(joint)
    prefix = args.name or f"{jname}_friction"
    out_dir = Path(args.out)
    guard_outputs([("--out", out_dir / f"{prefix}.h"), ("--out", out_dir / f"{prefix}.c")],
                  [("MODEL.json", args.model)], folder=("--out", args.out))
    est = model.joint_compensator(joint)
    res = export_c(est, args.out, name=prefix, float32=args.float32)
    payload = {"joint": jname, "header": str(res.header), "source": str(res.source),
               "functions": list(res.functions)}
    inputs = "x = {v, v} (the joint velocity twice, rad/s)" if res.n_linear else "x = {v} (rad/s)"
    fr = model.fits["fsnn"].friction[model.joint_names.index(jname)]
    note = ("; the steady sliding curve: the load-dependent term is not in it (zero load)" if fr.load else "")
    if fr.load:
        payload["note"] = "steady sliding curve at zero load (the model's load-dependent term is left out)"
    emit(args, payload, f"joint {jname}: wrote {res.header} and {res.source} (input {inputs}; output N m){note}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.robot_command == "fit":
        return _fit(args)
    if args.robot_command == "export":
        return _export(args)
    return _compare(args)
