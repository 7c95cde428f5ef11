"""Checks every command runs before any work: an output never overwrites an input.

``fsnn fit good.csv ... -o good.csv`` or ``fsnn predict m.json log.csv -o m.json`` would
replace the data or the model by the result; outputs are compared with inputs by real
path and by inode (``os.path.samefile``: hard links and symlinks included) and refused
with exit status 2 before anything is read or computed.  Each output is also checked for
being writable at all (see :func:`fsnn_toolbox._files.check_output_path`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

__all__ = ["guard_outputs", "same_file"]


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether paths ``a`` and ``b`` name the same file (symlinks and hard links resolved).

    Parameters
    ----------
    a, b : path-like
        Two paths; either may be missing.

    Returns
    -------
    bool
    """
    try:
        if os.path.samefile(a, b):
            return True
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def guard_outputs(outputs: Iterable[tuple[str, str | os.PathLike[str]]],
                  inputs: Iterable[tuple[str, str | os.PathLike[str] | None]],
                  *, folder: tuple[str, str | os.PathLike[str]] | None = None) -> None:
    """Refuse outputs that are inputs of the same command, or that cannot be written.

    Parameters
    ----------
    outputs : iterable of (label, path)
        The files the command will write, labelled as the user named them (``-o``).
    inputs : iterable of (label, path or None)
        The files the command reads (None entries are skipped).
    folder : (label, path), optional
        The output folder (``--out DIR``), which must be a folder or creatable.

    Raises
    ------
    OutputError
        An output is the same file as an input or as another output of a different option,
        has an empty name, or cannot be written.
    """
    from .._files import check_output_path
    from ..errors import OutputError

    if folder is not None:
        if not os.fspath(folder[1]).strip():
            raise OutputError(f"{folder[0]}: an empty folder name")
        try:
            check_output_path(folder[1], folder=True)
        except OutputError as exc:
            raise OutputError(f"{folder[0]} {exc}") from None
    from .._inputs import original_names

    ins = []
    for label, p in inputs:
        if p is not None:
            ins.append((label, p))
            orig = original_names(os.fspath(p))
            if orig != os.fspath(p):  # a stream read into a copy: compare with the stream too
                ins.append((label, orig))
    outputs = list(outputs)
    for k, (olabel, out) in enumerate(outputs):
        if not os.fspath(out).strip():
            raise OutputError(f"{olabel}: an empty file name")
        for olabel2, out2 in outputs[:k]:
            if olabel2 != olabel and same_file(out, out2):
                raise OutputError(f"{olabel} {os.fspath(out)}: is also the {olabel2} output; "
                                  "give the two outputs different names")
    for olabel, out in outputs:
        for ilabel, inp in ins:
            if same_file(out, inp):
                raise OutputError(
                    f"{olabel} {os.fspath(out)}: is the input {ilabel} ({os.fspath(inp)}); "
                    "refusing to overwrite an input (choose another output)")
        try:
            check_output_path(Path(out))
        except OutputError as exc:
            raise OutputError(f"{olabel} {exc}") from None
