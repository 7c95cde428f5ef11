"""The ``fsnn`` command: thin subcommands over the public Python API.

Each subcommand lives in its own module ``fsnn_toolbox.cli.<name>`` that defines
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.  Those
modules import only the standard library at module level, so that ``fsnn --help``
starts fast; the toolbox's stages are imported inside ``run``.

Exit status: 0 success, 2 bad input or usage, 3 a design check ran and failed,
1 a bug (with a traceback).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

__all__ = ["main", "build_parser", "COMMANDS"]

#: subcommand name -> module name (under fsnn_toolbox.cli)
COMMANDS: dict[str, str] = {
    "fit": "fit",
    "predict": "predict",
    "compare": "compare",
    "lr": "lr",
    "simulate": "simulate",
    "paper": "paper",
    "check-gains": "check_gains",
    "report": "report",
    "sweep": "sweep",
    "export": "export",
    "hunting": "hunting",
    "completion": "completion",
    "schema": "schema",
    "robot": "robot",
}


def _available() -> dict[str, Any]:
    mods: dict[str, Any] = {}
    for name, mod in COMMANDS.items():
        try:
            mods[name] = importlib.import_module(f"{__name__}.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{mod}":
                raise
    return mods


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit 2), as every other bad input."""

    def error(self, message: str) -> NoReturn:
        from ._common import one_line

        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fsnn`` with every available subcommand."""
    from .._version import __version__

    parser = _Parser(
        prog="fsnn",
        description="Fourier Series Neural Network friction identification and "
        "PD + FSNN controller design checks.",
        epilog="Exit status: 0 ok, 2 bad input, 3 a design check failed, 1 a bug.",
    )
    parser.add_argument("--version", action="version", version=f"fsnn_toolbox {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, mod in _available().items():
        p = sub.add_parser(name, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP))
        mod.add_arguments(p)
        if "--quiet" not in p._option_string_actions:
            p.add_argument("--quiet", action="store_true", help="no progress on stderr")
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``fsnn`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status."""
    from ._common import run_command

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    if getattr(args, "_run", None) is None:
        parser.print_help(sys.stderr)
        return 2
    return run_command(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
