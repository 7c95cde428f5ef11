"""The numba cache policy (fsnn_toolbox._jitcache): a kernel whose compiled-in dependency
changed is not loaded stale from the on-disk cache.

numba alone keys a cache on the function's own file; the control package below shows it
loading a stale result after a dependency changed, and the guarded package that the guard
recompiles.  Both run in fresh processes (the on-disk cache is what is tested)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import fsnn_toolbox

pytest.importorskip("numba")

ROOT = str(Path(fsnn_toolbox.__file__).resolve().parent.parent)

_DEP = "import numba\n\nSCALE = {scale}\n\n\n@numba.njit(cache=True)\ndef f(x):\n    return SCALE * x\n"
_MAIN = textwrap.dedent("""\
    import numba

    from . import dep
    from .dep import f


    @numba.njit(cache=True)
    def g(x):
        return f(x) + 0.5
    {guard}
    """)


def _package(root: Path, name: str, guard: bool) -> None:
    d = root / name
    d.mkdir()
    (d / "__init__.py").write_text("")
    (d / "dep.py").write_text(_DEP.format(scale=1))
    line = ("\nfrom fsnn_toolbox._jitcache import guard_cache\n\nguard_cache(__name__, [dep])\n"
            if guard else "\n_ = dep\n")
    (d / "main.py").write_text(_MAIN.format(guard=line))


def _run(root: Path, name: str) -> str:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), ROOT]), NUMBA_DISABLE_JIT="0")
    env.pop("NUMBA_CACHE_DIR", None)
    code = f"from {name}.main import g; print(g(2.0), g.stats.cache_hits)"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return r.stdout.strip()


def _edit_dep(root: Path, name: str) -> None:
    p = root / name / "dep.py"
    st = p.stat()
    p.write_text(_DEP.format(scale=3))  # same size: only the content and mtime change
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))


@pytest.mark.parametrize("guard", [False, True])
@pytest.mark.slow
def test_a_changed_dependency_is_not_loaded_stale(tmp_path: Path, guard: bool) -> None:
    name = f"jitpkg_{'guarded' if guard else 'plain'}"
    _package(tmp_path, name, guard)
    assert _run(tmp_path, name).split()[0] == "2.5"  # compiled and cached
    first = _run(tmp_path, name).split()
    assert first[0] == "2.5" and first[1] != "Counter()"  # loaded from the cache
    _edit_dep(tmp_path, name)
    value = _run(tmp_path, name).split()[0]
    if guard:
        assert value == "6.5"  # recompiled with the new dependency
    else:
        # numba's own invalidation misses it (its documented limitation); should a numba
        # release fix this, this line says so and the guard could go
        assert value == "2.5"
    # and an unchanged dependency keeps the cache
    again = _run(tmp_path, name).split()
    assert again[0] == value and again[1] != "Counter()"


def test_kernel_modules_register_their_dependencies() -> None:
    from fsnn_toolbox import _jitcache
    from fsnn_toolbox.sim import _forward, _kernels  # noqa: F401  (registers them)

    deps = {Path(f).as_posix().split("fsnn_toolbox/")[-1] for f in _jitcache.dependencies("fsnn_toolbox.sim._forward")}
    assert {"model/_kernels.py", "sim/_kernels.py", "sim/layout.py"} <= deps
    deps = {Path(f).as_posix().split("fsnn_toolbox/")[-1] for f in _jitcache.dependencies("fsnn_toolbox.sim._kernels")}
    assert {"model/_kernels.py", "sim/layout.py"} <= deps


def test_every_cached_kernel_module_guards_its_cache():
    """A module with cached kernels that compile in other modules' code ends with guard_cache
    (the one cache policy); the batch-major kernel once lacked it."""
    import re
    from pathlib import Path

    import fsnn_toolbox

    root = Path(fsnn_toolbox.__file__).parent
    missing = []
    for f in sorted(root.rglob("*.py")):
        src = f.read_text()
        if f.name == "_jitcache.py" or not re.search(r"cache=True|\"cache\": True", src):
            continue
        imports_kernels = re.search(r"from \.+(\w+\.)?_?kernels import|from \. import _kernels|import layout", src)
        if imports_kernels and "guard_cache(__name__" not in src:
            missing.append(str(f.relative_to(root)))
    assert not missing, f"cached kernels without guard_cache: {missing}"
