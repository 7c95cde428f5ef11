"""The rule for rows with too few fields, shared by every CSV reader of the toolbox.

A logger stopped mid-write leaves its **last** row cut short (a real UR10e log ends in a row
of 20 of its 31 fields).  That row is dropped and the rest of the file is read, with one
:class:`TruncatedRowWarning` naming the file and the line.  A short row anywhere else is
damage inside the data, not an interrupted write: it is a
:class:`~fsnn_toolbox.errors.DatasetError` naming the line.

:func:`complete_rows` applies the rule to the field counts of a file's data rows (however
they were read: the header-led :func:`~fsnn_toolbox.data.load_log` and the headerless robot
logs call it alike); :func:`field_counts` counts the fields of a file's lines.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence

import numpy as np

from ..errors import DatasetError, FSNNWarning

__all__ = ["TruncatedRowWarning", "complete_rows", "field_counts"]


class TruncatedRowWarning(FSNNWarning):
    """The last row of a log had fewer fields than the others and was not read."""


def _plural(n: int) -> str:
    return f"{n} field{'s' if n != 1 else ''}"


def complete_rows(
    counts: Sequence[int] | np.ndarray,
    expected: int,
    *,
    label: str,
    first_line: int = 2,
) -> int:
    """Number of leading data rows to read, by the short-row rule.

    Parameters
    ----------
    counts : sequence of int
        Field count of every data row, in file order (blank lines at the end of the file
        already removed).
    expected : int
        Fields a complete row has (the header's count, or the log format's).
    label : str
        The file, for messages.
    first_line : int
        File line number of data row 0 (2 below a header line, 1 in a headerless file).

    Returns
    -------
    int
        ``len(counts)`` when every row is complete; ``len(counts) - 1`` when only the last
        row is short (a :class:`TruncatedRowWarning` names it).

    Raises
    ------
    DatasetError
        A short (or empty) row that is not the last, naming its line; or a file whose only
        data row is short.

    Examples
    --------
    >>> complete_rows([3, 3, 3], 3, label="log.csv")
    3
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as w:
    ...     warnings.simplefilter("always")
    ...     complete_rows([3, 3, 2], 3, label="log.csv")
    2
    >>> str(w[0].message)
    'log.csv: line 4 has 2 fields, expected 3: the last row is cut short and was not read (2 rows read)'
    """
    c = np.asarray(counts, dtype=np.int64).ravel()
    n = int(c.size)
    short = np.flatnonzero(c < expected)
    if short.size == 0:
        return n
    i = int(short[0])
    line = i + first_line
    got = int(c[i])
    if i < n - 1:
        what = "is empty" if got == 0 else f"has {_plural(got)}"
        raise DatasetError(f"{label}: line {line} {what}, expected {expected} fields "
                           "(only the last row of a log may be cut short)")
    if n == 1:
        raise DatasetError(f"{label}: line {line} has {_plural(got)}, expected {expected}, "
                           "and it is the only data row")
    warnings.warn(
        f"{label}: line {line} has {_plural(got)}, expected {expected}: the last row is cut "
        f"short and was not read ({n - 1} rows read)",
        TruncatedRowWarning,
        stacklevel=2,
    )
    return n - 1


def field_counts(path: str | os.PathLike[str], *, skip: int = 0) -> np.ndarray:
    """Comma-separated field count of every line of a text file (numpy, no Python loop).

    Fields are counted as commas + 1 (no quoting: the robot logs and the numeric CSV logs
    hold no quotes); a blank line counts 0.  Blank lines at the end of the file are left
    out, so the result feeds :func:`complete_rows` as is.

    Parameters
    ----------
    path : path-like
        The file.
    skip : int
        Leading lines to leave out (1 for a header line).

    Returns
    -------
    numpy.ndarray of int64
        One count per remaining line.
    """
    data = np.fromfile(os.fspath(path), dtype=np.uint8)
    if data.size >= 3 and bytes(data[:3]) == b"\xef\xbb\xbf":
        data = data[3:]
    ends = np.flatnonzero(data == 10)
    if ends.size == 0 or ends[-1] != data.size - 1:
        ends = np.r_[ends, data.size]
    starts = np.r_[0, ends[:-1] + 1]
    commas = np.flatnonzero(data == 44)
    counts = np.searchsorted(commas, ends) - np.searchsorted(commas, starts) + 1
    # a line of only spaces, tabs or CR (or nothing) is blank
    blank_chars = np.isin(data, np.frombuffer(b" \t\r\n", dtype=np.uint8))
    nonblank = np.r_[0, np.cumsum(~blank_chars)]
    blank = (nonblank[ends] - nonblank[starts]) == 0
    counts[blank] = 0
    keep = np.flatnonzero(~blank)
    last = int(keep[-1]) + 1 if keep.size else 0
    return np.asarray(counts[skip:last], dtype=np.int64)
