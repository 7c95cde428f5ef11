"""Shared plumbing of the CLI: error mapping, JSON output, warnings on stderr."""

from __future__ import annotations

import argparse
import contextlib
import errno
import math
import re
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .._json import dumps, to_jsonable

__all__ = ["scenario_arg", "check_scenario_exists", "run_command", "emit", "to_jsonable", "progress", "compile_notice", "input_path", "one_line", "int_in",
           "finite_float", "scenario_files", "phase"]


def emit(args: argparse.Namespace, payload: dict[str, Any], human: str | Callable[[], str]) -> None:
    """Print ``payload`` as one JSON object when ``--json`` was given, else ``human`` text."""
    if getattr(args, "json", False):
        sys.stdout.write(dumps(payload) + "\n")
    else:
        text = human() if callable(human) else human
        if text:
            sys.stdout.write(text.rstrip("\n") + "\n")
    sys.stdout.flush()


def int_in(flag: str, lo: int, hi: int) -> Callable[[str], int]:
    """argparse type: an int in ``[lo, hi]`` (a usage error naming ``flag`` otherwise)."""

    def parse(value: str) -> int:
        try:
            n = int(value.strip(), 10)
        except ValueError:
            n = None
        if n is None or not lo <= n <= hi:
            raise argparse.ArgumentTypeError(f"{flag} must be an int in [{lo}, {hi}], got {value!r}")
        return n

    parse.__name__ = "int"
    return parse


def finite_float(value: str) -> float:
    """argparse type: a finite number (nan, inf and overflowing literals are usage errors)."""
    try:
        x = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {value!r}")
    return x


def input_path(value: str) -> Path:
    """argparse type for an input file that must exist (exit 2 naming it otherwise)."""
    p = Path(value)
    if not p.exists():
        raise argparse.ArgumentTypeError(f"{value}: no such file")
    if p.is_dir():
        raise argparse.ArgumentTypeError(f"{value}: is a folder, expected a file")
    from .._inputs import regular_input
    from ..errors import FSNNInputError

    try:
        # a FIFO, /dev/stdin or <(process substitution) is read once, here, or refused
        return regular_input(p)
    except FSNNInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def scenario_arg(value: str) -> str:
    """argparse type of a SCENARIO argument: a TOML file (read once here) or a shipped name."""
    p = Path(value)
    if p.suffix == ".toml" and not p.exists():
        raise argparse.ArgumentTypeError(f"{value}: no such file")
    if p.is_dir():
        raise argparse.ArgumentTypeError(f"{value}: is a folder, expected a scenario TOML file")
    if p.exists():
        return str(input_path(value))  # a stream is read once here
    return value


def check_scenario_exists(name: str) -> None:
    """Refuse (exit 2) a SCENARIO that is neither a file nor the name of a shipped scenario."""
    from ..errors import ConfigError
    from ..sim import builtin_scenarios

    if not Path(name).exists() and name not in builtin_scenarios():
        raise ConfigError(f"{name}: no such scenario file or shipped scenario "
                          f"(shipped: {list(builtin_scenarios())})")


def scenario_files(sc: Any) -> list[tuple[str, str]]:
    """The files a loaded scenario reads, labelled by their key (for the output guard).

    Parameters
    ----------
    sc : Scenario
        The scenario.

    Returns
    -------
    list of (label, path)
        ``plant.model``, ``reference.file``, ``disturbance.file``, ``replay.file``,
        ``controller.initial_model`` as present.
    """
    out: list[tuple[str, str]] = []
    info = getattr(sc.plant, "model_info", None)
    if info and info.get("file"):
        out.append(("plant.model", str(info["file"])))
    for where in ("reference", "disturbance"):
        sig = getattr(sc, where)
        if sig.kind == "log":
            out.append((f"{where}.file", str(sig.params["file"])))
    if sc.replay is not None:
        out.append(("replay.file", str(sc.replay.file)))
    im = getattr(sc.controller, "initial_model", None)
    if im:
        out.append(("controller.initial_model", str(im)))
    return out


def phase(message: str) -> None:
    """A progress line for a command without a progress bar, asked for by ``FSNN_PROGRESS=1``
    (a phase starts: "refining by simulation error..."); nothing otherwise or with --quiet."""
    import os

    if os.environ.get("FSNN_PROGRESS") == "1":
        from .._progress import say

        say(message)


#: warnings of the running command, printed when it succeeds (an error line replaces them)
_PENDING: list[str] = []


def _showwarning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
    text = f"fsnn: warning: {one_line(message)}"
    if text not in _PENDING:
        _PENDING.append(text)


def _flush_warnings() -> None:
    for text in _PENDING:
        sys.stderr.write(text + "\n")
    _PENDING.clear()


def progress(total: float, label: str = "", unit: str = "") -> Callable[[float], None]:
    """A stderr progress reporter (see :mod:`fsnn_toolbox._progress`); returns ``update(done)``."""
    from .._progress import progress as _progress

    return _progress(total, label, unit)


def compile_notice(*stages: str) -> None:
    """Say ``compiling kernels, first run only`` when numba will compile the kernels of the
    given stages (``"model"``, ``"sim"``, ``"sweep"``)."""
    import importlib

    from .._progress import compile_notice as _notice

    mods = dict.fromkeys(_ENTRY_KERNELS[st][0] for st in stages)
    _notice([importlib.import_module(m) for m in mods], [k for st in stages for k in _ENTRY_KERNELS[st][1]])


#: the kernel module and the kernels each stage's work calls from Python (their helpers are
#: compiled into them); the sweep runs on the sim stage's batch kernel
_ENTRY_KERNELS = {"model": ("fsnn_toolbox.model._kernels", ("phi_matrix", "phi_rows")),
                  "sim": ("fsnn_toolbox.sim._kernels", ("_loop_core",)),
                  "sweep": ("fsnn_toolbox.sim._kernels", ("closed_loop_batch",))}


def one_line(message: object) -> str:
    """``message`` as one printable line: control characters (from user files) escaped."""
    from .._inputs import original_names

    text = original_names(str(message))
    text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    # a value from a file can be huge (a 200,000-character cell): keep its ends
    return re.sub(r"\S{241,}", lambda m: f"{m.group()[:120]}...({len(m.group()) - 200} more)...{m.group()[-80:]}", text)


_USER_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.ENAMETOOLONG, errno.EFBIG,
                          errno.ELOOP, errno.ENXIO, errno.ENODEV, errno.EACCES, errno.EPERM})


class _Terminated(BaseException):
    """SIGTERM or SIGHUP: unwinds like Ctrl-C, so an atomic write removes its temp file."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _catch_termination() -> dict[int, Any]:
    """Turn SIGTERM/SIGHUP into :class:`_Terminated` while a command runs; returns the
    handlers replaced (restored by :func:`_restore_signals` when the command ends)."""
    import signal
    import threading

    old: dict[int, Any] = {}
    if threading.current_thread() is not threading.main_thread():
        return old

    def handler(signum: int, frame: object) -> None:
        raise _Terminated(signum)

    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) in (signal.SIG_DFL, None):
            old[sig] = signal.signal(sig, handler)
    return old


def _restore_signals(old: dict[int, Any]) -> None:
    import signal

    for sig, h in old.items():
        signal.signal(sig, h if h is not None else signal.SIG_DFL)


def run_command(args: argparse.Namespace) -> int:
    """Run a parsed subcommand, mapping the toolbox's errors to exit statuses."""
    from .._progress import set_quiet
    from ..errors import (
        DesignCheckFailed,
        DivergenceError,
        FSNNInputError,
        MissingExtraError,
        SimulationError,
    )

    warnings.showwarning = _showwarning
    _PENDING.clear()
    old_handlers = _catch_termination()
    set_quiet(bool(getattr(args, "quiet", False)))
    prog = f"fsnn {args.command}"
    try:
        # warnings wait for the outcome: printed after a success, dropped before an error
        # (whose one line is all the user gets; a numpy overflow that led to it, say)
        code = int(args._run(args) or 0)
        _flush_warnings()
        return code
    except (FSNNInputError, MissingExtraError, DivergenceError, SimulationError) as exc:
        # a diverging delta rule or a blown-up simulation follows from the options given
        sys.stderr.write(f"{prog}: error: {one_line(exc)}\n")
        return 2
    except DesignCheckFailed as exc:
        _flush_warnings()  # a check that ran and failed: its warnings are part of the result
        sys.stderr.write(f"{prog}: check failed: {one_line(exc)}\n")
        return 3
    except (FileNotFoundError, IsADirectoryError, PermissionError, NotADirectoryError) as exc:
        sys.stderr.write(f"{prog}: error: {one_line(exc.filename or '')}: {one_line(exc.strerror or exc)}\n")
        return 2
    except BrokenPipeError:
        # the reader of stdout went away (fsnn ... | head): stop quietly, as cat does
        import os

        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:
        if exc.errno not in _USER_ERRNOS:
            raise
        # the user's file system said no (full, read-only, too long a name...)
        sys.stderr.write(f"{prog}: error: {one_line(exc.filename or '')}: {one_line(exc.strerror or exc)}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{prog}: interrupted\n")
        return 130
    except _Terminated as exc:
        # the temporary files of an interrupted write were removed on the way out
        sys.stderr.write(f"{prog}: terminated by signal {exc.signum}\n")
        return 128 + exc.signum
    finally:
        _PENDING.clear()
        _restore_signals(old_handlers)
