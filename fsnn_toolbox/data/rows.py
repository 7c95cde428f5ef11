"""The one rule for a delimited log whose rows do not all have the same number of fields.

A logger that is stopped (or loses power) while writing leaves its last line cut short.
The toolbox's decision (issue 26, shared with :mod:`fsnn_toolbox.data.loader`): **a short
last row is dropped with one warning that names the file and the line; a short row
anywhere else is an error that names the line.**  Only the last line can be cut by a
stopped logger; a short line in the middle means the file is not what its reader thinks.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

from ..errors import DatasetError, FSNNWarning

__all__ = ["TruncatedLogWarning", "usable_rows"]


class TruncatedLogWarning(FSNNWarning):
    """A log's last row was cut short and was dropped."""


def usable_rows(counts: Sequence[int], n_fields: int, label: str, *, first_line: int = 1,
                line_numbers: Sequence[int] | None = None) -> int:
    """How many rows of a log to read, given each row's field count.

    Parameters
    ----------
    counts : sequence of int
        Number of fields of each data row, in file order (blank lines already removed).
    n_fields : int
        Fields every row must have.
    label : str
        The file, as named in messages.
    first_line : int
        1-based line number of the first data row (2 after a header line).
    line_numbers : sequence of int, optional
        The line number of each row (when blank lines were skipped); overrides ``first_line``.

    Returns
    -------
    int
        The number of leading rows to read: ``len(counts)``, or one less when the last row
        was cut short (then a :class:`TruncatedLogWarning` names the file and the line).

    Raises
    ------
    DatasetError
        A row other than the last has fewer fields than ``n_fields`` (or any row has more),
        naming the line.
    """
    n = len(counts)

    def line(i: int) -> int:
        return int(line_numbers[i]) if line_numbers is not None else first_line + i

    for i, c in enumerate(counts):
        if c > n_fields:
            raise DatasetError(f"{label}: line {line(i)} has {c} fields, expected {n_fields}")
        if c < n_fields and i < n - 1:
            raise DatasetError(f"{label}: line {line(i)} has {c} field{'s' if c != 1 else ''}, "
                               f"expected {n_fields} (only the last line of a log may be cut short)")
    if n and counts[-1] < n_fields:
        warnings.warn(f"{label}: line {line(n - 1)} has {counts[-1]} of {n_fields} fields "
                      "(the log was cut short): read up to the line before it",
                      TruncatedLogWarning, stacklevel=2)
        return n - 1
    return n
