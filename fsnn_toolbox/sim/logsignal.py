"""Logged signals for scenarios: a column of a CSV log as the reference or the disturbance.

A scenario table ``[reference] kind = "log"`` (or ``[disturbance]``) names a ``file``
(relative to the scenario file), its ``time`` column and the ``column`` to play back, and
optionally a ``gain`` and an ``offset`` (the signal is ``gain`` times the column plus
``offset``: a unit conversion, the EMPS drive's ``gtau`` that turns a logged voltage into a
force, or a model's constant force offset beside a logged disturbance).  Run time 0 is the
log's first time stamp; a run longer than the log is an error naming both spans.

* The **reference** is interpolated linearly between samples; its velocity and
  acceleration come from ``velocity`` / ``acceleration`` columns when given, otherwise
  from the loader's pipeline (:func:`fsnn_toolbox.data.derive_signals`: zero-phase
  Butterworth low-pass at ``cutoff`` Hz, default ``fs / 10``, then central differences)
  applied to the whole column, so no sample is dropped.
* The **disturbance** is held between samples (zero-order hold, as a drive's sampled
  output is), with zero derivatives.

The kernel plays the samples back on a uniform grid ``k dt`` from run time 0.  Sample
``k``'s value holds (or is interpolated) **from its own stamp on**, whatever the stamps'
jitter: a stamp within :data:`GRID_TOLERANCE` (1 %) of the step of a grid point belongs to
that grid point (the grid's step is fitted to all the stamps, so a logger's jitter, or time
stamps rounded to float32, do not accumulate into a one-sample shift), and a run time
within 1 % of the step before a grid point reads that point's sample.  A log whose stamps
all sit on the grid is used sample for sample; one with missing samples is filled on the
grid (held, or interpolated); one whose stamps are off any grid is resampled onto the grid
of its median step (linear interpolation; for a held signal, the last sample whose stamp
is at or before the grid time, within the tolerance).  A grid that would be more than
:data:`~fsnn_toolbox.data.resample.MAX_GRID_FACTOR` times the log's rows (a log with one huge gap in its time stamps)
is refused before anything is allocated.

A time column in milliseconds (``t_ms``) is read as such (the loader converts it to s).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, DatasetError, ParameterError

__all__ = ["LogSignalData", "LOG_KEYS", "load_log_signal", "log_grid", "GRID_TOLERANCE"]

#: keys of a ``kind = "log"`` signal table
LOG_KEYS = ("file", "time", "column", "gain", "offset", "velocity", "acceleration", "cutoff",
            "interpolation")
INTERPOLATIONS = ("linear", "zoh")
#: share of the step within which a time stamp (or a run time) belongs to a grid point
GRID_TOLERANCE = 0.01


@dataclass(frozen=True)
class LogGrid:
    """Where a log's samples sit on the uniform grid ``k dt`` from its first stamp.

    Attributes
    ----------
    dt : float
        The grid's step, s.
    n : int
        Grid points (the last at or after the last stamp, within the tolerance).
    index : ndarray of int or None
        Grid point of each sample when every stamp lies within :data:`GRID_TOLERANCE` of
        one (strictly increasing); None when the stamps are off any grid.
    """

    dt: float
    n: int
    index: np.ndarray | None

    @property
    def exact(self) -> bool:
        """Every sample on its own consecutive grid point (used sample for sample)."""
        return self.index is not None and self.index.size == self.n

    def resample(self, s: np.ndarray, x: np.ndarray, hold: bool) -> np.ndarray:
        """``x`` (at stamps ``s`` from the first, s) on the grid, held or interpolated."""
        if self.exact:
            return x
        k = np.arange(self.n)
        if self.index is not None:  # on the grid with missing points: fill them
            if hold:
                return x[np.searchsorted(self.index, k, side="right") - 1]
            return np.interp(k.astype(float), self.index.astype(float), x)
        tu = self.dt * k
        if hold:
            j = np.searchsorted(s, tu + GRID_TOLERANCE * self.dt, side="right") - 1
            return x[np.maximum(j, 0)]
        return np.interp(tu, s, x)


def log_grid(t: np.ndarray, label: str) -> LogGrid:
    """The uniform grid of a log's time stamps (run time 0 = the first stamp).

    Each step is counted in median steps (rounded), and the grid's step is then fitted to
    all the stamps (least squares, with an intercept), so jitter averages out and a
    median biased by rounded stamps does not accumulate.

    Parameters
    ----------
    t : ndarray
        Strictly increasing time stamps, s (at least two).
    label : str
        The file and column, for messages.

    Returns
    -------
    LogGrid

    Raises
    ------
    ResourceLimitError
        The grid would be out of proportion to the log
        (:func:`~fsnn_toolbox.data.resample.check_grid_size`).
    """
    from ..data.resample import check_grid_size

    s = np.asarray(t, dtype=float) - float(t[0])
    dt0 = float(np.median(np.diff(s)))
    span = float(s[-1])
    check_grid_size(s, dt0, label)
    # grid points step by step (a median biased by rounded stamps must not accumulate),
    # then the step fitted to all the stamps
    k = np.r_[0.0, np.cumsum(np.rint(np.diff(s) / dt0))]
    kc = k - k.mean()
    kk = float(np.dot(kc, kc))
    # slope of a line with an intercept: the first stamp's own jitter does not bias it
    dt = float(np.dot(kc, s - s.mean())) / kk if kk > 0 else dt0
    if not dt > 0:
        dt = dt0
    on_grid = bool(np.all(np.abs(s - k * dt) <= GRID_TOLERANCE * dt)) and bool(np.all(np.diff(k) >= 1))
    if on_grid:
        idx = k.astype(np.int64)
        return LogGrid(dt, int(idx[-1]) + 1, idx)
    n = int(math.floor(span / dt0 + GRID_TOLERANCE)) + 1
    return LogGrid(dt0, n, None)


@dataclass(frozen=True)
class LogSignalData:
    """A logged signal on a uniform grid, ready for the kernel.

    Attributes
    ----------
    dt : float
        Sample step of the (resampled) grid, s.
    values, first, second : ndarray, shape (n,)
        The signal (times ``gain``) and its first and second time derivatives.
    source_span : tuple of float
        First and last time stamp of the log, s (run time 0 is the first one).
    resampled : bool
        Whether the log's time step was not uniform and the signal was resampled.
    """

    dt: float
    values: np.ndarray
    first: np.ndarray
    second: np.ndarray
    source_span: tuple[float, float]
    resampled: bool

    @property
    def duration(self) -> float:
        """Span the signal covers from run time 0, s."""
        return self.dt * (self.values.size - 1)

    def kernel_params(self, interpolation: str) -> tuple[int, np.ndarray]:
        """``(kind code, p)`` for :func:`fsnn_toolbox.sim._kernels.signal_eval`."""
        n = float(self.values.size)
        if interpolation == "zoh":
            return 5, np.concatenate(([self.dt, n], self.values))
        return 4, np.concatenate(([self.dt, n], self.values, self.first, self.second))


_CACHE: dict[tuple[Any, ...], LogSignalData] = {}


def load_log_signal(params: dict[str, Any], where: str) -> LogSignalData:
    """Read and pack the logged signal a ``kind = "log"`` table describes.

    Parameters
    ----------
    params : dict
        The table's keys (:data:`LOG_KEYS`), ``file`` already resolved to a path.
    where : str
        The table's name in messages (``"reference"`` or ``"disturbance"``).

    Returns
    -------
    LogSignalData

    Raises
    ------
    ConfigError
        A missing file or column, a non-numeric cell, too few rows (names the file, the
        column and the row, as the CSV loader does).
    """
    from .._inputs import regular_input
    from ..data import default_cutoff, derive_signals, load_log
    from ..errors import FSNNInputError

    path = Path(params["file"])
    try:
        st = os.stat(path)
    except OSError as exc:
        import errno

        what = "a symlink loop" if exc.errno == errno.ELOOP else "no such file"
        raise ConfigError(f"{where}.file: {path}: {what}") from None
    if not os.path.isfile(path):
        # a FIFO or a pipe: copied once, with the silence limit of every stream input
        try:
            path = regular_input(path)
        except FSNNInputError as exc:
            raise ConfigError(f"{where}.file: {exc}") from None
        if not os.path.isfile(path):
            raise ConfigError(f"{where}.file: {params['file']}: is not a regular file (a folder?)")
        st = os.stat(path)
    key = (os.path.realpath(path), st.st_mtime_ns, st.st_size,
           *(repr(params.get(k)) for k in LOG_KEYS if k != "file"))
    if key in _CACHE:
        return _CACHE[key]
    cols = [params["column"]] + [params[k] for k in ("velocity", "acceleration") if params.get(k)]
    try:
        ds = load_log(path, columns=cols, time=params["time"], must_vary=(), min_rows=3)
    except DatasetError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    tname = params["time"]
    t = ds.column(tname)  # in s: the loader converts a time column in ms
    gain = float(params.get("gain", 1.0))
    offset = float(params.get("offset", 0.0))
    x = gain * ds.column(params["column"]) + offset
    grid = log_grid(t, f"{where}.file {path}: column {tname!r}")
    dt = grid.dt
    resampled = not grid.exact
    s0 = t - t[0]
    hold = params.get("interpolation", "linear") == "zoh"
    xu = grid.resample(s0, x, hold)
    if hold:
        d1 = d2 = np.zeros_like(xu)
    elif params.get("velocity"):
        d1 = grid.resample(s0, gain * ds.column(params["velocity"]), False)
        if params.get("acceleration"):
            d2 = grid.resample(s0, gain * ds.column(params["acceleration"]), False)
        else:
            d2 = np.gradient(d1, dt)
    else:
        fs = 1.0 / dt
        cutoff = float(params["cutoff"]) if params.get("cutoff") is not None else default_cutoff(fs)
        tu = dt * np.arange(xu.size)
        try:
            d1, d2 = derive_signals(tu, xu, cutoff=cutoff)
        except ParameterError as exc:
            raise ConfigError(f"{where}.cutoff: {exc}") from None
    data = LogSignalData(dt, np.ascontiguousarray(xu, dtype=float), np.ascontiguousarray(d1, dtype=float),
                         np.ascontiguousarray(d2, dtype=float), (float(t[0]), float(t[-1])), resampled)
    if len(_CACHE) > 16:
        _CACHE.clear()
    _CACHE[key] = data
    return data
