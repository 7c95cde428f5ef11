"""Shared fixtures, and the two test tiers.

``python -m pytest`` (the README's test command) runs the **fast tier**: every test not
marked ``slow``.  ``python -m pytest -m slow`` runs the slow tier, ``--runslow`` (or any
``-m`` expression) both.  A test is marked ``slow`` when it measured over a few seconds
warm (``--durations=0``); every module keeps fast tests.  A slow test named on the command
line by its node id (``tests/test_x.py::test_y``) runs without the switch.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATASETS = ROOT / "datasets"

_SLOW_HINT = "slow tests deselected (the fast tier): `python -m pytest -m slow` runs them"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", default=False,
                     help="run the slow tier too (tests marked slow); -m slow runs it alone")


def _named(config: pytest.Config) -> set[str]:
    """Node ids given on the command line (``path::name``), as pytest spells them."""
    out = set()
    for arg in config.args:
        if "::" in arg:
            path, _, rest = arg.partition("::")
            try:
                rel = Path(path).resolve().relative_to(config.rootpath)
            except ValueError:
                continue
            out.add(f"{rel.as_posix()}::{rest}")
    return out


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow") or config.getoption("markexpr"):
        return
    named = _named(config)
    keep, slow = [], []
    for item in items:
        if item.get_closest_marker("slow") is None or any(
                item.nodeid == n or item.nodeid.startswith(n + "[") for n in named):
            keep.append(item)
        else:
            slow.append(item)
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = keep
        config.stash[_SLOW_KEY] = len(slow)


_SLOW_KEY = pytest.StashKey[int]()


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter, config: pytest.Config) -> None:
    n = config.stash.get(_SLOW_KEY, 0)
    if n:
        terminalreporter.write_line(f"{n} {_SLOW_HINT}")


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture
def datasets() -> Path:
    return DATASETS
