"""Jittered time stamps onto a uniform grid (linear interpolation)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import DatasetError, param_error

__all__ = ["resample_uniform", "check_grid_size", "MAX_GRID_FACTOR", "MIN_GRID"]

#: largest uniform grid, in rows of the log (plus :data:`MIN_GRID`), a log is resampled onto
MAX_GRID_FACTOR = 16
MIN_GRID = 1 << 20


def check_grid_size(t: NDArray[np.float64], step: float, label: str) -> int:
    """Points of the grid ``t0 + k step`` over ``t``; refused before anything is allocated
    when it is out of proportion to the log (one huge gap in the stamps, or a tiny step).

    Parameters
    ----------
    t : ndarray
        Strictly increasing time stamps, s.
    step : float
        Grid step, s.
    label : str
        The file (and column), for messages.

    Returns
    -------
    int
        The number of grid points.

    Raises
    ------
    ResourceLimitError
        More than ``MAX_GRID_FACTOR * len(t) + MIN_GRID`` points; the message names the
        largest gap.
    """
    from ..errors import ResourceLimitError

    span = float(t[-1] - t[0])
    limit = MAX_GRID_FACTOR * int(t.size) + MIN_GRID
    n_est = span / step + 1.0
    if not n_est <= limit:
        steps = np.diff(t)
        i = int(np.argmax(steps))
        raise ResourceLimitError(
            f"{label}: the time stamps span {span:.6g} s at a step of {step:.6g} s, a grid of "
            f"{n_est:.3g} points for {t.size} rows (over the limit of {limit}); the largest gap "
            f"is {steps[i]:.6g} s after row {i + 1}: cut the log at the gap or resample it")
    return int(math.floor(span / step + 1e-9)) + 1


def resample_uniform(t: ArrayLike, X: ArrayLike, step: float | None = None, *,
                     label: str = "log", first_line: int = 1) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Columns sampled at jittered times, linearly interpolated onto ``t0 + k step``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times, s.
    X : array_like, shape (n,) or (n, m)
        Signals at those times.
    step : float, optional
        Grid step in s; by default the median of ``diff(t)``.
    label : str
        The file, as named in messages.
    first_line : int
        Line number of the first sample (to name a bad time stamp's line).

    Returns
    -------
    t_uniform : ndarray, shape (k,)
        ``t[0] + step * arange(k)``, the last one not after ``t[-1]``.
    X_uniform : ndarray, shape (k,) or (k, m)

    Raises
    ------
    DatasetError
        Time not strictly increasing (naming the line) or fewer than 2 samples.
    ParameterError
        A step that is not a positive finite number.
    ResourceLimitError
        A grid out of proportion to the log (:func:`check_grid_size`).
    """
    tt = np.asarray(t, dtype=np.float64)
    XX = np.asarray(X, dtype=np.float64)
    if tt.ndim != 1 or tt.size < 2:
        raise DatasetError(f"{label}: need at least 2 samples to resample, got {tt.size}")
    dt = np.diff(tt)
    bad = np.flatnonzero(~(dt > 0))
    if bad.size:
        raise DatasetError(f"{label}: line {first_line + int(bad[0]) + 1}: time {tt[bad[0] + 1]!r} is not "
                           f"after the previous one ({tt[bad[0]]!r}); time must increase strictly")
    if step is None:
        step = float(np.median(dt))
    if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
        raise param_error("resample_uniform", "step", "a positive number of seconds", step)
    k = check_grid_size(tt, float(step), label)
    tu = tt[0] + step * np.arange(k)
    if XX.ndim == 1:
        return tu, np.interp(tu, tt, XX)
    return tu, np.column_stack([np.interp(tu, tt, XX[:, j]) for j in range(XX.shape[1])])
