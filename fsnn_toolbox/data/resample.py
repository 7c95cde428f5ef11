"""Jittered time stamps onto a uniform grid (linear interpolation)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import DatasetError, param_error

__all__ = ["resample_uniform"]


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
    k = int(math.floor((tt[-1] - tt[0]) / step + 1e-9)) + 1
    tu = tt[0] + step * np.arange(k)
    if XX.ndim == 1:
        return tu, np.interp(tu, tt, XX)
    return tu, np.column_stack([np.interp(tu, tt, XX[:, j]) for j in range(XX.shape[1])])
