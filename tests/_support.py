"""Optional tools and extras: skip with the install hint, or fail in the full CI run.

``.ci/run`` sets ``FSNN_REQUIRE_ALL=1`` for its full run, where every optional tool is
installed: there a missing one is a failure, so a green CI cannot hide a skipped test. The
README's plain test command (``pip install -e '.[test]' && python -m pytest``) runs without
it, and a test whose tool or extra is absent skips, naming what to install.
"""

from __future__ import annotations

import importlib.util
import os

import pytest

REQUIRE_ALL = os.environ.get("FSNN_REQUIRE_ALL") == "1"


def require(ok: bool, what: str, install: str) -> None:
    """Skip (or, with ``FSNN_REQUIRE_ALL=1``, fail) unless ``ok``; ``install`` says how to get it."""
    if ok:
        return
    msg = f"{what} is not installed ({install})"
    if REQUIRE_ALL:
        pytest.fail(f"{msg}; FSNN_REQUIRE_ALL=1 (the full CI run) requires it")
    pytest.skip(msg)


def have_module(name: str) -> bool:
    """Whether ``name`` can be imported, without importing it."""
    return importlib.util.find_spec(name) is not None


def require_module(name: str, extra: str) -> None:
    """Skip or fail unless module ``name`` (from the ``extra`` extra) is importable."""
    require(have_module(name), name, f"pip install 'fsnn_toolbox[{extra}]'")


def toml_text(d: dict) -> str:
    """A scenario dict of tables of scalars and lists as TOML text (JSON literals)."""
    import json

    lines = []
    for table, vals in d.items():
        lines.append(f"[{table}]")
        for k, v in vals.items():
            lines.append(f"{k} = {json.dumps(v)}")
    return "\n".join(lines) + "\n"


def fsnn(*args: str, cwd: str | os.PathLike[str] | None = None):  # noqa: ANN201
    """Run ``fsnn args`` in this process (``fsnn_toolbox.cli.main``), stdout and stderr
    captured: what ``subprocess.run([... "fsnn", *args], capture_output=True, text=True)``
    returns, without a new interpreter importing numba and scikit-learn (seconds per call).

    For tests of what a command does; a test of the ``fsnn`` program itself (its start-up,
    its imports, signals, pipes) starts the real one in a subprocess.
    """
    import contextlib
    import io
    import subprocess
    import warnings

    from fsnn_toolbox.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.ExitStack() as stack:
        # the CLI sets its own showwarning; and as in a new interpreter, warnings are shown
        # (not pytest's filters, which make the toolbox's warnings errors)
        stack.enter_context(warnings.catch_warnings())
        warnings.resetwarnings()
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
            warnings.simplefilter("ignore", category)
        if cwd is not None:
            stack.enter_context(contextlib.chdir(cwd))
        stack.enter_context(contextlib.redirect_stdout(out))
        stack.enter_context(contextlib.redirect_stderr(err))
        code = main([str(a) for a in args])
    return subprocess.CompletedProcess(["fsnn", *map(str, args)], code, out.getvalue(), err.getvalue())
