"""File output shared by every stage: never half-written, never destroying what is there.

A regular file is written to a temporary file next to it and renamed over it (atomic); the
temporary file carries the writer's process id, so the next write to the same file removes
the ones left by a killed run.  A symlink is written through (its target is replaced, the
link stays).  A character device or a FIFO (``-o /dev/null``, ``-o /dev/stdout``, a named
pipe) is written to directly, never replaced by a regular file.  Anything else (a folder, a
socket, a block device) is refused.  Every failure of the file system (no space, read-only
folder, a path under a regular file) is an :class:`~fsnn_toolbox.errors.OutputError` naming
the path, and the old file is left as it was.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "write_text_atomic", "write_bytes_atomic", "check_output_path"]


def _umask() -> int:
    """The process umask, read without changing it where possible (os.umask is not thread-safe)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fail(path: str | os.PathLike[str], problem: str) -> Exception:
    from .errors import OutputError

    return OutputError(f"{os.fspath(path)}: {problem}")


def _os_fail(path: str | os.PathLike[str], exc: OSError) -> Exception:
    why = exc.strerror or str(exc)
    if exc.errno in (errno.ENOTDIR, errno.EEXIST) and exc.filename is not None:
        why = f"{exc.filename} is not a folder"
    return _fail(path, f"cannot write ({why}); the old file, if any, is unchanged")


def _is_ours(exc: BaseException) -> bool:
    from .errors import FSNNInputError

    return isinstance(exc, FSNNInputError)


def _existing_ancestor(p: Path) -> Path:
    q = p
    while not os.path.lexists(q) and q != q.parent:
        q = q.parent
    return q


def check_output_path(path: str | os.PathLike[str], *, folder: bool = False) -> None:
    """Refuse, before any work, an output that cannot be written.

    Parameters
    ----------
    path : path-like
        The output file (or, with ``folder=True``, the output folder).
    folder : bool
        ``path`` is a folder that will be created if missing.

    Raises
    ------
    OutputError
        The path (or one of its parents) is a regular file where a folder is needed, a
        folder where a file is needed, a socket or block device, or lies on a read-only
        file system or in a folder that is not writable.
    """
    p = Path(path)
    for part in p.parts:
        if len(os.fsencode(part)) > 255:
            raise _fail(p, f"cannot write (a name of {len(os.fsencode(part))} bytes; at most 255)")
    if os.path.lexists(p):
        try:
            st = os.stat(p)
        except OSError as exc:  # a dangling symlink: written through to its target
            if exc.errno != errno.ENOENT:
                raise _os_fail(p, exc) from None
            st = None
        if st is not None:
            if folder and not stat.S_ISDIR(st.st_mode):
                raise _fail(p, "is not a folder (expected the output folder)")
            if not folder:
                if stat.S_ISDIR(st.st_mode):
                    raise _fail(p, "is a folder, expected an output file")
                if not (stat.S_ISREG(st.st_mode) or stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode)):
                    raise _fail(p, "is not a regular file, a character device or a FIFO; refusing to write")
                if not stat.S_ISREG(st.st_mode):
                    return
    anc = _existing_ancestor(p.parent if not folder else p)
    if not os.path.isdir(anc):
        raise _fail(p, f"cannot write ({anc} is not a folder)")
    try:
        ro = bool(os.statvfs(anc).f_flag & os.ST_RDONLY)
    except OSError:  # pragma: no cover - statvfs unsupported
        ro = False
    if ro:
        raise _fail(p, f"cannot write ({anc} is on a read-only file system)")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise _fail(p, f"cannot write (folder {anc} is not writable)")
    # the permission bits do not tell everything (root, /proc, ACLs): try it
    try:
        fd, probe = tempfile.mkstemp(prefix=".fsnn_probe.", dir=anc)
    except OSError as exc:
        raise _fail(p, f"cannot write in {anc} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _temp_stem(dest: Path) -> str:
    """The temporary file's stem: the name itself, or a digest of a name too long to extend
    (a 255-byte name is valid; ``.<name>.<pid>.XXXXXXXX.tmp`` would not be)."""
    if len(os.fsencode(dest.name)) <= 200:
        return dest.name
    import hashlib

    return "fsnn-" + hashlib.sha256(os.fsencode(dest.name)).hexdigest()[:24]


def _remove_stale_temps(dest: Path) -> None:
    """Remove temporary files of ``dest`` left by writers that are no longer running."""
    stem = _temp_stem(dest)
    pattern = os.path.join(glob.escape(str(dest.parent)), f".{glob.escape(stem)}.*.tmp")
    for tmp in glob.glob(pattern):
        middle = os.path.basename(tmp)[len(stem) + 2:-4]
        pid_text = middle.split(".", 1)[0]
        if not pid_text.isdigit() or int(pid_text) == os.getpid() or _pid_alive(int(pid_text)):
            continue
        with contextlib.suppress(OSError):
            os.unlink(tmp)


@contextlib.contextmanager
def _write_through(dest: Path, st: os.stat_result, mode: str) -> Iterator[IO[Any]]:
    flags = os.O_WRONLY | getattr(os, "O_CLOEXEC", 0)
    if stat.S_ISFIFO(st.st_mode):
        flags |= os.O_NONBLOCK  # a FIFO without a reader fails at once instead of blocking
    try:
        fd = os.open(dest, flags)
    except OSError as exc:
        if exc.errno == errno.ENXIO:
            raise _fail(dest, "is a FIFO with no reader; start the reader first") from None
        raise _os_fail(dest, exc) from None
    if flags & os.O_NONBLOCK:
        os.set_blocking(fd, True)
    try:
        fh: IO[Any] = os.fdopen(fd, mode) if "b" in mode else os.fdopen(fd, mode, encoding="utf-8", newline="")
    except BaseException:
        os.close(fd)
        raise
    try:
        with fh:
            yield fh
    except OSError as exc:
        if _is_ours(exc) or exc.filename not in (None, str(dest)):
            raise
        raise _os_fail(dest, exc) from None


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO[Any]]:
    """Open ``path`` for writing so that a failed run never leaves a half-written output.

    A regular file (or a new one) is written to a temporary file next to it and moved over
    it on success; on any exception the temporary file is removed and ``path`` is left as it
    was.  A symlink is written through to its target.  A character device or a FIFO is
    written to directly (``/dev/null`` stays a device).

    Parameters
    ----------
    path : path-like
        Final destination.  Its folder is created if missing.
    mode : {"w", "wb"}
        Text or binary.

    Raises
    ------
    OutputError
        When the destination cannot be written (no space, read-only, under a regular file,
        a folder, a socket); ``path`` is unchanged.
    """
    dest = Path(path)
    try:
        st: os.stat_result | None = os.stat(dest)
    except FileNotFoundError:
        st = None
    except OSError as exc:  # ENOTDIR: a parent is a regular file
        raise _os_fail(dest, exc) from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
            with _write_through(dest, st, mode) as fh:
                yield fh
            return
        if stat.S_ISDIR(st.st_mode):
            raise _fail(dest, "is a folder, expected an output file")
        raise _fail(dest, "is not a regular file, a character device or a FIFO; refusing to write")
    if os.path.islink(dest):
        dest = Path(os.path.realpath(dest))  # write through: replace the target, keep the link
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _os_fail(dest, exc) from None
    _remove_stale_temps(dest)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{_temp_stem(dest)}.{os.getpid()}.", suffix=".tmp", dir=dest.parent)
    except OSError as exc:
        raise _os_fail(dest, exc) from None
    try:
        out: IO[Any]
        if "b" in mode:
            out = os.fdopen(fd, mode)
        else:
            out = os.fdopen(fd, mode, encoding="utf-8", newline="")
        with out as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates 0600 files: keep the old file's permissions, else those open() gives
        os.chmod(tmp, stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~_umask())
        os.replace(tmp, dest)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not _is_ours(exc) and exc.filename in (None, tmp, str(dest)):
            raise _os_fail(dest, exc) from None
        raise


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_write`).

    Parameters
    ----------
    path : path-like
        Destination.
    text : str
        The content.
    """
    with atomic_write(path, "w") as fh:
        fh.write(text)


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_write`).

    Parameters
    ----------
    path : path-like
        Destination.
    data : bytes
        The content.
    """
    with atomic_write(path, "wb") as fh:
        fh.write(data)
