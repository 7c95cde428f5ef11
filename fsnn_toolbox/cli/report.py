"""``fsnn report``: build the HTML and PDF validation report of a study recipe."""

from __future__ import annotations

import argparse
import sys
import time

HELP = "build the HTML and PDF validation report of a study recipe (reports/*.toml)"
DESCRIPTION = (
    "Runs the study a recipe describes (data, FSNN fit and parametric baselines, learning-rate "
    "bounds, gain checks, closed-loop runs) and writes NAME.html (one self-contained file: "
    "inline CSS and SVG, no script, no network) and NAME.pdf (WeasyPrint, the 'pdf' extra). "
    "Files go to --out, by default the out/ folder next to the recipe (reports/out/ for the "
    "shipped recipes). One progress line per section on stderr. Exit status 0 when the report "
    "was written and its verdict is PASS, 3 when it was written and a check failed (FAIL; the "
    "files are still written), 2 on a bad recipe or a missing extra (the HTML is still written "
    "when only WeasyPrint is missing)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ._common import input_path

    p.add_argument("recipe", type=input_path, metavar="RECIPE.toml", help="the study recipe")
    p.add_argument("--out", metavar="DIR",
                   help="output folder (default: out/ next to the recipe, e.g. reports/out/)")
    p.add_argument("--format", default="html,pdf", metavar="html,pdf",
                   help="comma-separated formats to write (default html,pdf)")
    p.add_argument("--strict", action="store_true",
                   help="accepted for compatibility: a FAIL verdict always exits with status 3")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--sweep", metavar="DIR",
                   help="add the robustness section of a finished `fsnn sweep` folder (OUT/<name>/)")
    p.add_argument("--json", action="store_true",
                   help='print {"html", "pdf", "verdict", "checks", "seconds"} as one JSON object')


def run(args: argparse.Namespace) -> int:
    from ..report import build_report
    from ..report.verdict import count_line
    from ._common import compile_notice, emit

    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not args.quiet:
            sys.stderr.write(f"fsnn report: {msg} [{time.perf_counter() - t0:.1f} s]\n")
            sys.stderr.flush()

    formats = [f for f in str(args.format).split(",") if f.strip()]
    from pathlib import Path

    robot_doc = _robot_recipe(args.recipe)
    if robot_doc is not None:
        return _robot_report(args, robot_doc, formats, say)
    compile_notice("model", "sim")

    from ..report import default_out_dir, load_recipe
    from ._guard import guard_outputs

    if not {f.strip().lower() for f in formats} <= {"html", "pdf"}:
        # the same message as build_report, before the recipe is read for the output check
        build_report(args.recipe, out_dir=args.out, formats=formats, progress=say)
    if args.out is not None and not str(args.out).strip():
        from ..errors import OutputError

        raise OutputError("--out: an empty folder name")
    rec = load_recipe(args.recipe)
    if args.out is None:
        from .._inputs import original_names
        from ..errors import ParameterError

        if original_names(str(args.recipe)) != str(args.recipe):
            # a recipe read from a stream sits in a private copy deleted at exit: no "next to it"
            raise ParameterError(f"{original_names(str(args.recipe))}: a recipe read from a stream has no "
                                 "folder to write next to; give --out DIR")
    out_dir = Path(args.out) if args.out is not None else default_out_dir(args.recipe)
    ins: list[tuple[str, object]] = [("RECIPE.toml", args.recipe), ("[data].path", rec.data.path)]
    ins += [("[hunting].model", getattr(rec, "hunting_model", None)),
            ("[robustness].sweep", getattr(rec, "robustness_sweep", None)),
            ("[verdict].replay", getattr(rec.verdict, "replay", None))]
    ins += [("[fit].validation_logs", p) for p in getattr(rec.fit, "validation_logs", None) or []]
    for key in ("machine_replay", "machine_twin"):
        ins += [(f"[machine].{key.split('_')[1]}", p) for _label, p in getattr(rec, key, None) or []]
    guard_outputs([("--out", out_dir / f"{rec.name}.{ext}") for ext in ("html", "pdf")],
                  ins, folder=("--out", out_dir))  # type: ignore[arg-type]
    cmd = " ".join(["fsnn", "report", *sys.argv[2:]]) if len(sys.argv) > 1 else None
    out = build_report(args.recipe, out_dir=args.out, formats=formats, progress=say, command=cmd,
                       sweep=args.sweep)
    st = out.study
    payload = out.to_dict()

    def human() -> str:
        lines = [f"{st.recipe.title}: verdict {st.verdict} "
                 f"({count_line(st.verdict_rows)})"]
        for r in st.verdict_rows:
            # every identification check (it says where friction matters), the others when failed
            if getattr(r, "skipped", False):
                lines.append(f"  skip {r.name}: {r.detail}")
            elif not r.passed:
                lines.append(f"  FAIL {r.name}: {r.value:.4g} {r.unit} (must be {r.relation} "
                             f"{r.limit:.4g}): {r.detail}")
            elif r.section == "identification":
                lines.append(f"  pass {r.name}: {r.value:.4g} {r.unit} ({r.relation} {r.limit:.4g})")
        if out.html:
            lines.append(f"HTML: {out.html}")
        if out.pdf:
            lines.append(f"PDF:  {out.pdf}")
        lines.append(f"built in {out.seconds['total']:.1f} s")
        return "\n".join(lines)

    emit(args, payload, human)
    if not st.passed:
        sys.stderr.write("fsnn report: check failed: " + ", ".join(
            r.name for r in st.verdict_rows if not r.passed) + "\n")
        return 3
    return 0


def _robot_recipe(path: str) -> dict | None:
    """The parsed recipe when it is a robot recipe (a ``[robot]`` table), else None."""
    import tomllib
    from pathlib import Path

    from .._parse import loads_toml
    from ..report.robotreport import is_robot_recipe

    try:
        doc = loads_toml(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None  # the study recipe's loader reports it
    return doc if is_robot_recipe(doc) else None


def _robot_report(args: argparse.Namespace, doc: dict, formats: list[str], say) -> int:  # noqa: ANN001
    from ..report.robotreport import build_robot_report, robot_report_files
    from ..report.verdict import count_line
    from ._common import emit
    from ._guard import guard_outputs

    if args.out is not None and not str(args.out).strip():
        from ..errors import OutputError

        raise OutputError("--out: an empty folder name")
    outputs, inputs = robot_report_files(args.recipe, doc, out_dir=args.out)
    guard_outputs(outputs, inputs, folder=("--out", outputs[0][1].parent))
    out = build_robot_report(args.recipe, doc, out_dir=args.out, formats=formats, progress=say)
    payload = out.to_dict()

    def human() -> str:
        lines = [f"{out.name}: verdict {out.verdict} ({count_line(out.rows)})"]
        for r in out.rows:
            if not r.passed:
                lines.append(f"  FAIL {r.joint} {r.name}: {r.value:.4g} {r.unit} (must be {r.relation} {r.limit:.4g})")
        for k in ("html", "pdf"):
            if payload[k]:
                lines.append(f"{k.upper()}: {payload[k]}")
        return "\n".join(lines)

    emit(args, payload, human)
    if not out.passed:
        sys.stderr.write("fsnn report: check failed: " + ", ".join(
            f"{r.joint} {r.name}" for r in out.rows if not r.passed) + "\n")
        return 3
    return 0
