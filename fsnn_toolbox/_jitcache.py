"""The one numba cache policy of the toolbox: a kernel module's cache is flushed when a
module compiled into it changed.

numba (``cache=True``) keys the on-disk cache of a function on its own source file (its
modification time and size) only.  Its documentation says so among the cache's
limitations ("cache invalidation fails to recognize changes in symbols defined in a
different file"; global variables are frozen at compile time), and the work to track
other files (numba PR #8396) is not merged.  The toolbox's kernels compile functions and
constants of other files into themselves (the model stage's ``phi_row`` into the closed
loop, the closed loop's step into the forward simulation, :mod:`fsnn_toolbox.sim.layout`'s
indices into all of them), so a change there would otherwise leave stale machine code
that numba loads without a word.

The policy: every module that defines cached kernels ends with
``guard_cache(__name__, [modules compiled into it])``.  :func:`guard_cache` keeps, beside
the module's numba index files, a SHA-256 of the dependencies' source (the closure over
the dependencies' own registered dependencies); when it differs, every cached kernel of the
module is flushed (numba's ``Cache.flush``: an empty index, so the next call compiles and
caches anew) and the new digest is written.  Content, not modification times, so a
checkout that touches files without changing them costs no recompilation.  It runs at
import, before any kernel of the module can have been loaded from the cache.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
from collections.abc import Iterable
from types import ModuleType

__all__ = ["guard_cache", "dependencies"]

#: module name -> the modules it registered as compiled into its kernels
_DEPS: dict[str, tuple[str, ...]] = {}


def _name(mod: ModuleType | str) -> str:
    return mod if isinstance(mod, str) else mod.__name__


def dependencies(module: ModuleType | str) -> list[str]:
    """Source files compiled into ``module``'s kernels: its registered dependencies and
    theirs, in a stable order (the module itself excluded; numba tracks it).

    Parameters
    ----------
    module : module or str
        A module that called :func:`guard_cache` (or one of its dependencies).

    Returns
    -------
    list of str
        Absolute paths.
    """
    seen: list[str] = []
    todo = list(_DEPS.get(_name(module), ()))
    while todo:
        name = todo.pop(0)
        if name in seen:
            continue
        seen.append(name)
        todo.extend(_DEPS.get(name, ()))
    files = []
    for name in sorted(seen):
        f = getattr(sys.modules.get(name), "__file__", None)
        if f:
            files.append(os.path.abspath(f))
    return files


def _digest(files: Iterable[str]) -> str | None:
    h = hashlib.sha256()
    try:
        for f in files:
            with open(f, "rb") as fh:
                data = fh.read()
            h.update(os.path.basename(f).encode())
            h.update(len(data).to_bytes(8, "little"))
            h.update(data)
    except OSError:
        return None
    return h.hexdigest()


def guard_cache(module: ModuleType | str, deps: Iterable[ModuleType | str]) -> bool:
    """Register the modules compiled into ``module``'s kernels and flush the module's numba
    cache when their source changed since it was built.

    Parameters
    ----------
    module : module or str
        The kernel module (pass ``__name__`` at the end of the module, after its kernels
        are defined).
    deps : iterable of module or str
        The modules whose functions or constants its kernels compile in (already imported).

    Returns
    -------
    bool
        True when a stale cache was flushed.
    """
    name = _name(module)
    _DEPS[name] = tuple(_name(d) for d in deps)
    mod = sys.modules.get(name)
    if mod is None:
        return False
    caches = []
    for obj in vars(mod).values():
        cache = getattr(obj, "_cache", None)
        py = getattr(obj, "py_func", None)
        if cache is None or py is None or getattr(py, "__module__", None) != name:
            continue  # not a cached dispatcher of this module (JIT off, or imported from elsewhere)
        path = getattr(cache, "_cache_path", None)
        if path is not None and hasattr(cache, "flush"):
            caches.append((str(path), cache))
    if not caches:
        return False
    stamp = _digest(dependencies(name))
    if stamp is None:
        return False
    stem = os.path.splitext(os.path.basename(str(mod.__file__)))[0]
    flushed = False
    for path in sorted({p for p, _ in caches}):
        marker = os.path.join(path, f"{stem}.deps-sha256")
        try:
            with open(marker, encoding="utf-8") as fh:
                if fh.read().strip() == stamp:
                    continue
        except OSError:
            pass
        with contextlib.suppress(OSError):
            for p, cache in caches:
                if p == path:
                    cache.flush()
                    flushed = True
            os.makedirs(path, exist_ok=True)
            tmp = f"{marker}.{os.getpid()}.tmp"
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(stamp + "\n")
            os.replace(tmp, marker)
    return flushed
