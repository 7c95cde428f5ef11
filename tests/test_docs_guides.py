"""The guide pages' Python code runs as shown (each page's blocks in one namespace)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

GUIDES = Path(__file__).resolve().parents[1] / "docs" / "guide"
PAGES = ["python_control.md", "sklearn.md"]


def code_blocks(path: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", path.read_text(encoding="utf-8"), flags=re.S | re.M)


@pytest.mark.parametrize("page", PAGES)
@pytest.mark.slow
def test_guide_code_runs(page, monkeypatch, tmp_path, capsys):
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    blocks = code_blocks(GUIDES / page)
    assert len(blocks) >= 3, page
    ns: dict = {"__name__": "__guide__"}
    for block in blocks:
        exec(compile(block, f"{page}", "exec"), ns)  # noqa: S102
    out = capsys.readouterr().out
    assert out.strip(), page
    import matplotlib.pyplot as plt

    plt.close("all")


def test_code_blocks_finds_the_blocks(tmp_path):
    p = tmp_path / "x.md"
    p.write_text("text\n```python\na = 1\n```\n```sh\nls\n```\n```python\nb = 2\n```\n")
    assert code_blocks(p) == ["a = 1\n", "b = 2\n"]
