"""Robot logs in: a delimited file read by its :class:`~fsnn_toolbox.robot.spec.LogLayout`.

The time stamps are resampled onto a uniform grid (the layout's ``resample``), the position
of each joint goes through the toolbox's zero-phase derivative filter
(:func:`fsnn_toolbox.data.derive_signals`) for velocity and acceleration, and the filter's
transient is dropped at both ends.  The torque is the current times the drive gain, or a
torque column; its low-passed copy (the same filter) is what the fit uses by default.

A log cut short in its last row is read up to it with one warning naming the file and the
line (:func:`fsnn_toolbox.data.rows.complete_rows`); a short row elsewhere is an error.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..data.derive import check_cutoff, default_cutoff, default_edge, derive_signals, sampling_frequency
from ..data.resample import resample_uniform
from ..data.rows import complete_rows
from ..errors import DatasetError
from .spec import LogLayout

__all__ = ["RobotLog", "read_robot_log", "lowpass"]


@dataclass
class RobotLog:
    """One run of an arm, on a uniform grid, edges dropped.

    Attributes
    ----------
    label : str
        The file name.
    t : ndarray, shape (n,)
        Time, s.
    q, v, a : ndarray, shape (n, n_joints)
        Position (rad), velocity (rad/s), acceleration (rad/s^2) from the position filter.
    tau : ndarray, shape (n, n_joints)
        Joint torque as logged (current times gain), N m.
    tau_filtered : ndarray, shape (n, n_joints)
        The same, low-passed by the zero-phase filter (N m).
    payload_mass : float
        kg at the flange.
    payload_com : tuple of 3 float
        m, flange frame.
    fs, cutoff : float
        Sampling frequency and filter cut-off, Hz.
    edge : int
        Samples dropped at each end.
    """

    label: str
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    tau: NDArray[np.float64]
    tau_filtered: NDArray[np.float64]
    payload_mass: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fs: float = math.nan
    cutoff: float = math.nan
    edge: int = 0

    @property
    def n_samples(self) -> int:
        """Samples kept."""
        return int(self.t.size)


def lowpass(x: NDArray[np.float64], fs: float, cutoff: float, order: int = 4) -> NDArray[np.float64]:
    """Zero-phase Butterworth low-pass along axis 0 (the derivative filter's, without the
    differences).

    Parameters
    ----------
    x : ndarray
        Samples along axis 0 (any trailing shape).
    fs : float
        Sampling frequency, Hz.
    cutoff : float
        Cut-off frequency, Hz (below ``fs / 2``).
    order : int
        Butterworth order (the filter runs forward and backward: twice that in effect).

    Returns
    -------
    ndarray
        Filtered ``x``, same shape, no phase lag.
    """
    from scipy.signal import butter, sosfiltfilt

    sos = butter(order, cutoff, fs=fs, output="sos")
    return np.asarray(sosfiltfilt(sos, x, axis=0))


def _read_table(path: Path, layout: LogLayout, need: Sequence[Any]) -> tuple[NDArray[np.float64], list[Any], int]:
    """The numeric table and, for named columns, the header names; first data line number."""
    label = str(path)
    try:
        raw = path.read_bytes()
    except IsADirectoryError:
        raise DatasetError(f"{label}: is a folder, not a log") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise DatasetError(f"{label}: not a UTF-8 text file") from None
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()  # blank lines at the end only; one inside is a short row (an error naming it)
    numbers = list(range(1, len(lines) + 1))
    kept = lines
    header: list[Any] = []
    if layout.header:
        if not kept:
            raise DatasetError(f"{label}: empty log (no header line)")
        header = [h.strip() for h in kept[0].split(layout.delimiter)]
        numbers, kept = numbers[1:], kept[1:]
    if not kept:
        raise DatasetError(f"{label}: no data rows")
    counts = [ln.count(layout.delimiter) + 1 if ln.strip() else 0 for ln in kept]
    n_fields = len(header) if header else counts[0]
    n_ok = complete_rows(counts, n_fields, label=label, first_line=numbers[0])
    for c in need:
        if isinstance(c, int) and c >= n_fields:
            raise DatasetError(f"{label}: no column {c + 1} (the log has {n_fields} columns)")
        if isinstance(c, str) and c not in header:
            raise DatasetError(f"{label}: no column {c!r} (columns: {header})")
    cols = sorted({header.index(c) if isinstance(c, str) else c for c in need})
    table = np.full((n_ok, n_fields), np.nan)
    try:
        table[:, cols] = np.loadtxt(kept[:n_ok], delimiter=layout.delimiter, usecols=cols, ndmin=2)
    except ValueError:
        for i in range(n_ok):  # find the cell to name
            fields = kept[i].split(layout.delimiter)
            for j in cols:
                try:
                    table[i, j] = float(fields[j])
                except ValueError:
                    raise DatasetError(f"{label}: line {numbers[i]}, column {j + 1}: {fields[j].strip()!r} "
                                       "is not a number") from None
    bad = ~np.isfinite(table[:, cols])
    if bad.any():
        i, jj = np.argwhere(bad)[0]
        raise DatasetError(f"{label}: line {numbers[i]}, column {cols[jj] + 1}: not a finite number")
    return table, header, numbers[0]


def read_robot_log(path: str | os.PathLike[str], layout: LogLayout, *, n_joints: int,
                   drive_gains: Sequence[float] = (), payload_mass: float = 0.0,
                   payload_com: Sequence[float] = (0.0, 0.0, 0.0), label: str | None = None) -> RobotLog:
    """Read one run of an arm.

    Parameters
    ----------
    path : path-like
        The log.
    layout : LogLayout
        Its columns and the derivative filter's settings.
    n_joints : int
        Joints of the arm (the layout must name as many position columns).
    drive_gains : sequence of float
        N m per A, needed with current columns.
    payload_mass, payload_com
        The run's payload (kg; m in the flange frame).
    label : str, optional
        Name in results (default: the file name).

    Returns
    -------
    RobotLog

    Raises
    ------
    DatasetError
        A missing column, a short row that is not the last, a non-numeric cell, time that
        does not increase, too few samples for the filter, or a joint count that disagrees
        with the arm (each naming the file and the column or line).
    """
    p = Path(path)
    name = str(p)
    if len(layout.position) != n_joints:
        raise DatasetError(f"{name}: the log layout has {len(layout.position)} position columns, "
                           f"the arm {n_joints} joints")
    tcols = layout.torque or layout.current
    need = [layout.time, *layout.position, *layout.velocity, *tcols]
    table, header, first = _read_table(p, layout, need)

    def col(c: Any) -> NDArray[np.float64]:
        return table[:, header.index(c) if isinstance(c, str) else c]

    t = col(layout.time)
    q = np.column_stack([col(c) for c in layout.position])
    tau = np.column_stack([col(c) for c in tcols])
    if not layout.torque:
        if len(drive_gains) != n_joints:
            raise DatasetError(f"{name}: current columns need {n_joints} drive gains, got {len(drive_gains)}")
        with np.errstate(over="ignore", invalid="ignore"):
            tau = tau * np.asarray(drive_gains, dtype=np.float64)
        bad = np.argwhere(~np.isfinite(tau))
        if bad.size:  # finite currents times finite gains: an overflow is bad input, not a NaN fit
            i, j = (int(x) for x in bad[0])
            raise DatasetError(f"{name}: line {first + i}: joint {j + 1}'s torque (current times drive gain "
                               f"{drive_gains[j]:g}) is not finite")
    if layout.resample is not False:
        step = None if layout.resample is True else float(layout.resample)
        t, qt = resample_uniform(t, np.column_stack([q, tau]), step, label=name, first_line=first)
        q, tau = qt[:, :n_joints], qt[:, n_joints:]
    elif t.size >= 2 and not np.all(np.diff(t) > 0):
        i = int(np.flatnonzero(~(np.diff(t) > 0))[0])
        raise DatasetError(f"{name}: line {first + i + 1}: time does not increase")
    if t.size < 4:
        raise DatasetError(f"{name}: {t.size} samples, too few for the derivative filter")
    fs = sampling_frequency(t)
    cutoff = default_cutoff(fs) if layout.cutoff is None else check_cutoff("robot log", layout.cutoff, fs)
    edge = default_edge(fs, cutoff) if layout.edge is None else int(layout.edge)
    if t.size <= 2 * edge + 10:
        raise DatasetError(f"{name}: {t.size} samples, too few for the derivative filter (it drops "
                           f"{edge} at each end)")
    v = np.empty_like(q)
    a = np.empty_like(q)
    for j in range(n_joints):
        v[:, j], a[:, j] = derive_signals(t, q[:, j], cutoff=cutoff)
    tau_f = lowpass(tau, fs, cutoff)
    s = slice(edge, t.size - edge)
    com = tuple(float(x) for x in payload_com)
    return RobotLog(label=label or p.name, t=t[s], q=q[s], v=v[s], a=a[s], tau=tau[s], tau_filtered=tau_f[s],
                    payload_mass=float(payload_mass), payload_com=(com[0], com[1], com[2]),
                    fs=fs, cutoff=cutoff, edge=edge)
