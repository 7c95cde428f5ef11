"""``fsnn lr``: maximum permissible learning rates of the delta rule (and the sampled law)."""

from __future__ import annotations

import argparse

from ._common import emit, finite_float, input_path, int_in

HELP = "maximum permissible learning rate of the delta rule (structural, and from data)"
DESCRIPTION = (
    "eta_max_sample = 2/sup||phi||^2 is the per-sample stability bound (the one the toolbox "
    "calls the maximum permissible learning rate; known from the structure alone). With "
    "--data: eta_max_mean = 2/lambda_max(R) (stability in the mean) and eta_max_trace = "
    "2/tr(R), R = E[phi phi^T]. With --sample-time and the controller gains: the largest "
    "adaptation gain of the sampled online law."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--inputs", type=int_in("--inputs", 1, 64), required=True, metavar="M", help="number of basis inputs")
    p.add_argument("--harmonics", type=int_in("--harmonics", 1, 100_000), required=True, metavar="N", help="harmonics per input")
    p.add_argument(
        "--form", choices=["product", "tensor"], default="product", help="basis form (default product)"
    )
    p.add_argument("--jump", type=int_in("--jump", 0, 64), default=0, metavar="K", help="number of sign jump neurons (default 0)")
    p.add_argument("--data", type=input_path, metavar="DATA.csv", help="a log for the data-driven bounds")
    p.add_argument(
        "--input",
        dest="columns",
        action="append",
        default=[],
        metavar="COL",
        help="basis input column of --data (repeat M times)",
    )
    p.add_argument("--time", metavar="COL", help="time column of --data (to derive velocity)")
    p.add_argument("--position", metavar="COL", help="position column of --data (to derive velocity)")
    p.add_argument(
        "--fraction",
        type=finite_float,
        metavar="X",
        help="fraction of the maximum to report as the rate to use (default: the paper's 25 %%)",
    )
    p.add_argument("--sample-time", type=finite_float, metavar="T", help="sample time of the online law (s)")
    p.add_argument("--inertia", type=finite_float, metavar="J", help="with --sample-time: plant inertia")
    p.add_argument("--kv", type=finite_float, metavar="KV", help="with --sample-time: PD gain K_v")
    p.add_argument("--lambda", dest="lam", type=finite_float, metavar="L", help="with --sample-time: lambda")
    p.add_argument("--damping", type=finite_float, default=0.0, metavar="B", help="with --sample-time: damping B")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ..errors import ParameterError
    from ..model import DEFAULT_LEARNING_RATE_FRACTION, FourierBasis, learning_rate_bounds

    if args.inputs < 1:
        raise ParameterError(f"--inputs must be an int >= 1, got {args.inputs}")
    if args.harmonics < 1:
        raise ParameterError(f"--harmonics must be an int >= 1, got {args.harmonics}")
    if not 0 <= args.jump <= args.inputs:
        raise ParameterError(f"--jump must be in [0, {args.inputs}], got {args.jump}")
    if args.fraction is None:
        args.fraction = DEFAULT_LEARNING_RATE_FRACTION
    if not (args.fraction > 0):
        raise ParameterError(f"--fraction must be > 0, got {args.fraction}")
    for opt, v in (("--sample-time", args.sample_time), ("--inertia", args.inertia), ("--kv", args.kv),
                   ("--lambda", args.lam), ("--damping", args.damping)):
        # the sampled bound's eigenvalues overflow far outside this range
        if v is not None and v != 0 and not 1e-9 <= abs(v) <= 1e9:
            raise ParameterError(f"{opt} = {v!r} is outside [1e-9, 1e9] in magnitude (SI units)")
    m = args.inputs
    X = None
    if args.data is not None:
        if len(args.columns) != m:
            raise ParameterError(
                f"--data needs --input exactly {m} time(s) (one per basis input), got {len(args.columns)}"
            )
        from ..data import DERIVED_NAMES, load_log

        derived = args.time is not None and args.position is not None
        need = [c for c in args.columns if not (derived and c in DERIVED_NAMES)]
        ds = load_log(args.data, columns=need, time=args.time, position=args.position)
        X = ds.matrix(args.columns)
        basis = FourierBasis.from_data(
            X, args.harmonics, form=args.form, input_names=args.columns, jump=tuple(range(args.jump))
        )
    else:
        basis = FourierBasis(
            (args.harmonics,) * m,
            ((-1.0, 1.0),) * m,
            (np.pi * 0.9,) * m,
            args.form,
            jump=tuple(range(args.jump)),
        )
    lb = learning_rate_bounds(basis, X)
    payload = {"n_inputs": m, "n_harmonics": args.harmonics, "form": args.form, **lb.to_dict(args.fraction)}
    sampled = None
    if args.sample_time is not None:
        missing = [
            f"--{n}"
            for n, v in (("inertia", args.inertia), ("kv", args.kv), ("lambda", args.lam))
            if v is None
        ]
        if missing:
            raise ParameterError(f"--sample-time needs {', '.join(missing)}")
        from ..design import sampled_adaptation_bound

        sampled = sampled_adaptation_bound(
            basis.sup_phi_norm_sq,
            inertia=args.inertia,
            kv=args.kv,
            lam=args.lam,
            sample_time=args.sample_time,
            damping=args.damping,
        )
        payload["sampled"] = sampled.to_dict() if hasattr(sampled, "to_dict") else sampled

    def human() -> str:
        lines = [
            f"{lb.n_neurons} neurons ({args.form}, {m} input(s), N={args.harmonics}); structural ||phi||^2 = {lb.phi_norm_sq:g}",
            f"  eta_max_sample = 2/sup||phi||^2 = {lb.eta_max_sample:.6g}   (per-sample stability: the maximum permissible rate)",
        ]
        if lb.eta_max_mean is not None:
            lines += [
                f"  eta_max_mean   = 2/lambda_max(R) = {lb.eta_max_mean:.6g}   (stability in the mean, {lb.n_samples} samples)",
                f"  eta_max_trace  = 2/tr(R)         = {lb.eta_max_trace:.6g}",
                f"  slowest mode at {args.fraction:g} x eta_max_sample: {lb.convergence_samples(args.fraction * lb.eta_max_sample):.4g} samples",
            ]
        lines.append(
            f"  rate to use ({args.fraction:g} of eta_max_sample): {args.fraction * lb.eta_max_sample:.6g}"
        )
        if sampled is not None:
            d = payload["sampled"]
            lines.append(
                "  sampled online law: "
                + ", ".join(f"{k} = {v}" for k, v in d.items() if not isinstance(v, (list, dict)))
            )
        return "\n".join(lines)

    emit(args, payload, human)
    return 0
