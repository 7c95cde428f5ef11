"""``fsnn fit``: fit an FSNN to a logged CSV and write a model file."""

from __future__ import annotations

import argparse

from ._common import emit, finite_float, input_path, int_in

HELP = "fit an FSNN to a logged CSV (least squares or delta rule) and write a model file"
DESCRIPTION = (
    "Fit y = W^T phi(inputs) + c^T linear to a CSV log. With --time and --position, the "
    "signals 'velocity' and 'acceleration' are derived (zero-phase Butterworth low-pass, "
    "central differences) and can be used in --input/--linear. The last --valid-fraction "
    "of the log (time order) is held back and reported separately."
)


def _unit(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"--unit expects COLUMN=UNIT, got {text!r}")
    k, v = text.split("=", 1)
    return k.strip(), v.strip()


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("data", type=input_path, metavar="DATA.csv", help="the log: CSV, MATLAB .mat or Parquet")
    p.add_argument("--target", required=True, metavar="COL", help="column to fit (force/torque)")
    p.add_argument(
        "--input",
        dest="inputs",
        action="append",
        required=True,
        metavar="COL",
        help="basis input column (repeat for several)",
    )
    p.add_argument(
        "--linear",
        action="append",
        default=[],
        metavar="COL",
        help="linear regressor beside the FSNN, e.g. acceleration (repeatable)",
    )
    p.add_argument("--time", metavar="COL", help="time column (s), strictly increasing")
    p.add_argument("--position", metavar="COL", help="position column to derive velocity/acceleration from")
    p.add_argument(
        "--cutoff", type=finite_float, metavar="HZ", help="low-pass cut-off for derivation (default fs/10)"
    )
    p.add_argument("--edge", type=int_in("--edge", 0, 10**9), metavar="N", help="samples dropped at each end after derivation")
    p.add_argument("--decimate", type=int_in("--decimate", 1, 10**9), default=1, metavar="K", help="keep every K-th sample (default 1)")
    p.add_argument("--harmonics", type=int_in("--harmonics", 1, 100_000), default=2, metavar="N", help="harmonics per input (default 2)")
    p.add_argument(
        "--form",
        choices=["product", "tensor"],
        default="product",
        help="product: the paper's 1+(2N)^m neurons; tensor: (1+2N)^m (default product)",
    )
    p.add_argument(
        "--method",
        choices=["lstsq", "delta"],
        default="lstsq",
        help="exact least squares or the paper's delta rule (default lstsq)",
    )
    p.add_argument(
        "--learning-rate-fraction",
        type=finite_float,
        default=None,
        metavar="X",
        help="delta rule: fraction of the maximum permissible rate 2/sup||phi||^2 (default 0.25)",
    )
    p.add_argument("--learning-rate", type=finite_float, metavar="ETA", help="delta rule: absolute learning rate")
    p.add_argument(
        "--epochs", type=int_in("--epochs", 1, 10**7), default=None, metavar="K", help="delta rule: maximum epochs (default 100)"
    )
    p.add_argument("--seed", type=int_in("--seed", 0, 2**63 - 1), default=None, help="delta rule: shuffling seed (default 0)")
    p.add_argument(
        "--valid-fraction",
        type=finite_float,
        default=0.2,
        metavar="X",
        help="last fraction of the log held back for validation (default 0.2)",
    )
    p.add_argument(
        "--exclude-below", type=finite_float, metavar="V", help="drop samples with |first input| < V (stuck samples)"
    )
    p.add_argument(
        "--exclude-transitions",
        type=float,
        metavar="SECONDS",
        help="drop samples within +-SECONDS of a stick/slip transition (needs --time): the "
        "filtered acceleration is smeared there and biases the inertia term",
    )
    p.add_argument(
        "--stick-velocity",
        type=float,
        metavar="V",
        help="with --exclude-transitions: |first input| < V counts as stuck (default 2 %% of its max)",
    )
    p.add_argument(
        "--stick-band",
        choices=["events"],
        default=None,
        help="two-stage fit of a stick-slip log (with --exclude-transitions): the inertia on "
        "the sliding samples, then the friction curve on every sample but the stuck "
        "intervals, its one-sided limits at rest pinned to F(0+-) from the breakaway events",
    )
    p.add_argument(
        "--curve-input",
        metavar="COL",
        default=None,
        help="with --stick-band: fit the friction curve (stage 2) on this measured velocity column "
        "instead of the --input (a filter-derived velocity smears the Stribeck region); the stuck "
        "intervals are found on it too",
    )
    p.add_argument(
        "--jump",
        action="append",
        default=[],
        metavar="COL",
        help="add a jump neuron sign(COL) at zero (COL must be an --input)",
    )
    p.add_argument(
        "--jump-kind",
        choices=["sign", "stribeck"],
        default=None,
        help="sign, or sign + Stribeck bump sign(x)exp(-(x/vs)^2) with vs fitted",
    )
    p.add_argument("--ridge", type=finite_float, default=0.0, metavar="A", help="ridge penalty A||w||^2 (default 0)")
    p.add_argument(
        "--shape",
        metavar="SPEC",
        help="shape constraints on the friction curve (one basis input), comma-separated: physical "
        "(= dissipative,monotone), dissipative, monotone, monotone-from=V, max-negative-slope=S, "
        "edge-slope=S, edge-fraction=X, stick-band=V, odd, independent, bias (keep the bias neuron), "
        "grid=K; least squares becomes a QP (CasADi qpOASES), the delta rule is projected",
    )
    p.add_argument("--period-fraction", type=finite_float, default=None, metavar="X",
                   help="share of the base period the domain spans, in (0, 1] (default 0.9; at 0.5 the "
                   "first harmonic is monotone over the domain)")
    p.add_argument("--smoothness", type=finite_float, default=0.0, metavar="A",
                   help="curvature penalty A n mean((W^2 f'')^2) on the friction curve (least squares; "
                   "default 0): an alternative to cutting harmonics")
    p.add_argument(
        "--unit",
        action="append",
        type=_unit,
        default=[],
        metavar="COL=UNIT",
        help="unit of a column, recorded in the model file (repeatable)",
    )
    p.add_argument(
        "--criterion",
        choices=["equation", "simulation"],
        default="equation",
        help="equation: one-step least squares (or delta rule); simulation: that refined by the "
        "simulation error of the position over truncated windows (needs --time, --position, "
        "--linear acceleration); both criteria's figures are printed either way",
    )
    p.add_argument("--oe-window", type=float, metavar="S",
                   help="simulation criterion: window length in s (default the held-back part's duration)")
    p.add_argument("--oe-ridge", type=float, default=1e-2, metavar="A",
                   help="simulation criterion: pull towards the least-squares solution (default 0.01)")
    p.add_argument("--oe-max-nfev", type=int, default=60, metavar="K",
                   help="simulation criterion: most criterion evaluations per model (default 60)")
    p.add_argument("--no-baselines", action="store_true",
                   help="do not fit the parametric baselines (Coulomb+viscous+offset, direction-dependent)")
    p.add_argument("--select", action="append", default=[], metavar="NAME=VALUES",
                   help="choose harmonics, ridge, smoothness or period_fraction by blocked time-series cross-validation "
                   "on the estimation part only (e.g. harmonics=3..12, ridge=0,1e-3,1e-1; repeatable: "
                   "their product is searched); scored by the free-run simulation error of each left-out "
                   "block when --time and --position are given and --linear has acceleration, else by "
                   "the one-step error (always with --stick-band: each fold is then the whole two-stage "
                   "fit with the block held out)")
    p.add_argument("--select-folds", type=int, default=5, metavar="K",
                   help="contiguous blocks of the estimation part for --select (default 5)")
    p.add_argument("--validate", action="append", default=[], type=input_path, metavar="OTHER.csv",
                   help="score the fitted model on another log it never saw (one-step and simulation "
                   "error; repeatable)")
    p.add_argument("-o", "--output", required=True, metavar="MODEL.json", help="model file to write")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _human(ident, selected=None, validation=None, *, out: str) -> str:  # noqa: ANN001
    from ..data.units import show_unit

    res = ident.fit
    d = res.to_dict()
    un = d["units"]
    tu = show_unit(un["target"])
    lines = [
        f"fitted {d['n_neurons']} neurons ({d['form']}, N={d['n_harmonics']}) by {d['method']}"
        + (" refined by simulation error" if ident.criterion == "simulation" else "")
        + f" on {d['n_estimation']} samples; axis {d['axis'] or 'unknown'}; model written to {out}",
    ]
    if d["n_transitions"] or res.document.get("data", {}).get("exclude_transitions"):
        lines.append(
            f"  dropped {d['n_excluded_transitions']} samples within +-"
            f"{res.document['data']['exclude_transitions']:g} s of {d['n_transitions']} stick/slip "
            f"transitions (stuck: |{res.stages.get('inertia', {}).get('input', res.inputs[0])}| < "
            f"{d['stick_velocity']:.4g})"
        )
    if res.stick_band is not None:
        lines.append(f"  {res.stick_band.summary(tu)}")
        for stage in res.stages.values():
            lines.append(f"  stage on {stage['rows']} samples: {stage['what']}")
    idf = res.identifiability
    if idf is not None:
        lines.append(f"  identifiability: {idf.summary()}")
    for name, coef in d["linear"].items():
        lines.append(f"  linear term {name}: {coef:.6g} {show_unit(un['linear_coefficients'].get(name, ''))}")
    hdr = (f"  {'part':<11}{'n':>8}{'RMSE [' + tu + ']':>16}{'FIT %':>9}{'R2':>9}{'rel.err %':>11}"
           f"{'max|err| [' + tu + ']':>18}")
    lines.append("  one step, all samples of each part:")
    lines.append(hdr)
    for part in ("estimation", "validation"):
        m = d["metrics"][part]
        if m:
            lines.append(
                f"  {part:<11}{m['n']:>8}{m['rmse']:>16.5g}{m['fit_percent']:>9.2f}"
                f"{m['r2']:>9.4f}{m['relative_error_percent']:>11.3f}{m['max_abs_error']:>18.4g}"
            )
    qu = show_unit(ident.units.get("position", ""))
    lines.append(f"  models fitted by {ident.criterion} error; one step = force rel. error %, "
                 f"simulation = free-run position RMSE [{qu}] and FIT %; est./valid. parts:")
    lines.append(f"  {'model':<24}{'params':>7}{'1-step est':>11}{'1-step val':>11}{'sim est':>11}"
                 f"{'sim val':>11}{'FIT val %':>10}  static band [{tu}]")

    def g(m, k):  # noqa: ANN001, ANN202
        return f"{getattr(m, k):.4g}" if m is not None else "-"

    for ms in ident.models:
        e, s = ms.equation, ms.simulation
        band = "-" if any(x != x for x in ms.static_band) else f"[{ms.static_band[0]:.4g}, {ms.static_band[1]:.4g}]"
        lines.append(f"  {ms.name:<24}{ms.n_params:>7}{g(e['estimation'], 'relative_error_percent'):>11}"
                     f"{g(e['validation'], 'relative_error_percent'):>11}{g(s['estimation'], 'rmse'):>11}"
                     f"{g(s['validation'], 'rmse'):>11}{g(s['validation'], 'fit_percent'):>10}  {band}")
    if ident.note:
        lines.append(f"  no simulation figures: {ident.note}")
    lines.append("  one-step " + ident.resid_equation.verdict())
    if ident.resid_simulation is not None:
        lines.append("  simulation (valid.) " + ident.resid_simulation.verdict())
    lb = d["learning_rate_bounds"]
    lines.append(
        f"  max permissible delta-rule rate eta_max_sample = 2/sup||phi||^2 = {lb['eta_max_sample']:.6g}"
        + (f"; used {d['learning_rate']:.6g}" if d["learning_rate"] else "")
    )
    if d["jump_effect"]:
        j = d["jump_effect"]
        lines.append(
            f"  jump neurons{' (least-squares fit)' if ident.criterion == 'simulation' else ''}: "
            f"RMSE {j['rmse_without_jump']:.4g} -> {j['rmse_with_jump']:.4g} {tu}, "
            f"max|err| {j['max_abs_error_without_jump']:.4g} -> {j['max_abs_error_with_jump']:.4g} {tu}"
        )
    info = getattr(res.model, "shape_info_", None)
    if res.model.shape is not None or info is not None:
        from ..model.shape import ShapeSpec

        spec = ShapeSpec.coerce(res.model.shape)
        lines.append("  shape: " + (spec.describe() if spec else "none")
                     + (f"; smoothness {res.model.smoothness:g}" if res.model.smoothness else ""))
        if info is not None:
            lines.append("  " + info.summary()
                         + (" (least-squares fit, before the simulation refinement)"
                            if ident.criterion == "simulation" else ""))
        cons = getattr(res.model, "constraints_", None)
        if cons is not None and ident.criterion == "simulation":
            act = cons.active(res.model.weights_, rtol=1e-6)
            lines.append("  after the simulation refinement: "
                         + (", ".join(f"{k} {v}" for k, v in sorted(act.items())) or "none")
                         + f" of {cons.n_rows} rows active (violation {cons.violation(res.model.weights_):.2g})")
    od = _outside(res)
    lines.append(f"  outside the fitted domain (edge value held): estimation {100 * od['estimation']:.3g} %, "
                 f"validation {100 * od['validation']:.3g} % of samples")
    if selected is not None:
        lines.append("  " + selected.summary())
    for row in validation or []:
        o, sm = row["one_step"], row.get("simulation")
        qu2 = show_unit(row.get("simulation_units", ""))
        out_share = row["outside_domain_fraction"]
        lines.append(f"  on {row['path']} (not seen by the fit): one-step rel. error {o['relative_error_percent']:.4g} %"
                     + (f", simulation RMSE {sm['rmse']:.4g} {qu2}, FIT {sm['fit_percent']:.2f} %" if sm
                        else f"; not simulated: {row.get('note', '')}")
                     + f"; outside the domain: {100 * out_share.get('logged', 0.0):.2g} % of samples"
                     + (f" ({100 * out_share['simulated']:.2g} % simulated)" if "simulated" in out_share else ""))
    if d["lstsq"] and d["lstsq"]["solver"] != "cholesky":
        lines.append(f"  solved by {d['lstsq']['solver']}: minimum-norm weights in the "
                     f"{d['lstsq']['rank']} determined directions")
    return "\n".join(lines)


def _outside(fit) -> dict:  # noqa: ANN001
    """Share of the estimation and validation samples outside the basis domain."""
    from ..ident.compare import outside_share

    X = fit.dataset.matrix(fit.columns)
    n = fit.n_estimation
    b = fit.model.basis_
    return {"estimation": outside_share(b, X[:n]), "validation": outside_share(b, X[n:])}


def _select(args: argparse.Namespace, shape_kw: dict):  # noqa: ANN202
    from ..errors import ParameterError
    from ..ident import parse_select, select_hyperparameters
    from ..ident.select import default_criterion

    cand = parse_select(args.select)
    if args.select_folds < 2:
        raise ParameterError(f"--select-folds must be >= 2, got {args.select_folds}")
    if "smoothness" in cand and len(args.inputs) != 1:
        raise ParameterError("--select smoothness needs one --input (the velocity)")
    crit = default_criterion(args.time, args.position, args.linear, args.stick_band)
    two = ({"stick_band": args.stick_band, "curve_input": args.curve_input} if args.stick_band
           else {})
    return select_hyperparameters(
        args.data, cand, criterion=crit, n_folds=args.select_folds, target=args.target, inputs=args.inputs,
        linear=args.linear, time=args.time, position=args.position, cutoff=args.cutoff, edge=args.edge,
        decimate=args.decimate, units=dict(args.unit) or None, valid_fraction=args.valid_fraction,
        exclude_below=args.exclude_below, exclude_transitions=args.exclude_transitions,
        stick_velocity=args.stick_velocity, n_harmonics=args.harmonics, form=args.form, jump=args.jump,
        jump_kind=args.jump_kind, ridge=args.ridge, **two, **shape_kw)


def _shape_kwargs(args: argparse.Namespace) -> dict:
    from ..errors import ParameterError
    from ..model.shape import ShapeSpec

    out: dict = {}
    if args.period_fraction is not None:
        if not 0 < args.period_fraction <= 1:
            raise ParameterError(f"--period-fraction must be in (0, 1], got {args.period_fraction}")
        out["period_fraction"] = float(args.period_fraction)
    if args.shape is not None:
        if len(args.inputs) != 1:
            raise ParameterError(f"--shape needs one --input (the velocity), got {len(args.inputs)}")
        out["shape"] = ShapeSpec.parse(args.shape)
    if args.smoothness:
        if args.smoothness < 0:
            raise ParameterError(f"--smoothness must be >= 0, got {args.smoothness}")
        if len(args.inputs) != 1:
            raise ParameterError(f"--smoothness needs one --input (the velocity), got {len(args.inputs)}")
        if args.method != "lstsq":
            raise ParameterError("--smoothness is a least-squares penalty: drop --method delta")
        out["smoothness"] = float(args.smoothness)
    return out


def run(args: argparse.Namespace) -> int:
    from ..errors import ParameterError
    from ..ident import identify_log
    from ._guard import guard_outputs

    # options that would be silently ignored are errors
    delta_only = [f for f, v in (("--learning-rate", args.learning_rate),
                                 ("--epochs", args.epochs), ("--seed", args.seed)) if v is not None]
    if args.method == "lstsq" and delta_only:
        raise ParameterError(f"{delta_only[0]} is an option of the delta rule; add --method delta "
                             "(least squares has no learning rate, epochs or shuffling)")
    if args.learning_rate is not None and args.learning_rate_fraction is not None:
        raise ParameterError("give --learning-rate or --learning-rate-fraction, not both")
    if args.jump_kind is not None and not args.jump:
        raise ParameterError("--jump-kind needs --jump COL (the input that gets the jump neuron)")
    if args.target == "prediction":
        raise ParameterError("--target 'prediction' is reserved: fsnn predict writes a column of "
                             "that name; rename the column")
    if args.target in args.inputs or args.target in args.linear:
        raise ParameterError(f"--target {args.target!r} is also an --input or --linear regressor")
    from ..model.lr import DEFAULT_LEARNING_RATE_FRACTION

    if args.learning_rate_fraction is None:
        args.learning_rate_fraction = DEFAULT_LEARNING_RATE_FRACTION
    args.epochs = 100 if args.epochs is None else args.epochs
    args.seed = 0 if args.seed is None else args.seed
    args.jump_kind = args.jump_kind or "sign"
    if args.oe_window is not None:
        if args.criterion != "simulation":
            raise ParameterError("--oe-window is a setting of --criterion simulation (it does nothing "
                                 "with --criterion equation)")
        import math

        if not (math.isfinite(args.oe_window) and args.oe_window > 0):
            raise ParameterError(f"--oe-window must be a finite number of seconds > 0, got {args.oe_window!r}")
    guard_outputs([("-o", args.output)],
                  [("DATA.csv", args.data)] + [("--validate", v) for v in args.validate or ()])

    if args.oe_max_nfev < 1:
        raise ParameterError(f"--oe-max-nfev must be >= 1, got {args.oe_max_nfev}")
    shape_kw = _shape_kwargs(args)
    selected = None
    if args.select:
        selected = _select(args, shape_kw)
        args.harmonics = selected.best.get("n_harmonics", args.harmonics)
        args.ridge = selected.best.get("ridge", args.ridge)
        if "period_fraction" in selected.best:
            shape_kw["period_fraction"] = selected.best["period_fraction"]
        if "smoothness" in selected.best:
            shape_kw["smoothness"] = selected.best["smoothness"]
    from ._common import phase

    phase(f"fsnn fit: fitting {args.data} by {args.criterion} error"
          + (" (least squares, then simulation-error refinement: up to "
             f"{args.oe_max_nfev} evaluations per model)" if args.criterion == "simulation" else ""))
    res = identify_log(
        args.data,
        criterion=args.criterion,
        baselines=not args.no_baselines,
        oe_window=args.oe_window,
        oe_ridge=args.oe_ridge,
        oe_max_nfev=args.oe_max_nfev,
        target=args.target,
        inputs=args.inputs,
        linear=args.linear,
        time=args.time,
        position=args.position,
        cutoff=args.cutoff,
        edge=args.edge,
        decimate=args.decimate,
        units=dict(args.unit) or None,
        valid_fraction=args.valid_fraction,
        exclude_below=args.exclude_below,
        exclude_transitions=args.exclude_transitions,
        stick_velocity=args.stick_velocity,
        stick_band=args.stick_band,
        **({"curve_input": args.curve_input} if args.curve_input else {}),
        n_harmonics=args.harmonics,
        form=args.form,
        method=args.method,
        jump=args.jump,
        jump_kind=args.jump_kind,
        ridge=args.ridge,
        learning_rate=args.learning_rate,
        learning_rate_fraction=args.learning_rate_fraction,
        epochs=args.epochs,
        random_state=args.seed,
        **shape_kw,
    )
    validation = None
    if args.validate:
        # scored before the model is written: a log that cannot be used leaves no file
        from ..ident import validate_on_logs
        from ..model.modelfile import model_from_dict

        validation = validate_on_logs(model_from_dict(res.fit.document, source=str(args.output)), args.validate)
    res.save(args.output)
    payload = {"model": str(args.output), **res.to_dict()}
    info = getattr(res.fit.model, "shape_info_", None)
    payload["shape"] = {"spec": res.fit.document["estimator"].get("shape"),
                        "smoothness": float(res.fit.model.smoothness),
                        "solve": info.to_dict() if info is not None else None}
    payload["selection"] = selected.to_dict() if selected is not None else None
    payload["validation_logs"] = validation
    payload["outside_domain_fraction"] = _outside(res.fit)
    ident_info = (res, selected, validation)
    emit(args, payload, lambda: _human(*ident_info, out=args.output))
    return 0
