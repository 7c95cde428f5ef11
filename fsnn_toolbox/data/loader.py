"""Load a logged CSV into a validated :class:`~fsnn_toolbox.data.Dataset`.

MATLAB ``.mat`` files and Parquet tables are read too, by :mod:`fsnn_toolbox.data.formats`
(chosen by the file name's ending), under the same rules for the columns used.

Format
------
A comma-separated UTF-8 text file whose first line is a header of column names; every
following line is one sample.  Numbers are parsed by pandas' C parser (exact round trip of
what :func:`~fsnn_toolbox.data.write_log` or ``repr(float)`` writes).  Line numbers in
messages count the header as line 1 (they assume no quoted field spans two lines).

Cleaned automatically (silently)
--------------------------------
- a UTF-8 byte-order mark at the start of the file;
- CRLF (Windows) line endings;
- spaces and tabs around header names (``" t_s "`` is ``t_s``) and before values;
- blank or whitespace-only lines at the end of the file;
- integer columns (converted to float64);
- a time column in another time unit than s (``t_ms``, or ``units={"t": "ms"}``): converted
  to seconds (its unit is then ``s``), so steps, cut-offs and derivatives are per second.

Refused with :class:`~fsnn_toolbox.errors.DatasetError` (one line naming the file, and the
column and line where it helps; nothing is returned)
---------------------------------------------------------------------------------------
- a path that does not exist or is a folder; an empty file (or only blank lines);
- a binary file: a NUL byte, or bytes that are not valid UTF-8 (byte offset given);
- an empty header name, or a header name used twice (pandas would silently rename the
  second one ``a.1``);
- a header with no data rows, or fewer than ``min_rows`` data rows;
- a requested column that is not in the header (the message lists those that are);
- a ragged row: ``line N has k fields, expected n`` (too many, or too few in a row that is
  not the last), or a blank line between data rows;
- in a *needed* column (``columns``, ``time``, ``position``): a non-numeric cell (value,
  column and line given), an empty cell, or a non-finite value (``nan``, ``NA``, ``inf``);
  other columns may hold text or gaps;
- a time column that goes backwards or repeats (both values and both lines given);
- a log that already has a ``velocity`` or ``acceleration`` column when those would be
  derived from ``position``;
- a needed column without variation (see ``must_vary``);
- too few rows left after dropping ``edge`` samples at each end.

Read up to the row before, with one warning
-------------------------------------------
- a **last** data row with fewer fields than the header (a logger stopped mid-write): it is
  dropped and :class:`~fsnn_toolbox.data.TruncatedRowWarning` names the file and the line
  (the rule of :func:`~fsnn_toolbox.data.complete_rows`, which the robot logs follow too).

Bad *parameters* (a cut-off at or above the Nyquist frequency fs/2, ``decimate < 1``, ...)
raise :class:`~fsnn_toolbox.errors.ParameterError`.  A time step that is not uniform within
1 % warns with :class:`NonUniformSamplingWarning`.
"""

from __future__ import annotations

import codecs
import csv
import os
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DatasetError, FSNNWarning, ParameterError, param_error
from ._textscan import MAX_HEADER_BYTES, LineEndings
from .dataset import Dataset
from .derive import _check_order, check_cutoff, default_cutoff, default_edge, derive_signals
from .formats import open_table
from .rows import complete_rows, field_counts
from .units import time_scale, unit_from_name

__all__ = ["load_log", "read_header", "NonUniformSamplingWarning", "DERIVED_NAMES", "UNIFORM_TOLERANCE"]

#: names of the columns derived from a position
DERIVED_NAMES = ("velocity", "acceleration")
#: relative spread of the time step above which :class:`NonUniformSamplingWarning` is issued
UNIFORM_TOLERANCE = 0.01

_CHUNK = 1 << 24
# cells longer than the csv module's default 131,072 characters are data, not an error
csv.field_size_limit(max(csv.field_size_limit(), MAX_HEADER_BYTES))
_BOM = codecs.BOM_UTF8


class NonUniformSamplingWarning(FSNNWarning):
    """The time step of a log varies by more than 1 % (filters assume uniform sampling)."""


@dataclass
class _FileInfo:
    header: list[str]
    raw_header: list[str]
    trailing_blank_lines: int
    has_quote: bool = True


def _fail(label: str, problem: str) -> DatasetError:
    return DatasetError(f"{label}: {problem}")


def _parse_header(head: bytes, label: str) -> tuple[list[str], list[str]]:
    """Cleaned and raw header names from the first bytes of a file (BOM already removed)."""
    header_bytes = head.split(b"\n", 1)[0].rstrip(b"\r")
    header_text = header_bytes.decode("utf-8", errors="replace")
    if not header_text.strip():
        raise _fail(label, "line 1 (the header) is empty")
    try:
        raw = next(csv.reader([header_text]))
    except csv.Error as exc:  # e.g. a lone carriage return inside the header line
        raise _fail(label, f"line 1 (the header) is not valid CSV ({exc})") from None
    names = [n.strip(" \t") for n in raw]
    for j, n in enumerate(names):
        if not n:
            raise _fail(label, f"header field {j + 1} of {len(names)} is empty "
                               "(every column needs a name)")
    seen: dict[str, int] = {}
    for j, n in enumerate(names):
        if n in seen:
            raise _fail(label, f"column name {n!r} appears twice in the header "
                               f"(fields {seen[n] + 1} and {j + 1})")
        seen[n] = j
    return names, raw


def read_header(path: str | os.PathLike[str]) -> list[str]:
    """Column names of a CSV log, cleaned as :func:`load_log` cleans them.

    Reads only the first line: a UTF-8 BOM and spaces or tabs around names are removed.

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    list of str
        The names, in file order.

    Raises
    ------
    DatasetError
        No such file, a folder, an empty file or header, an empty or duplicated name.
    """
    p = Path(path)
    label = os.fspath(path)
    table = open_table(p, label)  # .mat or Parquet
    if table is not None:
        return list(table.names)
    if not p.exists():
        raise _fail(label, "no such file")
    if p.is_dir():
        raise _fail(label, "is a folder, expected a CSV file")
    with open(p, "rb") as fh:
        head = fh.readline(MAX_HEADER_BYTES + 1)
    if len(head) > MAX_HEADER_BYTES:
        raise _fail(label, f"line 1 (the header) is longer than {MAX_HEADER_BYTES >> 20} MiB")
    if head.startswith(_BOM):
        head = head[len(_BOM):]
    if not head.strip():
        raise _fail(label, "is empty or its header (line 1) is blank")
    return _parse_header(head, label)[0]


def _scan(path: Path, label: str) -> _FileInfo:
    """Check existence, NUL bytes and UTF-8 in one streaming pass; read the header."""
    if not path.exists():
        raise _fail(label, "no such file")
    if path.is_dir():
        raise _fail(label, "is a folder, expected a CSV file")
    try:
        fh = open(path, "rb")  # noqa: SIM115
    except OSError as exc:
        raise _fail(label, f"cannot be read ({exc.strerror})") from None
    decoder = codecs.getincrementaldecoder("utf-8")()
    ends = LineEndings(label)
    head = b""
    tail = b""
    offset = 0
    first = True
    has_quote = False
    with fh:
        while True:
            chunk = fh.read(_CHUNK)
            if not chunk:
                break
            if first and chunk.startswith(_BOM):
                chunk = chunk[len(_BOM):]
                offset += len(_BOM)
            first = False
            has_quote = has_quote or b'"' in chunk
            ends.feed(chunk)
            nul = chunk.find(b"\0")
            if nul >= 0:
                raise _fail(label, f"is a binary file (NUL byte at byte offset {offset + nul}), "
                                   "expected CSV text")
            if not chunk.isascii():
                try:
                    decoder.decode(chunk)
                except UnicodeDecodeError as exc:
                    raise _fail(label, f"is not UTF-8 text (invalid byte at about byte offset "
                                       f"{offset + exc.start}); save it as UTF-8 CSV") from None
            if b"\n" not in head:  # the whole header line, however long (up to a limit)
                if len(head) > MAX_HEADER_BYTES:
                    raise _fail(label, f"line 1 (the header) is longer than {MAX_HEADER_BYTES >> 20} MiB")
                head += chunk
            tail = (tail + chunk)[-(1 << 16):]
            offset += len(chunk)
        ends.finish()
        try:
            decoder.decode(b"", final=True)
        except UnicodeDecodeError:
            raise _fail(label, "is not UTF-8 text (truncated character at the end)") from None
    if not head.strip():
        raise _fail(label, "is empty (expected a header line and data rows)")
    names, raw = _parse_header(head, label)
    stripped = tail.rstrip(b" \t\r\n")
    rest = tail[len(stripped):]
    trailing = max(rest.count(b"\n") - 1, 0) if stripped else 0
    return _FileInfo(header=names, raw_header=raw, trailing_blank_lines=trailing,
                     has_quote=has_quote)


class _Lines:
    """Fetch raw lines by 1-based line number (only once an error is known)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def get(self, wanted: Iterable[int]) -> dict[int, str]:
        want = set(wanted)
        out: dict[int, str] = {}
        if not want:
            return out
        last = max(want)
        with open(self.path, "rb") as fh:
            for k, raw in enumerate(fh, start=1):
                if k in want:
                    if k == 1 and raw.startswith(_BOM):
                        raw = raw[len(_BOM):]
                    out[k] = raw.decode("utf-8", errors="replace").rstrip("\r\n")
                if k >= last:
                    break
        return out

    def fields(self, line: int) -> list[str] | None:
        text = self.get([line]).get(line)
        if text is None:
            return None
        return next(csv.reader([text]), [])


def _field_count(text: str) -> int:
    if not text.strip(" \t"):
        return 0
    if '"' not in text:
        return text.count(",") + 1
    return len(next(csv.reader([text]), []))


def _raise_long_line(path: Path, label: str, n: int) -> None:
    """Raise naming the first data line with more than ``n`` fields (if there is one)."""
    with open(path, "rb") as fh:
        for k, raw in enumerate(fh, start=1):
            if k == 1:
                continue
            cnt = _field_count(raw.decode("utf-8", errors="replace").rstrip("\r\n"))
            if cnt > n:
                raise _fail(label, f"line {k} has {cnt} fields, expected {n} (as in the header)")


def _read_frame(path: Path, label: str, info: _FileInfo) -> Any:
    import pandas as pd

    n = len(info.header)
    kwargs: dict[str, Any] = dict(
        sep=",",
        header=0,
        names=info.header,
        index_col=False,
        skip_blank_lines=False,
        skipinitialspace=True,
        encoding="utf-8-sig",
        engine="c",
    )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", pd.errors.ParserWarning)
            # mixed chunks of a text column; needed columns are converted and checked below
            warnings.simplefilter("ignore", pd.errors.DtypeWarning)
            frame = pd.read_csv(path, **kwargs)
    except pd.errors.ParserWarning:
        frame = None
    except pd.errors.EmptyDataError:
        raise _fail(label, "is empty (expected a header line and data rows)") from None
    except pd.errors.ParserError as exc:
        # a row with more fields than an earlier one: the line is found by scanning the
        # file, not by reading pandas' message
        _raise_long_line(path, label, n)
        raise _fail(label, f"is not a well-formed CSV file ({str(exc).strip()})") from None
    except UnicodeDecodeError as exc:  # pragma: no cover - caught by _scan
        raise _fail(label, f"is not UTF-8 text ({exc.reason})") from None
    if frame is None:
        # pandas only warned: some rows have more fields than the header; find the first
        _raise_long_line(path, label, n)
        raise _fail(label, "has rows with more fields than the header")  # pragma: no cover
    # blank lines at the end of the file come back as one row each (missing values, or a
    # lone tab that pandas keeps as text): drop them
    k = info.trailing_blank_lines
    if k and frame.shape[0] >= k:
        frame = frame.iloc[:-k]
    return frame


def _check_short_rows(frame: Any, lines: _Lines, label: str, info: _FileInfo) -> Any:
    """Rows with too few fields leave the last column missing; check those lines.

    The rule is :func:`~fsnn_toolbox.data.rows.complete_rows`: a short last row is dropped
    (one warning), a short row elsewhere is an error.  Returns the frame to read.
    """
    n_fields = len(info.header)
    last = frame.iloc[:, -1]
    cand = np.flatnonzero(last.isna().to_numpy())
    if cand.size == 0:
        return frame
    if cand.size > 1000 and not info.has_quote:
        # a mostly-empty last column: count commas with numpy instead of reading lines
        counts = field_counts(lines.path, skip=1)
        cand = cand[cand < counts.size]
        cand = cand[counts[cand] < n_fields]
        if cand.size == 0:
            return frame
        cand = cand[:1]
    got = lines.get(int(i) + 2 for i in cand)
    n_rows = int(frame.shape[0])
    for i in cand:
        cnt = _field_count(got.get(int(i) + 2, ""))
        if cnt < n_fields:
            # rows before the first short one are complete; the rule needs no more
            counts = np.full(n_rows, n_fields, dtype=np.int64)
            counts[int(i)] = cnt
            keep = complete_rows(counts, n_fields, label=label, first_line=2)
            return frame.iloc[:keep]
    return frame


def _cell(lines: _Lines, line: int, j: int) -> str | None:
    f = lines.fields(line)
    if f is None or j >= len(f):
        return None
    return f[j].strip(" \t")


def _numeric_column(frame: Any, name: str, j: int, lines: _Lines, label: str) -> np.ndarray:
    import pandas as pd

    col = frame[name]
    if pd.api.types.is_bool_dtype(col.dtype) or not pd.api.types.is_numeric_dtype(col.dtype):
        conv = pd.to_numeric(col, errors="coerce")
        bad = np.flatnonzero((conv.isna() & col.notna()).to_numpy())
        if pd.api.types.is_bool_dtype(col.dtype):
            bad = np.flatnonzero(col.notna().to_numpy())
        if bad.size:
            line = int(bad[0]) + 2
            raw = _cell(lines, line, j)
            value = raw if raw is not None else str(col.iloc[int(bad[0])])
            raise _fail(label, f"line {line}, column {name!r}: non-numeric value {value!r} "
                               "(expected a number)")
        col = conv
    values = col.to_numpy(dtype=np.float64, na_value=np.nan)
    finite = np.isfinite(values)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        line = i + 2
        raw = _cell(lines, line, j)
        if raw is None or raw == "":
            what = "empty cell"
        else:
            what = f"missing or non-finite value {raw!r}"
        raise _fail(label, f"line {line}, column {name!r}: {what} (expected a finite number)")
    return values


def _check_time(t: np.ndarray, name: str, label: str, where: str = "line", first: int = 2) -> None:
    """``first``: the ``where`` number of sample 0 (CSV line 2; row 1 of a table)."""
    dt = np.diff(t)
    bad = np.flatnonzero(~(dt > 0))
    if bad.size:
        i = int(bad[0])
        a, b = float(t[i]), float(t[i + 1])
        verb = "repeats" if a == b else "goes backwards"
        raise _fail(label, f"{where} {i + first + 1}, column {name!r}: time {verb} ({b!r} after {a!r} "
                           f"on {where} {i + first}); expected strictly increasing time")


def _median_step(t: np.ndarray, name: str, label: str) -> float | None:
    """Median time step in s (None for one row); warn when it is not uniform within 1 %."""
    if t.size < 2:
        return None
    dt = np.diff(t)
    med = float(np.median(dt))
    spread = float(max(dt.max() - med, med - dt.min())) / med
    if spread > UNIFORM_TOLERANCE:
        warnings.warn(
            f"{label}: time step of column {name!r} is not uniform within "
            f"{100 * UNIFORM_TOLERANCE:g} % (median {med:.6g} s, largest deviation "
            f"{100 * spread:.3g} %); filters and differences assume uniform sampling",
            NonUniformSamplingWarning,
            stacklevel=3,
        )
    return med


def _as_names(owner: str, name: str, value: object) -> list[str]:
    if isinstance(value, str):
        return [value]
    try:
        names = list(value)  # type: ignore[call-overload]
    except TypeError:
        raise param_error(owner, name, "a column name or a sequence of names", value) from None
    if not all(isinstance(v, str) for v in names):
        raise param_error(owner, name, "a sequence of column names (str)", value)
    return names


def _derived_unit(unit: str, power: int) -> str:
    if not unit:
        return ""
    return f"{unit}/s" if power == 1 else f"{unit}/s^{power}"


def load_log(
    path: str | os.PathLike[str],
    *,
    columns: Sequence[str] | None = None,
    time: str | None = None,
    position: str | None = None,
    cutoff: float | None = None,
    filter_order: int = 4,
    edge: int | None = None,
    decimate: int = 1,
    min_rows: int = 3,
    units: Mapping[str, str] | None = None,
    must_vary: Sequence[str] | None = None,
) -> Dataset:
    """Load, validate and pre-process a CSV log.

    What is cleaned and what is refused is listed in the module docstring
    (:mod:`fsnn_toolbox.data.loader`).

    Parameters
    ----------
    path : path-like
        The CSV file.
    columns : sequence of str, optional
        Columns the caller needs, besides ``time`` and ``position``.  Only these are
        validated and kept; other columns may hold anything.  Default: every column of the
        file (then all must be numeric).
    time : str, optional
        Name of the time column in s; it must be strictly increasing.
    position : str, optional
        Name of a position column.  With ``time``, derive ``velocity`` and
        ``acceleration`` (:func:`~fsnn_toolbox.data.derive_signals`).
    cutoff : float, optional
        Low-pass cut-off in Hz for the derivation, ``< fs / 2``.  Default ``fs / 10`` with
        ``fs = 1 / median(dt)``.
    filter_order : int
        Butterworth order of the low-pass.
    edge : int, optional
        Samples to drop at each end after the derivation.  Default
        :func:`~fsnn_toolbox.data.default_edge` (``ceil((order + 1) fs / cutoff) + 1``)
        when deriving, else 0.  The EMPS authors use 49.
    decimate : int
        Keep every ``decimate``-th sample (after dropping the edges).  Plain
        down-sampling: the derived signals are already low-passed.
    min_rows : int
        Fewest data rows accepted in the file (and left after ``edge`` and ``decimate``).
    units : mapping of str to str, optional
        Unit of columns (``{"qm_m": "m", "force_N": "N"}``); derived units follow from the
        position unit.  Default: the unit the column name's suffix gives
        (:func:`~fsnn_toolbox.data.units.unit_from_name`), else '' (``'s'`` for the time
        column).
    must_vary : sequence of str, optional
        Columns refused when constant.  Default: those named in ``columns`` plus
        ``position``.  Pass ``()`` to accept constant columns (e.g. to predict on a run at
        one speed).

    Returns
    -------
    Dataset

    Raises
    ------
    DatasetError
        The file cannot be used; the message names the file, and the column and the file
        line (header = line 1) where it helps.
    ParameterError
        A bad parameter.

    Warns
    -----
    NonUniformSamplingWarning
        The time step varies by more than 1 %.

    Examples
    --------
    >>> ds = load_log("datasets/DATA_EMPS.csv", time="t_s", position="qm_m",
    ...               cutoff=100, edge=49, decimate=10)  # doctest: +SKIP
    >>> len(ds), ds.derived  # doctest: +SKIP
    (2475, ('velocity', 'acceleration'))
    """
    owner = "load_log"
    if not isinstance(path, (str, os.PathLike)):
        raise param_error(owner, "path", "a path (str or os.PathLike)", path)
    p = Path(path)
    label = os.fspath(path)
    # -- parameters
    cols = None if columns is None else _as_names(owner, "columns", columns)
    if cols is not None and not cols and time is None and position is None:
        raise param_error(owner, "columns", "at least one column name (or give 'time')", columns)
    for nm, val in (("time", time), ("position", position)):
        if val is not None and not isinstance(val, str):
            raise param_error(owner, nm, "a column name (str) or None", val)
    deriving = time is not None and position is not None
    if position is not None and time is None:
        raise ParameterError(
            "load_log: 'position' needs 'time' to derive velocity and acceleration; "
            "pass time=<time column>, or list the position in 'columns' to load it as is"
        )
    if cutoff is not None and not deriving:
        raise ParameterError("load_log: 'cutoff' is only used when deriving signals "
                             "(give both 'time' and 'position')")
    order = _check_order(owner, filter_order)
    for nm, ival in (("decimate", decimate), ("min_rows", min_rows)):
        if isinstance(ival, bool) or not isinstance(ival, (int, np.integer)) or ival < 1:
            raise param_error(owner, nm, "an int in [1, inf)", ival)
    if edge is not None and (
        isinstance(edge, bool) or not isinstance(edge, (int, np.integer)) or edge < 0
    ):
        raise param_error(owner, "edge", "an int in [0, inf) or None", edge)
    unit_map: dict[str, str] = {}
    if units is not None:
        if not isinstance(units, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in units.items()
        ):
            raise param_error(owner, "units", "a dict of column name -> unit string", units)
        unit_map = dict(units)
    vary = None if must_vary is None else _as_names(owner, "must_vary", must_vary)

    # -- file and header (.mat and Parquet logs: data/formats.py; everything else is CSV)
    table = open_table(p, label)
    info = _scan(p, label) if table is None else None
    names = info.header if info is not None else table.names  # type: ignore[union-attr]
    wanted = list(names) if cols is None else list(cols)
    for extra in (time, position):
        if extra is not None and extra not in wanted:
            wanted.append(extra)
    missing = [c for c in wanted if c not in names]
    if missing and table is not None and table.not_a_column(missing[0]):
        raise _fail(label, str(table.not_a_column(missing[0])))
    if missing:
        hint = ""
        if len(names) == 1 and any(d in names[0] for d in (";", "\t", "|")):
            hint = " (the file does not seem comma-separated; only ',' is supported)"
        raise _fail(label, f"no column {missing[0]!r}; the columns are: "
                           f"{', '.join(names)}{hint}")
    if deriving:
        clash = [d for d in DERIVED_NAMES if d in names]
        if clash:
            raise _fail(label, f"already has a column {clash[0]!r}, which deriving from "
                               f"position {position!r} would replace; rename it, or load "
                               "without 'position' to use the logged one")
    needed = [c for c in names if c in set(wanted)]
    bad_units = sorted(set(unit_map) - set(needed) - (set(DERIVED_NAMES) if deriving else set()))
    if bad_units:
        raise param_error(owner, "units", f"a dict whose keys are loaded columns "
                          f"({', '.join(needed)})", bad_units)

    if vary is not None:
        loadable = set(needed) | (set(DERIVED_NAMES) if deriving else set())
        stray = [c for c in vary if c not in loadable]
        if stray:
            raise param_error(owner, "must_vary", f"names among the loaded columns "
                              f"({', '.join(sorted(loadable))})", stray)

    # -- parse and validate
    if table is not None:
        data, n_rows = table.columns(needed)
        if n_rows == 0:
            raise _fail(label, "has no data rows")
        if n_rows < min_rows:
            raise _fail(label, f"has {n_rows} rows, expected at least {min_rows}")
    else:
        assert info is not None
        frame = _read_frame(p, label, info)
        n_rows = int(frame.shape[0])
        if n_rows == 0:
            raise _fail(label, "has a header but no data rows")
        lines = _Lines(p)
        frame = _check_short_rows(frame, lines, label, info)
        n_rows = int(frame.shape[0])
        if n_rows < min_rows:
            raise _fail(label, f"has {n_rows} data rows, expected at least {min_rows}")
        data = {}
        for name in needed:
            data[name] = _numeric_column(frame, name, names.index(name), lines, label)
        del frame

    if time is not None:
        scale = time_scale(unit_map.get(time, unit_from_name(time)))
        if scale != 1.0:  # a time column in ms (by its name or its given unit): in s from here
            data[time] = data[time] * scale
            unit_map[time] = "s"
    t = data[time] if time is not None else None
    step: float | None = None
    if t is not None and time is not None:
        _check_time(t, time, label, *(("line", 2) if table is None else ("row", 1)))
        step = _median_step(t, time, label)

    # -- derive
    cutoff_hz: float | None = None
    derived: tuple[str, ...] = ()
    if deriving and t is not None and position is not None:
        if step is None:
            raise _fail(label, f"has {n_rows} data row, too few to derive velocity")
        fs = 1.0 / step
        cutoff_hz = default_cutoff(fs) if cutoff is None else check_cutoff(owner, cutoff, fs)
        try:
            vel, acc = derive_signals(t, data[position], cutoff=cutoff_hz, order=order)
        except ParameterError as exc:
            raise _fail(label, str(exc).removeprefix("derive_signals: ")) from None
        data[DERIVED_NAMES[0]] = vel
        data[DERIVED_NAMES[1]] = acc
        derived = DERIVED_NAMES
        n_edge = default_edge(fs, cutoff_hz, order) if edge is None else int(edge)
    else:
        n_edge = 0 if edge is None else int(edge)

    # -- trim and decimate
    if 2 * n_edge >= n_rows:
        raise _fail(label, f"dropping edge={n_edge} samples at each end leaves none of its "
                           f"{n_rows} rows; pass a smaller 'edge'")
    sl = slice(n_edge, n_rows - n_edge, int(decimate))
    import pandas as pd

    out = pd.DataFrame({k: np.ascontiguousarray(v[sl]) for k, v in data.items()})
    if out.shape[0] < min_rows:
        raise _fail(label, f"has {out.shape[0]} rows left after edge={n_edge} and "
                           f"decimate={decimate}, expected at least {min_rows}")
    sample_time = None if step is None else step * int(decimate)

    # explicit units win over the name's suffix
    units_out = {c: unit_map.get(c, unit_from_name(c)) for c in out.columns}
    if time is not None:
        units_out[time] = unit_map.get(time, unit_from_name(time) or "s")
    if derived and position is not None:
        pu = unit_map.get(position, unit_from_name(position))
        for k, d in enumerate(derived, start=1):
            units_out[d] = unit_map.get(d, _derived_unit(pu, k))

    ds = Dataset(
        path=p,
        frame=out,
        time=time,
        derived=derived,
        sample_time=sample_time,
        cutoff_hz=cutoff_hz,
        edge=n_edge,
        decimate=int(decimate),
        n_source_rows=n_rows,
        units=units_out,
        position=position if deriving else None,
        filter_order=order,
    )
    if vary is None:
        vary = [c for c in (cols or []) if c != time]
        if position is not None and position not in vary:
            vary.append(position)
    ds.require_variation(vary)
    return ds
