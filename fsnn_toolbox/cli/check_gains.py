"""``fsnn check-gains``: design-check the gains of a PD + FSNN controller."""

from __future__ import annotations

import argparse
import math

from .._lawtable import LAW_NAMES, LAW_PARAMETERS
from ._common import finite_float

HELP = "design-check K_v, lambda and the adaptation law: Lyapunov bounds, poles, sampled limit"
DESCRIPTION = (
    "Ultimate bounds on r, e and e' for the chosen weight law (paper eq. 39 and its robust "
    "variants), the K_v needed for --e-max, a CasADi certificate that the Lyapunov derivative "
    "is <= 0 outside the claimed bound, the poles and damping of the error loop "
    "(python-control) and, with --sample-time, the largest stable adaptation gain of the "
    "sampled loop. eps_N is given (--eps-bound) or taken from a model and a log (--model "
    "--data: the max |residual|, with a quantile and its bootstrap interval). Exit status 0 "
    "when every check passes, 3 when one fails, 2 on bad input."
)

_float = finite_float  # every numeric option: a finite number


def _option(name: str) -> str:
    """The option of an argument's name (``lam`` -> ``--lambda``)."""
    return "--lambda" if name == "lam" else "--" + name.replace("_", "-")


def _loop_option(field: str) -> str:
    """The option of a LoopDescription field (``w_bound`` and ``w_max`` are ``--w-max``)."""
    return "--w-max" if field == "w_bound" else _option(field)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ._common import input_path

    g = p.add_argument_group("plant and gains")
    g.add_argument("--axis", choices=["translational", "rotational"],
                   help="axis kind: the units of every number (rotational: kg m^2, N m s/rad, rad; "
                        "translational: kg, N s/m, m). Default: read from --model, else rotational")
    g.add_argument("--inertia", type=_float, required=True, metavar="J", help="J in kg m^2")
    g.add_argument("--damping", type=_float, default=0.0, metavar="B",
                   help="B in N m s/rad (a lower bound; default 0, the conservative choice)")
    g.add_argument("--kv", type=_float, required=True, metavar="KV", help="K_v in N m s/rad")
    g.add_argument("--lambda", dest="lam", type=_float, metavar="L",
                   help="lambda in 1/s (K_p = K_v lambda); required for --controller pd_fsnn")
    c = p.add_argument_group("the drive's cascade (--controller cascade)")
    c.add_argument("--controller", choices=("pd_fsnn", "cascade"), default="pd_fsnn",
                   help="pd_fsnn (default): PD + FSNN with partial inverse dynamics; cascade: "
                        "tau = gain kv (kp e - q'), --kv being the velocity loop's gain")
    c.add_argument("--kp", type=_float, metavar="KP", help="cascade: position loop gain, 1/s")
    c.add_argument("--gain", type=_float, default=1.0, metavar="G",
                   help="cascade: amplifier gain, force (or torque) per drive unit (default 1)")
    c.add_argument("--feedforward-learned", action="store_true",
                   help="cascade: the FSNN's inputs include the reference, so eps_N also covers "
                        "the feed-forward J q_d'' + (K + B) q_d' the cascade lacks")
    e = p.add_argument_group("reconstruction error (one of)")
    e.add_argument("--eps-bound", type=_float, metavar="E", help="eps_N in N m")
    e.add_argument("--model", type=input_path, metavar="MODEL.json",
                   help="model file from fsnn fit (with --data)")
    e.add_argument("--data", type=input_path, metavar="DATA.csv",
                   help="log with the model's inputs and target (with --model)")
    s = p.add_argument_group("specs and law")
    s.add_argument("--disturbance-bound", type=_float, default=0.0, metavar="D",
                   help="b_d in N m (default 0)")
    s.add_argument("--e-max", type=_float, metavar="X", help="tracking spec on |e| in rad")
    s.add_argument("--law", choices=LAW_NAMES, default="gradient", help="weight law (default gradient)")
    s.add_argument("--sigma", type=_float, metavar="S", help="sigma-modification gain, 1/s")
    s.add_argument("--kappa", type=_float, metavar="K", help="e-modification gain, s/rad")
    s.add_argument("--w-max", type=_float, metavar="W",
                   help="bound on the ideal weights' norm W_B in N m (sigma, emod; taken from "
                        "the model with --model) and the projection radius M (projection)")
    s.add_argument("--dead-zone", type=_float, metavar="R",
                   help="dead-zone width in rad/s (deadzone law; default the needed width)")
    s.add_argument("--adaptation-gain", type=_float, metavar="F", help="F in N m")
    s.add_argument("--sample-time", type=_float, metavar="T", help="controller period T in s")
    s.add_argument("--phi-norm-sq", type=_float, metavar="P",
                   help="||phi||^2 of the network (taken from --model when given)")
    s.add_argument("--torque-limit", type=_float, metavar="U", help="torque limit in N m")
    s.add_argument("--reference-velocity-max", type=_float, default=0.0, metavar="V",
                   help="max |q_d'| in rad/s for the torque bound (default 0)")
    s.add_argument("--reference-accel-max", type=_float, default=0.0, metavar="A",
                   help="max |q_d''| in rad/s^2 for the torque bound (default 0)")
    s.add_argument("--friction-max", type=_float, metavar="FM",
                   help="max |F| in N m for the torque bound (default: max |prediction| on "
                        "--data, else 0)")
    s.add_argument("--static-friction", type=_float, metavar="FS",
                   help="F_s in N m: checks the stick band F_s / (K_v lambda) against --e-max")
    s.add_argument("--no-certificate", action="store_true",
                   help="skip the CasADi Lyapunov certificate")
    s.add_argument("--design", action="store_true",
                   help="also pick K_v, lambda (and F with --sample-time) by CasADi under every "
                        "given spec (needs --e-max); reported, not checked")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def run(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ._common import emit

    given = args.eps_bound is not None
    from_model = args.model is not None or args.data is not None
    if given == from_model:
        raise ConfigError("give either --eps-bound or both --model and --data")
    if from_model and (args.model is None or args.data is None):
        raise ConfigError("--model and --data go together (got only "
                          + ("--model" if args.model is not None else "--data") + ")")
    if args.controller == "cascade":
        from ._cascade import run_cascade

        return run_cascade(args)
    if args.lam is None:
        raise ConfigError("--lambda is required (for --controller pd_fsnn)")
    from ..design.loop import LoopDescription, in_analysable_range

    positive = ("inertia", "kv", "lam", "e_max", "sigma", "kappa", "dead_zone",
                "adaptation_gain", "sample_time", "phi_norm_sq", "torque_limit")
    non_negative = ("eps_bound", "w_max", "damping", "disturbance_bound", "reference_velocity_max",
                    "reference_accel_max", "friction_max", "static_friction")
    for name in positive + non_negative:
        v = getattr(args, name)
        if v is None:
            continue
        if (name in positive and not v > 0) or (name in non_negative and not v >= 0):
            raise ConfigError(f"{_option(name)} must be {'> 0' if name in positive else '>= 0'}, "
                              f"got {v!r}")
        # every option's range (the loop's again with the loop's other rules below)
        in_analysable_range(name, v, _option(name))
    projection = LAW_PARAMETERS[args.law] == "w_max"
    law_w = args.w_max
    # the rules the analysis needs (ranges, the poles' spread, the law's W_B): declared
    # once, in the design stage's LoopDescription
    LoopDescription(
        inertia=args.inertia, kv=args.kv, lam=args.lam, damping=args.damping,
        eps_bound=args.eps_bound, disturbance_bound=args.disturbance_bound, law=args.law,
        sigma=args.sigma, kappa=args.kappa, w_bound=None if projection or from_model else law_w,
        w_max=law_w if projection else None, dead_zone=args.dead_zone,
        adaptation_gain=args.adaptation_gain, sample_time=args.sample_time,
        phi_norm_sq=args.phi_norm_sq, owner="fsnn check-gains",
    ).check_analysable(_loop_option, weight_bound_from_model=from_model)

    from ..design import check_gains, eps_from_model

    friction_max = args.friction_max
    if from_model:
        eps = eps_from_model(args.model, args.data)
        if friction_max is None:
            from ..model.workflow import predict_log

            friction_max = float(abs(predict_log(args.model, args.data).frame["prediction"])
                                 .max())
    else:
        eps = args.eps_bound
    result = check_gains(
        inertia=args.inertia, kv=args.kv, lam=args.lam, eps_bound=eps, damping=args.damping,
        disturbance_bound=args.disturbance_bound, e_max=args.e_max, law=args.law,
        sigma=args.sigma, kappa=args.kappa,
        w_bound=None if projection or from_model else law_w,
        w_max=law_w if projection else None,
        dead_zone=args.dead_zone, adaptation_gain=args.adaptation_gain,
        sample_time=args.sample_time, phi_norm_sq=args.phi_norm_sq,
        torque_limit=args.torque_limit, reference_velocity_max=args.reference_velocity_max,
        reference_accel_max=args.reference_accel_max, friction_max=friction_max or 0.0,
        static_friction=args.static_friction, certificate=not args.no_certificate,
    )
    from ..data.units import axis_units, translate_units

    if args.axis is not None:
        axis = args.axis
    elif from_model:
        from ..model.modelfile import load_model

        axis = load_model(args.model).axis  # None (unknown) when the log said nothing
    else:
        axis = "rotational"
    payload = result.to_dict()
    for c in payload.get("checks") or []:
        if isinstance(c, dict) and c.get("unit"):
            c["unit"] = translate_units(str(c["unit"]), axis) if axis else ""
    payload["axis"] = axis
    payload["units"] = axis_units(axis)
    text = result.summary()
    if args.design:
        if args.e_max is None:
            raise ConfigError("--design needs --e-max (the tracking spec to design for)")
        from ..design import design_gains

        phi2 = args.phi_norm_sq or (result.sampled.phi_norm_sq if result.sampled else None)
        if phi2 is not None and not math.isfinite(phi2):
            phi2 = None
        if args.sample_time is not None and phi2 is None:
            raise ConfigError("--design with --sample-time needs --phi-norm-sq or --model")
        wb = result.eps.w_bound if from_model else (None if projection else law_w)
        des = design_gains(
            inertia=args.inertia, eps_bound=result.eps.eps_bound, e_max=args.e_max,
            damping=args.damping, disturbance_bound=args.disturbance_bound, law=args.law,
            sigma=args.sigma, kappa=args.kappa, w_bound=wb,
            w_max=law_w if projection else None,
            torque_limit=args.torque_limit, reference_velocity_max=args.reference_velocity_max,
            reference_accel_max=args.reference_accel_max, friction_max=friction_max or 0.0,
            static_friction=args.static_friction, sample_time=args.sample_time,
            phi_norm_sq=phi2)
        payload["design"] = des.to_dict()
        text += (f"\n  design ({'feasible' if des.feasible else 'INFEASIBLE'}): "
                 f"K_v = {des.kv:.6g} N m s/rad, lambda = {des.lam:.6g} 1/s, K_p = {des.kp:.6g}"
                 + (f", F = {des.adaptation_gain:.6g} N m (eta = {des.learning_rate:.6g})"
                    if math.isfinite(des.adaptation_gain) else "")
                 + f"; active: {', '.join(des.active) or 'none'}")
    emit(args, payload, translate_units(text, axis))
    if not result.passed:
        import sys

        sys.stderr.write(f"fsnn check-gains: check failed: {', '.join(result.failed)}\n")
        return 3
    return 0
