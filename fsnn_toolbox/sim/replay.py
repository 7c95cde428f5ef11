"""Replay validation: the logged run's own loop, simulated, against what the machine measured.

A scenario's ``[replay]`` table names the measured columns of a log — ``force`` (the
drive's force or torque) and/or ``position`` — with ``file`` and ``time`` (defaults: the
reference's ``file`` and ``time``, for the usual case where the reference comes from the
same log).  Run time 0 is the log's first time stamp, as for logged signals.  After the run,
:func:`replay_compare` reads the measured columns, interpolates them (linearly) at the log
instants of the simulation and compares them with the simulated **applied drive** and
position ``q``.

The applied drive is what the measured force is: the controller's output ``tau`` plus,
when ``includes_disturbance = true``, the disturbance that enters the drive (a logged or
injected force: the ``[disturbance]`` signal less its ``offset``, which stands for a
force on the plant side, such as a model's constant friction offset).  The default is
``true`` when the disturbance is a log (the drive logs the pulses it injects), ``false``
otherwise (a disturbance that acts on the plant, not through the drive).

* ``rms``: root-mean-square error; ``rel_error_pct``: ``100 ||sim - measured|| /
  ||measured||`` (the EMPS benchmark's relative error); ``max_abs``;
* ``per_direction``: the same figures over the samples where the reference moves in the
  positive direction, in the negative direction, and where it is at rest
  (``|q_d'| <= 1 %`` of its largest value).

The replay's CSV (``fsnn simulate --out``) holds ``force_sim`` (the applied drive scored),
``force_controller`` and ``force_disturbance`` (its two parts), so every printed figure can
be recomputed from the file.

``skip`` (s, default 0) leaves out the start of the run (the initial transient); a skip
that leaves no sample is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError

__all__ = ["ReplaySpec", "REPLAY_KEYS", "replay_compare", "error_figures"]

#: keys of the ``[replay]`` table
REPLAY_KEYS = ("file", "time", "force", "position", "skip", "includes_disturbance")
#: share of the reference's largest speed under which it counts as at rest
REST_FRACTION = 0.01


@dataclass(frozen=True)
class ReplaySpec:
    """The measured columns a run is compared with.

    Parameters
    ----------
    file : str
        The log (a path, already resolved against the scenario's folder).
    time : str
        Its time column.
    force, position : str or None
        Measured force/torque and position columns (at least one).
    skip : float
        Seconds at the start of the run left out of the figures.
    includes_disturbance : bool
        Whether the measured force includes the disturbance (less its offset): the
        simulated force scored is then ``tau + d - offset``, else ``tau``.
    """

    file: str
    time: str
    force: str | None = None
    position: str | None = None
    skip: float = 0.0
    includes_disturbance: bool = False
    #: whether the table gave includes_disturbance (else it follows the disturbance kind)
    includes_given: bool = field(default=False, compare=False)

    @classmethod
    def from_dict(cls, t: Any, reference: dict[str, Any], base: Path | None, *,
                  disturbance_kind: str = "none") -> ReplaySpec:
        """Parse a ``[replay]`` table.

        Parameters
        ----------
        t : dict
            The table.
        reference : dict
            The scenario's reference parameters (``file``/``time`` defaults).
        base : Path or None
            The scenario's folder (relative ``file`` paths).
        disturbance_kind : str
            The scenario's ``[disturbance] kind`` (``includes_disturbance`` defaults to
            true for ``"log"``).

        Returns
        -------
        ReplaySpec

        Raises
        ------
        ConfigError
            An unknown key, a missing column name or a bad value (message starts with
            ``replay``; the caller adds the scenario).
        """
        if not isinstance(t, dict):
            raise ConfigError("[replay] must be a table")
        unknown = set(t) - set(REPLAY_KEYS)
        if unknown:
            raise ConfigError(f"unknown key(s) {sorted(f'replay.{k}' for k in unknown)}; allowed in "
                              f"[replay]: {list(REPLAY_KEYS)}")
        for k in ("file", "time", "force", "position"):
            if k in t and not isinstance(t[k], str):
                raise ConfigError(f"replay.{k} must be a string, got {t[k]!r}")
        if not t.get("force") and not t.get("position"):
            raise ConfigError("[replay] needs force and/or position: the measured column(s) to compare with")
        file = t.get("file") or reference.get("file")
        time = t.get("time") or reference.get("time")
        if not file or not time:
            raise ConfigError("replay.file and replay.time are required (the reference is not a log)")
        p = Path(file)
        if "file" in t and not p.is_absolute() and base is not None:
            p = base / p
        skip = t.get("skip", 0.0)
        if isinstance(skip, bool) or not isinstance(skip, (int, float)) or not (math.isfinite(skip) and skip >= 0):
            raise ConfigError(f"replay.skip must be a number >= 0 (s), got {skip!r}")
        inc = t.get("includes_disturbance", disturbance_kind == "log")
        if not isinstance(inc, bool):
            raise ConfigError(f"replay.includes_disturbance must be true or false, got {inc!r}")
        if "includes_disturbance" in t and not t.get("force"):
            raise ConfigError("replay.includes_disturbance is about the force: give replay.force, "
                              "or leave includes_disturbance out")
        if inc and disturbance_kind == "none" and "includes_disturbance" in t:
            raise ConfigError("replay.includes_disturbance = true, but the scenario has no "
                              "[disturbance]")
        return cls(str(p), str(time), t.get("force"), t.get("position"), float(skip), inc,
                   "includes_disturbance" in t)

    def to_dict(self) -> dict[str, Any]:
        """Scenario-table form."""
        d: dict[str, Any] = {"file": self.file, "time": self.time, "skip": self.skip}
        if self.includes_given:
            d["includes_disturbance"] = self.includes_disturbance
        for k in ("force", "position"):
            if getattr(self, k):
                d[k] = getattr(self, k)
        return d

    def measured(self, column: str, t: np.ndarray) -> np.ndarray:
        """The measured column at the run times ``t`` (run time 0 = the log's first stamp).

        Parameters
        ----------
        column : str
            The log column.
        t : ndarray
            Run times, s.

        Returns
        -------
        ndarray
        """
        from .logsignal import load_log_signal

        data = load_log_signal({"file": self.file, "time": self.time, "column": column,
                                "interpolation": "zoh"}, "replay")
        tu = data.dt * np.arange(data.values.size)
        if t.size and t[-1] > tu[-1] * (1 + 1e-9) + 1e-12:
            raise ConfigError(f"replay.file {self.file}: the log ({tu[-1]:g} s) is shorter than the run "
                              f"({t[-1]:g} s)")
        return np.interp(t, tu, data.values)


def error_figures(sim: np.ndarray, meas: np.ndarray) -> dict[str, Any]:
    """RMS, relative and largest error of ``sim`` against ``meas``.

    Parameters
    ----------
    sim, meas : ndarray
        Simulated and measured values at the same instants.

    Returns
    -------
    dict
        ``n, rms, rel_error_pct, max_abs, rms_measured``.
    """
    e = sim - meas
    n = int(e.size)
    if n == 0:
        return {"n": 0, "rms": math.nan, "rel_error_pct": math.nan, "max_abs": math.nan, "rms_measured": math.nan}
    nm = float(np.linalg.norm(meas))
    return {"n": n, "rms": float(np.sqrt(np.mean(e * e))),
            "rel_error_pct": 100.0 * float(np.linalg.norm(e)) / nm if nm > 0 else math.nan,
            "max_abs": float(np.max(np.abs(e))), "rms_measured": float(np.sqrt(np.mean(meas * meas)))}


def replay_compare(result: Any, spec: ReplaySpec, *,
                   disturbance_offset: float = 0.0) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Compare a finished run with the measured columns of its log.

    Parameters
    ----------
    result : SimulationResult
        The run.
    spec : ReplaySpec
        What to compare with.
    disturbance_offset : float
        The ``[disturbance] offset`` (a plant-side force, left out of the applied drive).

    Returns
    -------
    (dict, dict)
        The figures (per signal: :func:`error_figures` overall and ``per_direction``;
        the force's also ``includes_disturbance``) and the signals on the run's log grid
        (``t``, ``force_sim`` (the applied drive), ``force_controller``,
        ``force_disturbance``, ``force_measured``, ``q_sim``, ``q_measured`` as available).

    Raises
    ------
    ConfigError
        ``skip`` leaves no sample of the run.
    """
    t = np.asarray(result["t"])
    keep = t >= spec.skip - 1e-12
    if not keep.any():
        raise ConfigError(f"replay.skip = {spec.skip:g} s leaves no sample of the run "
                          f"({t[-1] if t.size else 0.0:g} s long)")
    qd = np.asarray(result["q_d_dot"])
    vmax = float(np.max(np.abs(qd))) if qd.size else 0.0
    th = REST_FRACTION * vmax
    masks = {"positive": qd > th, "negative": qd < -th, "rest": np.abs(qd) <= th}
    out: dict[str, Any] = {"file": spec.file, "skip_s": spec.skip, "rest_threshold": th}
    sig: dict[str, np.ndarray] = {"t": t}
    for what, col in (("force", spec.force), ("position", spec.position)):
        if not col:
            continue
        meas = spec.measured(col, t)
        if what == "force":
            tau = np.asarray(result["tau"], dtype=float)
            dist = (np.asarray(result["disturbance"], dtype=float) - disturbance_offset
                    if spec.includes_disturbance else np.zeros_like(tau))
            sim = tau + dist
            sig["force_sim"] = sim
            sig["force_controller"] = tau
            sig["force_disturbance"] = dist
            sig["force_measured"] = meas
        else:
            sim = np.asarray(result["q"], dtype=float)
            sig["q_sim"] = sim
            sig["q_measured"] = meas
        fig = error_figures(sim[keep], meas[keep])
        fig["column"] = col
        if what == "force":
            fig["includes_disturbance"] = spec.includes_disturbance
        fig["per_direction"] = {k: error_figures(sim[keep & m], meas[keep & m]) for k, m in masks.items()}
        out[what] = fig
    return out, sig
