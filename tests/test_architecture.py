"""The stage order, read from the imports themselves (ast): no stage imports a later one, no
stage imports another stage's private module or name, and no module-level import cycle.

Stage order (``../shared/DESIGN.md``): data -> model -> sim -> ident (and robot, beside it:
each sees data, model and sim, not the other) -> design, then
export and sweep (each sees the stages before design and design itself, not each other),
then report, then cli.  The top-level modules (``errors``, ``_files``, ``_repr``,
``_lawtable``, ...) are shared helpers every stage may import; ``fsnn_toolbox/__init__.py``
is the public facade and sees everything.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "fsnn_toolbox"
RANK = {"data": 1, "model": 2, "sim": 3, "ident": 4, "robot": 4, "design": 5, "export": 6, "sweep": 6,
        "report": 7, "cli": 8}

#: violations accepted for now, each ``(kind, file, target)``; every entry must still occur,
#: so the list can only shrink (empty since kern16's public kernel facade, issue 16 part 1)
KNOWN: set[tuple[str, str, str]] = set()


def _module_name(path: Path, root: Path) -> list[str]:
    parts = [root.name, *path.relative_to(root).with_suffix("").parts]
    return parts[:-1] if parts[-1] == "__init__" else parts


def _is_module(parts: list[str], root: Path) -> bool:
    rel = root.joinpath(*parts[1:])
    return rel.with_suffix(".py").is_file() or (rel / "__init__.py").is_file()


def _type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imports(path: Path, root: Path) -> list[tuple[list[str], list[str], bool]]:
    """``(target module parts, imported names, at module level)`` of each import of the
    package ``root.name`` in ``path``."""
    me = _module_name(path, root)
    pkg = me if path.name == "__init__.py" else me[:-1]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    top: set[int] = set()

    def mark(body: list[ast.stmt]) -> None:
        for st in body:
            if isinstance(st, (ast.Import, ast.ImportFrom)):
                top.add(id(st))
            elif isinstance(st, ast.If) and not _type_checking(st):
                mark(st.body)
                mark(st.orelse)
            elif isinstance(st, ast.Try):
                mark(st.body)
                for h in st.handlers:
                    mark(h.body)
                mark(st.orelse)
                mark(st.finalbody)

    mark(tree.body)
    out: list[tuple[list[str], list[str], bool]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - node.level + 1]
                target = base + (node.module.split(".") if node.module else [])
            else:
                target = (node.module or "").split(".")
            if target[0] != root.name:
                continue
            names = [a.name for a in node.names]
            subs = [n for n in names if _is_module(target + [n], root)]
            for n in subs:
                out.append((target + [n], [], id(node) in top))
            rest = [n for n in names if n not in subs]
            if rest or not subs:
                out.append((target, rest, id(node) in top))
        elif isinstance(node, ast.Import):
            for a in node.names:
                target = a.name.split(".")
                if target[0] == root.name:
                    out.append((target, [], id(node) in top))
    return out


def _stage(parts: list[str]) -> str | None:
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in RANK) else None


def violations(root: Path) -> set[tuple[str, str, str]]:
    """``(kind, file, target)`` for every upward, sideways or private cross-stage import and
    every module-level import cycle (kind ``"cycle"``, target the cycle's modules)."""
    found: set[tuple[str, str, str]] = set()
    graph: dict[str, set[str]] = {}
    for path in sorted(root.rglob("*.py")):
        me = _module_name(path, root)
        rel = str(path.relative_to(root))
        src = _stage(me)
        node = ".".join(me)
        graph.setdefault(node, set())
        for target, names, at_top in imports(path, root):
            dst = _stage(target)
            tname = ".".join(target)
            if at_top and tname != node:
                graph[node].add(tname)
            if src is None or dst is None or dst == src:
                continue
            if RANK[dst] >= RANK[src]:
                found.add(("upward", rel, tname))
            if any(p.startswith("_") for p in target[2:]) or any(n.startswith("_") for n in names):
                found.add(("private", rel, tname))
    for cycle in _cycles(graph):
        found.add(("cycle", cycle[0], " -> ".join(cycle)))
    return found


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


@pytest.mark.slow
def test_the_toolbox_keeps_the_stage_order():
    found = violations(ROOT)
    assert found - KNOWN == set(), sorted(found - KNOWN)
    # an entry that no longer occurs is removed from KNOWN, so the list only shrinks
    assert KNOWN - found == set(), sorted(KNOWN - found)


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for stage in RANK:
        (root / stage).mkdir(parents=True, exist_ok=True)
        (root / stage / "__init__.py").write_text("")
    (root / "__init__.py").write_text("")
    (root / "errors.py").write_text("")
    for name, text in files.items():
        (root / name).write_text(text)
    return root


def test_a_clean_tree_passes(tmp_path):
    root = _tree(tmp_path, {"model/basis.py": "from ..data import loader\nfrom .. import errors\n",
                            "data/loader.py": "import math\n",
                            "design/check.py": "from ..sim.laws import law_kind\n",
                            "sim/laws.py": "from ..model.basis import x\n",
                            "cli/run.py": "def f():\n    from ..report import build\n",
                            "report/build.py": "from ..sweep import summary\n",
                            "sweep/summary.py": "from ..design.check import y\n"})
    assert violations(root) == set()


@pytest.mark.parametrize("files,kind", [
    ({"sim/paper.py": "def write():\n    from ..cli._common import to_jsonable\n"}, "upward"),
    ({"sim/paper.py": "def write():\n    from ..cli._common import to_jsonable\n"}, "private"),
    ({"model/fit.py": "from ..sim import plant\n", "sim/plant.py": ""}, "upward"),
    ({"export/c.py": "from ..sweep import runner\n", "sweep/runner.py": ""}, "upward"),
    ({"design/eps.py": "def g():\n    from ..model._kernels import phi_row\n",
      "model/_kernels.py": ""}, "private"),
    ({"sweep/run.py": "from ..sim import _kernels as SK\n", "sim/_kernels.py": ""}, "private"),
    ({"design/a.py": "from ..sim.laws import _registry\n", "sim/laws.py": ""}, "private"),
    ({"model/x.py": "from .y import q\n", "model/y.py": "from . import x\n"}, "cycle"),
])
def test_a_planted_bad_import_is_found(tmp_path, files, kind):
    found = violations(_tree(tmp_path, files))
    assert kind in {k for k, _, _ in found}, found


def test_a_lazy_or_type_checking_import_is_no_cycle(tmp_path):
    root = _tree(tmp_path, {
        "model/x.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .y import q\n",
        "model/y.py": "from . import x\ndef f():\n    from .x import z\n"})
    assert violations(root) == set()
