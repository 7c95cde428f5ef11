"""``fsnn predict``: apply a model file to a log."""

from __future__ import annotations

import argparse
import sys

from ._common import emit, input_path

HELP = "apply a model file to a CSV log; write it with a 'prediction' column and report metrics"
DESCRIPTION = (
    "Loads the log the way the model's training data was loaded (same time/position "
    "columns, filter and edges), predicts, and writes the data with a 'prediction' column "
    "to -o (or to stdout as CSV when neither -o nor --json is given). When the model's "
    "target column is present, the fit metrics are reported."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", type=input_path, metavar="MODEL.json", help="model file from fsnn fit")
    p.add_argument("data", type=input_path, metavar="DATA.csv", help="the log: CSV, MATLAB .mat or Parquet")
    p.add_argument("-o", "--output", metavar="PRED.csv", help="CSV to write (data + prediction)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _unit(res) -> str:  # noqa: ANN001
    from ..data.units import show_unit

    return show_unit(res.model.units.get(str(res.model.target), ""))


def run(args: argparse.Namespace) -> int:
    from ..data import write_log
    from ..model.workflow import predict_log
    from ._guard import guard_outputs

    if args.output is not None:
        guard_outputs([("-o", args.output)], [("MODEL.json", args.model), ("DATA.csv", args.data)])
    res = predict_log(args.model, args.data)  # a non-finite prediction is refused there
    if args.output:
        write_log(res.frame, args.output)
    elif not args.json:
        res.frame.to_csv(sys.stdout, index=False, float_format=None)
        if res.metrics is not None:
            m = res.metrics
            sys.stderr.write(
                f"fsnn predict: RMSE {m.rmse:.5g} {_unit(res)}, FIT {m.fit_percent:.2f} %, "
                f"relative error {m.relative_error_percent:.3f} %\n"
            )
        return 0
    payload = {"output": args.output, **res.to_dict()}

    def human() -> str:
        s = f"predicted {len(res.frame)} rows" + (f", written to {args.output}" if args.output else "")
        if res.metrics is not None:
            m = res.metrics
            s += (
                f"\n  against {res.model.target}: RMSE {m.rmse:.5g} {_unit(res)}, FIT {m.fit_percent:.2f} %, "
                f"R2 {m.r2:.4f}, relative error {m.relative_error_percent:.3f} %, max|err| {m.max_abs_error:.4g} "
                f"{_unit(res)}"
            )
        if res.outside_domain_fraction > 0:
            s += f"\n  {100 * res.outside_domain_fraction:.2f} % of samples were outside the model's domain (clipped)"
        return s

    emit(args, payload, human)
    return 0
