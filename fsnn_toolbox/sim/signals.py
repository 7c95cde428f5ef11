"""Exogenous signals: the reference ``q_d(t)`` and the disturbance torque ``d(t)``."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .logsignal import INTERPOLATIONS, LOG_KEYS, LogSignalData, load_log_signal

__all__ = ["Signal", "SIGNAL_KINDS"]

#: signal kinds accepted in scenario files
SIGNAL_KINDS = ("none", "sine", "multisine", "ramp", "chirp", "step", "log")
_KEYS = {
    "none": ("offset", "gain"),
    "sine": ("amplitude", "frequency", "phase", "offset", "gain"),
    "multisine": ("amplitudes", "frequencies", "phases", "offset", "gain"),
    "ramp": ("rate", "offset", "gain"),
    "chirp": ("amplitude", "frequency_start", "frequency_end", "duration", "offset", "gain"),
    "step": ("value", "time", "offset", "gain"),
    "log": LOG_KEYS,
}
_REQUIRED = {
    "none": (), "sine": ("amplitude", "frequency"), "multisine": ("amplitudes", "frequencies"),
    "ramp": ("rate",), "chirp": ("amplitude", "frequency_start", "frequency_end", "duration"),
    "step": ("value",), "log": ("file", "time", "column"),
}


@dataclass(frozen=True)
class Signal:
    """A time signal with analytic first and second derivatives.

    Parameters
    ----------
    kind : {"none", "sine", "multisine", "ramp", "chirp", "step", "log"}
        ``sine``: ``offset + amplitude sin(frequency t + phase)`` (frequency in rad/s);
        ``multisine``: a sum of such terms; ``ramp``: ``offset + rate t``; ``chirp``:
        ``offset + amplitude sin(w0 t + (w1 - w0) t^2 / (2 duration))``; ``step``:
        ``offset`` before ``time`` (default 0 s), ``offset + value`` from then on (its
        derivatives are zero: no impulse is fed forward); ``log``: a
        column of a CSV log (:mod:`fsnn_toolbox.sim.logsignal`).  Every kind takes a
        ``gain`` (default 1) and an ``offset`` (default 0): the signal is ``gain`` times
        the kind's shape plus ``offset`` (the offset is not scaled by the gain; ``none``
        with an offset is a constant).
    params : dict
        The kind's keys (see :data:`SIGNAL_KINDS` and the scenario docs), SI units.
    data : LogSignalData, optional
        The loaded samples of a ``log`` signal (filled by :meth:`from_dict`).
    """

    kind: str = "none"
    params: dict[str, Any] = field(default_factory=dict)
    data: LogSignalData | None = field(default=None, compare=False, repr=False)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def sine(cls, amplitude: float, frequency: float, phase: float = 0.0, offset: float = 0.0) -> Signal:
        """``offset + amplitude sin(frequency t + phase)``.

        Parameters
        ----------
        amplitude : float
            Amplitude (the signal's unit, e.g. rad).
        frequency : float
            Angular frequency, rad/s.
        phase : float
            Phase, rad.
        offset : float
            Constant added.

        Returns
        -------
        Signal
        """
        return cls.from_dict({"kind": "sine", "amplitude": amplitude, "frequency": frequency,
                              "phase": phase, "offset": offset})

    @classmethod
    def multisine(cls, amplitudes: Sequence[float], frequencies: Sequence[float],
                  phases: Sequence[float] | None = None, offset: float = 0.0) -> Signal:
        """A sum of sines ``offset + sum_k a_k sin(w_k t + p_k)``.

        Parameters
        ----------
        amplitudes : sequence of float
            ``a_k``.
        frequencies : sequence of float
            ``w_k``, rad/s.
        phases : sequence of float, optional
            ``p_k``, rad (default zeros).
        offset : float
            Constant added.

        Returns
        -------
        Signal
        """
        d: dict[str, Any] = {"kind": "multisine", "amplitudes": list(amplitudes),
                             "frequencies": list(frequencies), "offset": offset}
        if phases is not None:
            d["phases"] = list(phases)
        return cls.from_dict(d)

    @classmethod
    def from_dict(cls, d: dict[str, Any], where: str = "reference", base: str | Path | None = None) -> Signal:
        """Parse ``{"kind": ..., <keys>}`` (a scenario table).

        Parameters
        ----------
        d : dict
            The table.
        where : str
            Its name in messages (e.g. ``"reference"``); a ``log`` disturbance is held
            between samples, a ``log`` reference interpolated, unless ``interpolation``
            says otherwise.
        base : path-like, optional
            Folder a ``log`` signal's relative ``file`` is taken from (the scenario
            file's); default the current folder.

        Returns
        -------
        Signal

        Raises
        ------
        ConfigError
            Naming the key and the allowed values.
        """
        d = dict(d)
        kind = d.pop("kind", "none")
        if kind not in SIGNAL_KINDS:
            raise ConfigError(f"{where}.kind must be one of {list(SIGNAL_KINDS)}, got {kind!r}")
        allowed = _KEYS[kind]
        unknown = set(d) - set(allowed)
        if unknown:
            raise ConfigError(f"{where}: unknown key(s) {sorted(unknown)} for kind {kind!r}; "
                              f"allowed: {['kind', *allowed]}")
        for k in _REQUIRED[kind]:
            if k not in d:
                raise ConfigError(f"{where}.{k} is required for kind {kind!r}")
        if kind == "log":
            return cls._from_log_table(d, where, base)
        out: dict[str, Any] = {}
        for k, val in d.items():
            if k in ("amplitudes", "frequencies", "phases"):
                if not isinstance(val, (list, tuple)) or not all(_isnum(x) for x in val):
                    raise ConfigError(f"{where}.{k} must be a list of finite numbers, got {val!r}")
                out[k] = [float(x) for x in val]
            else:
                if not _isnum(val):
                    raise ConfigError(f"{where}.{k} must be a finite number, got {val!r}")
                out[k] = float(val)
        if kind == "multisine":
            n = len(out["amplitudes"])
            if n == 0 or len(out["frequencies"]) != n or len(out.get("phases", [0.0] * n)) != n:
                raise ConfigError(f"{where}: amplitudes, frequencies (and phases) must be "
                                  f"non-empty lists of one length")
        if kind == "step" and out.get("time", 0.0) < 0:
            raise ConfigError(f"{where}.time must be >= 0 (s), got {out['time']!r}")
        if kind == "chirp" and not out["duration"] > 0:
            raise ConfigError(f"{where}.duration must be > 0, got {out['duration']!r}")
        return cls(kind, out)

    @classmethod
    def _from_log_table(cls, d: dict[str, Any], where: str, base: str | Path | None) -> Signal:
        out: dict[str, Any] = {}
        for k, val in d.items():
            if k in ("gain", "cutoff", "offset"):
                if not _isnum(val) or (k == "cutoff" and not val > 0):
                    raise ConfigError(f"{where}.{k} must be a finite number{' > 0 (Hz)' if k == 'cutoff' else ''}, "
                                      f"got {val!r}")
                out[k] = float(val)
            elif k == "interpolation":
                if val not in INTERPOLATIONS:
                    raise ConfigError(f"{where}.interpolation must be one of {list(INTERPOLATIONS)}, got {val!r}")
                out[k] = val
            else:
                if not (isinstance(val, str) and val):
                    raise ConfigError(f"{where}.{k} must be a non-empty string, got {val!r}")
                out[k] = val
        path = Path(out["file"])
        if not path.is_absolute():
            path = Path(base or ".") / path
        out["file"] = os.path.realpath(path)  # (a symlink loop: the loader names it)
        out.setdefault("interpolation", "zoh" if where == "disturbance" else "linear")
        # keys that would do nothing are refused, not ignored
        if "acceleration" in out and "velocity" not in out:
            raise ConfigError(f"{where}.acceleration needs {where}.velocity (without it both derivatives "
                              "are derived from the column)")
        if out["interpolation"] == "zoh":
            idle = [k for k in ("velocity", "acceleration", "cutoff") if k in out]
            if idle:
                raise ConfigError(f"{where}.{idle[0]} does nothing for a held signal (interpolation = "
                                  "\"zoh\": its derivatives are zero); remove it or set interpolation = \"linear\"")
        if "cutoff" in out and "velocity" in out:
            raise ConfigError(f"{where}.cutoff does nothing when {where}.velocity is given (the cut-off is "
                              "for derived derivatives)")
        return cls("log", out, load_log_signal(out, where))

    @property
    def duration(self) -> float:
        """How long the signal is defined from time 0, s (``inf`` but for a ``log`` signal)."""
        return self.data.duration if self.data is not None else math.inf

    def to_dict(self) -> dict[str, Any]:
        """Scenario-table form."""
        return {"kind": self.kind, **self.params}

    # ------------------------------------------------------------------ kernel
    def kernel_params(self) -> tuple[int, np.ndarray]:
        """``(kind code, parameter vector)`` for :func:`fsnn_toolbox.sim._kernels.signal_eval`."""
        p = self.params
        off = p.get("offset", 0.0)
        g = p.get("gain", 1.0)
        if self.data is not None:  # gain and offset applied when the log was read
            return self.data.kernel_params(p["interpolation"])
        if self.kind == "none":
            return (0, np.zeros(2)) if off == 0.0 else (2, np.array([off, 0.0]))
        if self.kind == "sine":
            return 1, np.array([off, 1.0, g * p["amplitude"], p["frequency"], p.get("phase", 0.0)])
        if self.kind == "multisine":
            n = len(p["amplitudes"])
            ph = p.get("phases", [0.0] * n)
            arr = [off, float(n)]
            for a, w, f in zip(p["amplitudes"], p["frequencies"], ph):
                arr += [g * a, w, f]
            return 1, np.array(arr)
        if self.kind == "ramp":
            return 2, np.array([off, g * p["rate"]])
        if self.kind == "step":
            return 6, np.array([off, off + g * p["value"], p.get("time", 0.0)])
        return 3, np.array([off, g * p["amplitude"], p["frequency_start"], p["frequency_end"], p["duration"]])

    def evaluate(self, t: Any) -> np.ndarray:
        """Value and two derivatives at times ``t``.

        Parameters
        ----------
        t : float or array_like
            Times, s.

        Returns
        -------
        ndarray, shape (3, len(t))
            Value, first and second derivative.
        """
        from ._kernels import signal_eval

        tt = np.atleast_1d(np.asarray(t, dtype=float))
        kind, p = self.kernel_params()
        out = np.empty((3, tt.size))
        buf = np.empty(3)
        for i, ti in enumerate(tt):
            signal_eval(kind, p, float(ti), buf)
            out[:, i] = buf
        return out

    def bounds(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """Conservative ranges of the value and its two derivatives (for FSNN domains);
        a ramp's value range is ``(-inf, inf)``."""
        p = self.params
        off = p.get("offset", 0.0)
        g = abs(p.get("gain", 1.0))
        if self.data is not None:
            ld = self.data
            return tuple((float(np.min(a)), float(np.max(a)))  # type: ignore[return-value]
                         for a in (ld.values, ld.first, ld.second))
        if self.kind in ("sine", "multisine"):
            amps = p["amplitudes"] if self.kind == "multisine" else [p["amplitude"]]
            ws = p["frequencies"] if self.kind == "multisine" else [p["frequency"]]
            a0 = g * sum(abs(a) for a in amps)
            a1 = g * sum(abs(a * w) for a, w in zip(amps, ws))
            a2 = g * sum(abs(a * w * w) for a, w in zip(amps, ws))
            return (off - a0, off + a0), (-a1, a1), (-a2, a2)
        if self.kind == "chirp":
            a = g * abs(p["amplitude"])
            w = max(abs(p["frequency_start"]), abs(p["frequency_end"]))
            k = abs(p["frequency_end"] - p["frequency_start"]) / p["duration"]
            return (off - a, off + a), (-a * w, a * w), (-(a * k + a * w * w), a * k + a * w * w)
        if self.kind == "step":
            lo, hi = sorted((off, off + p.get("gain", 1.0) * p["value"]))
            return (lo, hi), (0.0, 0.0), (0.0, 0.0)
        if self.kind == "ramp":  # the value is unbounded: give FSNN domains explicitly
            r = p.get("gain", 1.0) * p["rate"]
            return (-math.inf, math.inf), (r, r), (0.0, 0.0)
        return (off, off), (0.0, 0.0), (0.0, 0.0)


def _isnum(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(float(x))
