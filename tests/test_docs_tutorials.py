"""The tutorials are valid gallery scripts (they are executed by the docs build itself)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TUTORIALS = sorted((Path(__file__).resolve().parents[1] / "docs" / "tutorials").glob("tutorial_*.py"))


def test_there_are_nine_tutorials() -> None:
    assert [p.name[:11] for p in TUTORIALS] == [f"tutorial_0{i}" for i in range(1, 10)]


@pytest.mark.parametrize("path", TUTORIALS, ids=lambda p: p.name)
def test_tutorial_is_a_gallery_script(path: Path) -> None:
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source, filename=str(path))  # a syntax error fails here, not in the build
    doc = ast.get_docstring(tree)
    assert doc, f"{path.name}: sphinx-gallery needs a module docstring with a title"
    title, underline = doc.splitlines()[:2]
    assert underline and set(underline) == {"="} and len(underline) >= len(title)
    assert "# %%" in source, f"{path.name}: no percent-format cells"
    # every tutorial finds the repository root (and the shipped data) by its datasets/ folder
    assert "datasets" in source
