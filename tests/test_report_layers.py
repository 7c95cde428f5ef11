"""The report layer's modules import one another without a circle and without private names
(issue 27 part 4): shared figure and render helpers live in ``report/base.py``."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPORT = Path(__file__).resolve().parents[1] / "fsnn_toolbox" / "report"


def _type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and (
        (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING")
        or (isinstance(node.test, ast.Attribute) and node.test.attr == "TYPE_CHECKING"))


def _imports(tree: ast.AST) -> list[ast.ImportFrom | ast.Import]:
    """Every import statement, at any depth (function-level ones too), but those under
    ``if TYPE_CHECKING:`` (never executed)."""
    out: list[ast.ImportFrom | ast.Import] = []

    def walk(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if _type_checking(child):
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                out.append(child)
            walk(child)

    walk(tree)
    return out


def import_graph(folder: Path, package: str = "fsnn_toolbox.report") -> tuple[dict[str, set[str]],
                                                                            list[tuple[str, str, str]]]:
    """``module -> modules of the same package it imports`` and the private names
    ``(importer, module, name)`` imported from a sibling."""
    mods = {p.stem for p in folder.glob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in mods}
    private: list[tuple[str, str, str]] = []
    for p in sorted(folder.glob("*.py")):
        me = p.stem
        for node in _imports(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                if node.level == 1:
                    target = (node.module or "").split(".")[0]
                elif node.level == 0 and (node.module or "").startswith(package + "."):
                    target = node.module[len(package) + 1:].split(".")[0]
                else:
                    continue
                if not target:  # from . import x
                    targets = [a.name for a in node.names if a.name in mods]
                    for t in targets:
                        graph[me].add(t)
                    continue
                if target in mods and target != me:
                    graph[me].add(target)
                    private += [(me, target, a.name) for a in node.names
                                if a.name.startswith("_") and not a.name.startswith("__")]
            else:
                for a in node.names:
                    if a.name.startswith(package + "."):
                        t = a.name[len(package) + 1:].split(".")[0]
                        if t in mods and t != me:
                            graph[me].add(t)
    return graph, private


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle (as a path that ends where it starts), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in state and (c := visit(n)) is not None:
                return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (c := visit(m)) is not None:
            return c
    return None


def test_the_report_modules_form_no_import_circle():
    graph, _ = import_graph(REPORT)
    assert {"base", "figures", "render", "study", "machine", "hunting"} <= set(graph)
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph) or [])
    # the shared helpers are a leaf: they import no section, figure or render module
    assert graph["base"] <= {"notes"}


def test_no_private_name_is_imported_from_another_report_module():
    _, private = import_graph(REPORT)
    assert private == [], private


def test_the_checks_find_a_circle_and_a_private_import(tmp_path: Path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("from .b import thing\n")
    (pkg / "b.py").write_text("def f():\n    from .c import _helper\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import x\n")
    graph, private = import_graph(pkg, "pkg")
    assert find_cycle(graph) is None  # a TYPE_CHECKING import is not an edge
    assert private == [("b", "c", "_helper")]
    (pkg / "c.py").write_text("def g():\n    from pkg.a import x\n")
    graph, _ = import_graph(pkg, "pkg")
    assert find_cycle(graph) == ["a", "b", "c", "a"]


@pytest.mark.parametrize("module", ["render", "figures", "base"])
def test_rendering_modules_do_not_simulate(module: str):
    """The simulations are the study's (render_html and make_figures only draw and render)."""
    tree = ast.parse((REPORT / f"{module}.py").read_text(encoding="utf-8"))
    for node in _imports(tree):
        mod = node.module if isinstance(node, ast.ImportFrom) else None
        names = [a.name for a in node.names]
        assert not (mod and mod.lstrip(".").split(".")[0] == "sim"), (module, mod, names)
        assert "simulate" not in names and "hunting_study" not in names and "machine_study" not in names


def test_base_helpers_format_decimate_and_render():
    import math as m

    import numpy as np

    from fsnn_toolbox.report.base import (
        Figure,
        decimate,
        figure_cells,
        fmt,
        fmt_text,
        plain,
        render_fragment,
        thin,
    )

    assert [fmt(x) for x in (None, True, np.int64(3), 7, -0.000123456, m.nan, m.inf, -m.inf, "ab")] == [
        "–", "yes", "3", "7", "−0.0001235", "–", "∞", "−∞", "ab"]
    assert fmt(2.0 / 3.0, 2) == "0.67" and fmt(object).startswith("<class")
    assert [fmt_text(x) for x in (None, False, -1.23456789, m.nan, 4)] == ["–", "no", "-1.235", "nan", "4"]
    assert plain("cost $x$") == r"cost \$x\$"
    # the envelope keeps every bucket's extremes and the ends, about n points
    x = np.arange(100_000, dtype=float)
    y = np.sin(x / 500.0)
    y[31_337] = 9.0
    xd, yd = decimate(x, y, n=600)
    assert xd.size <= 601 and xd[0] == 0 and xd[-1] == x[-1] and np.all(np.diff(xd) > 0)
    assert yd.max() == 9.0 and yd.min() == y.min()
    assert np.array_equal(decimate(x[:10], y[:10])[1], y[:10])  # short signals as they are
    assert decimate(x, n=300)[0].size <= 301  # the abscissa alone
    assert thin(10).tolist() == list(range(10)) and thin(10**6, 50).size == 50
    f = Figure("fig-a", "fit", "a <caption>", '<svg class="plot"><g id="fig-a-1"/></svg>')
    inline = figure_cells([f])["fig-a"]
    assert str(inline["svg"]).startswith("<svg") and inline["section"] == "fit"
    img = str(figure_cells([f], inline_svg=False)["fig-a"]["svg"])
    assert img.startswith('<img class="plot" alt="a &lt;caption&gt;" src="data:image/svg+xml;base64,')
    html = render_fragment("hunting.html.j2", intro="<b>", note="n", rows=[["a", "b", "c", "d", "e"]],
                           figure={"id": "fig-h", "svg": inline["svg"], "caption": "c"})
    assert "&lt;b&gt;" in html and '<figure id="fig-h"><svg' in html
