"""Inputs that are streams (a FIFO, ``/dev/stdin``, process substitution): read once or refused.

The loaders read a file more than once (a validation pass, then the parser), which a pipe
cannot give.  :func:`regular_input` copies a stream once into a private temporary file and
returns that file's path; the copy is refused at once when the stream sends nothing within
a timeout, sends a NUL byte or bytes that are not UTF-8 (every input of the toolbox is
text), or grows past a size limit.  Messages about the copy name the original path
(:func:`original_names`).
"""

from __future__ import annotations

import atexit
import codecs
import contextlib
import math
import os
import select
import shutil
import stat
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = ["regular_input", "original_names", "quiet_native_stderr", "STREAM_TIMEOUT_S", "STREAM_MAX_BYTES",
           "CONFIG_MAX_BYTES"]

#: largest scenario, recipe, sweep or model file read (they are read whole)
CONFIG_MAX_BYTES = 256 << 20

#: seconds a stream may stay silent (before its first byte and between two reads)
STREAM_TIMEOUT_S = 10.0
#: largest stream copied (bytes); override with FSNN_MAX_STREAM_BYTES
STREAM_MAX_BYTES = 1 << 30

_ALIASES: dict[str, str] = {}
_SPOOL: list[str] = []


def _limit(env: str, default: float) -> float:
    """The limit the environment variable ``env`` sets (a finite number >= 0), else ``default``.

    Raises
    ------
    ParameterError
        ``env`` is set to something else (one line naming the variable: exit status 2).
    """
    raw = os.environ.get(env)
    if raw is None or not raw.strip():
        return float(default)
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        from .errors import ParameterError

        raise ParameterError(f"environment variable {env}={raw!r}: expected a finite number >= 0")
    return value


def _spool_dir() -> str:
    if not _SPOOL:
        d = tempfile.mkdtemp(prefix="fsnn_stream_")
        _SPOOL.append(d)
        atexit.register(shutil.rmtree, d, True)
    return _SPOOL[0]


def original_names(message: str) -> str:
    """``message`` with the paths of stream copies replaced by the paths the user gave.

    Parameters
    ----------
    message : str
        An error message that may name a copy.

    Returns
    -------
    str
    """
    for copy, orig in _ALIASES.items():
        message = message.replace(copy, orig)
    return message


def regular_input(path: str | os.PathLike[str], *, max_bytes: int | None = None) -> Path:
    """A path that can be read several times: ``path`` itself, or a copy of a stream.

    Parameters
    ----------
    path : path-like
        An input file; may be a FIFO, a pipe (``/dev/stdin``, ``/dev/fd/63``) or a terminal.
    max_bytes : int, optional
        Refuse a regular file larger than this (configuration and model files, which are
        read whole into memory).

    Returns
    -------
    Path
        ``path`` when it is a regular file (or missing: the loader reports that), else the
        path of a private copy of the stream's bytes.

    Raises
    ------
    FSNNInputError
        A terminal, a socket or block device, or a stream that is silent for
        :data:`STREAM_TIMEOUT_S`, binary, not UTF-8 or over :data:`STREAM_MAX_BYTES`.
    """
    from .errors import FSNNInputError

    p = Path(path)
    label = os.fspath(path)
    try:
        st = os.stat(p)
    except OSError:
        return p
    if stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode):
        if max_bytes is not None and stat.S_ISREG(st.st_mode) and st.st_size > max_bytes:
            raise FSNNInputError(f"{label}: is {st.st_size} bytes, more than the {max_bytes} a "
                                 "configuration or model file may have")
        if stat.S_ISREG(st.st_mode):
            try:  # a file that exists but cannot be read (/proc/self/mem, a bad sector)
                with open(p, "rb") as fh:
                    fh.read(1)
            except OSError as exc:
                raise FSNNInputError(f"{label}: cannot be read ({exc.strerror or exc})") from None
        return p
    if not (stat.S_ISFIFO(st.st_mode) or stat.S_ISCHR(st.st_mode)):
        raise FSNNInputError(f"{label}: is not a regular file or a pipe; expected a text file")
    timeout = _limit("FSNN_STREAM_TIMEOUT", STREAM_TIMEOUT_S)
    cap = int(_limit("FSNN_MAX_STREAM_BYTES", STREAM_MAX_BYTES))
    if max_bytes is not None:
        cap = min(cap, max_bytes)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise FSNNInputError(f"{label}: cannot be read ({exc.strerror})") from None
    if os.isatty(fd):
        os.close(fd)
        raise FSNNInputError(f"{label}: is a terminal; give a file or pipe the data in")
    copy = Path(tempfile.mkstemp(prefix="stream_", suffix="_" + p.name, dir=_spool_dir())[1])
    decoder = codecs.getincrementaldecoder("utf-8")()
    total = 0
    try:
        with open(copy, "wb") as out:
            poller = select.poll()
            poller.register(fd, select.POLLIN | select.POLLHUP)
            while True:
                t0 = time.monotonic()
                events = poller.poll(timeout * 1000)
                if not events:
                    raise FSNNInputError(
                        f"{label}: the stream sent nothing for {timeout:g} s (a FIFO with no "
                        "writer?); refusing to wait")
                try:
                    chunk = os.read(fd, 1 << 20)
                except BlockingIOError:
                    if time.monotonic() - t0 > timeout:  # pragma: no cover
                        raise FSNNInputError(f"{label}: the stream stalled") from None
                    continue
                if not chunk:
                    if events[0][1] & select.POLLHUP or total or stat.S_ISCHR(st.st_mode):
                        break
                    continue  # pragma: no cover
                nul = chunk.find(b"\0")
                if nul >= 0:
                    raise FSNNInputError(f"{label}: is binary (NUL byte at byte offset "
                                         f"{total + nul}), expected text")
                try:
                    decoder.decode(chunk)
                except UnicodeDecodeError:
                    raise FSNNInputError(f"{label}: is not UTF-8 text") from None
                total += len(chunk)
                if total > cap:
                    raise FSNNInputError(f"{label}: the stream is longer than {cap} bytes "
                                         "(FSNN_MAX_STREAM_BYTES); save it to a file")
                out.write(chunk)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(copy)
        raise
    finally:
        os.close(fd)
    _ALIASES[str(copy)] = label
    return copy


class _Captured:
    """What native code wrote on file descriptor 2 inside :func:`quiet_native_stderr`."""

    def __init__(self) -> None:
        self.data = b""

    def text(self) -> str:
        return self.data.decode("utf-8", errors="replace")


@contextlib.contextmanager
def quiet_native_stderr() -> Iterator[_Captured]:
    """Capture what C or C++ code writes straight to file descriptor 2 (a library's own
    error lines), so that a refusal stays one line; the bytes are kept for the message."""
    cap = _Captured()
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no fd 2 (an embedded interpreter): nothing to capture
        yield cap
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield cap
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            cap.data = tmp.read(1 << 16)
