"""``fsnn simulate``: run one closed-loop scenario (TOML) and write its signals."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import check_scenario_exists, compile_notice, emit, progress, scenario_arg

HELP = "simulate a closed-loop scenario (TOML): plant, friction, controller, weight law"
DESCRIPTION = (
    "Run the scenario through the compiled closed-loop kernel (exact stick-slip plant step). "
    "SCENARIO is a TOML file or the name of a shipped one (paper_pd, paper_n2, paper_n5, "
    "paper_exact, paper_sampled_10ms). With --out DIR, writes DIR/<name>.csv (the logged "
    "signals) and DIR/<name>.json (the summary), atomically."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=scenario_arg, metavar="SCENARIO.toml",
                   help="scenario file, or the name of a shipped scenario")
    p.add_argument("--out", metavar="DIR", help="write <name>.csv and <name>.json here")
    p.add_argument("--log-weights", action="store_true",
                   help="log the weights at every log instant: --out DIR/<name>_weights.csv "
                        "(time and one column per neuron); needs --out and adaptive weights")
    p.add_argument("--allow-long", action="store_true",
                   help="run even past the step/log limits (50e6 steps, 1e8 logged values)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    import json

    from .._files import write_text_atomic
    from ..sim import load_scenario, simulate
    from ._common import to_jsonable

    name = args.scenario
    check_scenario_exists(name)
    if args.log_weights and not args.out:
        from ..errors import ParameterError

        raise ParameterError("--log-weights writes <name>_weights.csv into --out DIR: give --out")
    if args.out is not None and not str(args.out).strip():
        from ..errors import ParameterError

        raise ParameterError("--out: an empty folder name")
    sc = load_scenario(name)
    if args.log_weights and not sc.controller.has_fsnn and sc.controller.kind != "regressor":
        from ..errors import ParameterError

        raise ParameterError(f"--log-weights: the controller {sc.controller.kind!r} of {sc.name!r} has "
                             "no adaptive weights to log")
    if args.out:
        from ._common import scenario_files
        from ._guard import guard_outputs

        out = Path(args.out)
        names = [f"{sc.name}.csv", f"{sc.name}.json"]
        if sc.replay is not None:
            names.append(f"{sc.name}_replay.csv")
        if args.log_weights:
            names.append(f"{sc.name}_weights.csv")
        guard_outputs([("--out", out / n) for n in names],
                      [("SCENARIO.toml", name if Path(name).exists() else None), *scenario_files(sc)],
                      folder=("--out", out))
    compile_notice("sim")
    bar = progress(1.0, f"fsnn simulate {sc.name}")
    # chunks only for long runs (a progress bar for runs longer than about a second)
    res = simulate(sc, log_weights=args.log_weights, allow_long=args.allow_long,
                   progress=bar if sc.time.n_steps > 2_000_000 else None)
    bar(1.0)
    payload = res.to_dict()
    from ..data.units import axis_units

    # the simulator's plant is the paper's wheel: SI rotational units throughout
    payload.setdefault("axis", "rotational")
    payload.setdefault("units", {**axis_units("rotational"), "time": "s"})
    if args.out:
        from ..data import write_log

        out = Path(args.out)
        csv = out / f"{sc.name}.csv"
        js = out / f"{sc.name}.json"
        files = [str(csv), str(js)]
        if res.replay_signals is not None:
            # the replay: simulated against measured, on the run's log grid
            rcsv = out / f"{sc.name}_replay.csv"
            write_log(res.replay_signals, rcsv)
            files.insert(1, str(rcsv))
        if args.log_weights and res.weights_history is not None:
            wcsv = out / f"{sc.name}_weights.csv"
            write_log(_weights_table(res), wcsv)
            files.insert(-1, str(wcsv))
        write_log(res.to_frame(), csv)
        write_text_atomic(js, json.dumps(to_jsonable(payload), indent=2, allow_nan=False) + "\n")
        payload["files"] = files

    def human() -> str:
        from ..sim.timeresp import simulation_summary

        lines = [simulation_summary(res)]
        for note in (res.extra.get("plant_model") or {}).get("notes", []):
            lines.append(f"  plant: {note}")
        rp = res.extra.get("replay")
        for what in ("force", "position"):
            if rp and what in rp:
                f = rp[what]
                pd_ = f["per_direction"]
                lines.append(f"  replay {what} ({f['column']}): rel. error {f['rel_error_pct']:.3f} %, "
                             f"RMS {f['rms']:.4g}, max {f['max_abs']:.4g}; per direction + "
                             f"{pd_['positive']['rel_error_pct']:.3f} %, - {pd_['negative']['rel_error_pct']:.3f} %, "
                             f"rest {pd_['rest']['rel_error_pct']:.3f} %")
        if args.out:
            lines.append("  wrote " + ", ".join(payload["files"]))
        return "\n".join(lines)

    emit(args, payload, human)
    return 0


def _weights_table(res: object) -> dict[str, object]:
    """``t`` and one column per neuron (the basis's feature names when they are usable)."""
    import numpy as np

    wh = np.asarray(res.weights_history)  # type: ignore[attr-defined]
    t = np.asarray(res.t)[: wh.shape[0]]  # type: ignore[attr-defined]
    basis = getattr(res, "basis", None)
    names = list(basis.feature_names()) if basis is not None else []
    ok = (len(names) == wh.shape[1] and len(set(names)) == len(names)
          and all(n and n == n.strip() and "," not in n and '"' not in n and n != "t" for n in names))
    cols = [f"W[{i}] {n}" for i, n in enumerate(names)] if ok else [f"W[{i}]" for i in range(wh.shape[1])]
    table: dict[str, object] = {"t": t}
    for j, c in enumerate(cols):
        table[c] = wh[:, j]
    return table
