"""``fsnn compare``: a model file's simulated (or one-step predicted) output against a log.

``simulation`` (default): the model's forward dynamics
(:class:`~fsnn_toolbox.sim.forward.ForwardModel`: mass from the acceleration coefficient,
damping from a velocity one, friction from the FSNN with its set-valued static band at rest)
driven by the logged drive from the log's first position and velocity (the velocity derived
as the fit derived it), sub-stepped at the log's sample time, against the logged position.
The figures are MATLAB ``compare``'s: RMSE, FIT ``100 (1 - ||y - y_hat|| / ||y - mean y||)``,
max error; ``skip`` leaves the first samples out.  The parametric baselines recorded in
the model file are simulated beside it.

``prediction``: the one-step (equation-error) score of ``fsnn predict``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import DatasetError, ModelFileError, ParameterError, SimulationError
from ..model.metrics import FitMetrics, fit_metrics
from ..model.resid import ResidAnalysis, resid

__all__ = ["MODES", "CompareResult", "compare_log", "baselines_from_file", "outside_share"]

#: compare modes
MODES = ("simulation", "prediction")


@dataclass
class CompareResult:
    """Measured against simulated (or predicted) output.

    Attributes
    ----------
    mode : str
        ``simulation`` or ``prediction``.
    metrics : FitMetrics
        Of the compared output (position in simulation, target in prediction), on the
        samples after ``skip``.
    skip : int
        Leading samples left out of the figures.
    n_rows : int
        Rows of the log compared.
    output : str
        The compared column.
    drive : str or None
        The drive column (simulation).
    units : dict
        ``output``, ``drive``, ``time`` units (``''`` unknown).
    frame : pandas.DataFrame
        The loaded log with ``simulated_position`` and ``simulated_velocity`` (simulation)
        or ``prediction``.
    baselines : dict
        Baseline name -> FitMetrics (simulation mode, when the model file has them).
    resid : ResidAnalysis or None
        Residual analysis of the output error (input: the drive, or the first model input).
    static_band : (float, float) or None
        ``(F(0-), F(0+))`` of the model at the initial position (simulation).
    axis : str or None
        The model's axis kind.
    outside_domain : dict
        Share of samples whose basis input lay outside the model's domain (where the model
        holds its edge value, see :func:`outside_share`): ``logged`` (the log's own inputs) and,
        in simulation, ``simulated`` (the simulated velocity).
    """

    mode: str
    metrics: FitMetrics
    skip: int
    n_rows: int
    output: str
    drive: str | None
    units: dict[str, str]
    frame: Any
    baselines: dict[str, FitMetrics | None] = field(default_factory=dict)
    resid: ResidAnalysis | None = None
    static_band: tuple[float, float] | None = None
    axis: str | None = None
    outside_domain: dict[str, float] = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        """The time column (or the row number when there is none)."""
        return np.asarray(self.frame.iloc[:, 0]) if self.frame.shape[1] else np.arange(self.n_rows)

    def to_dict(self) -> dict[str, Any]:
        """What ``fsnn compare --json`` prints."""
        m = self.metrics
        return {
            "mode": self.mode, "output": self.output, "drive": self.drive,
            "rmse": m.rmse, "fit_percent": m.fit_percent, "max_abs_error": m.max_abs_error,
            "skip": self.skip, "n_rows": self.n_rows, "n_compared": m.n,
            "units": dict(self.units), "axis": self.axis,
            "static_band": list(self.static_band) if self.static_band else None,
            "baselines": {k: (None if v is None else {"rmse": v.rmse, "fit_percent": v.fit_percent,
                                                      "max_abs_error": v.max_abs_error})
                          for k, v in self.baselines.items()},
            "resid": self.resid.to_dict() if self.resid else None,
            "outside_domain_fraction": dict(self.outside_domain),
        }


def outside_share(basis: Any, X: np.ndarray) -> float:
    """Share of rows of ``X`` (basis inputs first) outside the basis domain.

    Outside its domain an FSNN holds its edge value (its inputs are clipped there, in
    ``predict``, the model plant, the closed-loop kernels and the exported C alike).

    Parameters
    ----------
    basis : FourierBasis
    X : ndarray, shape (n, >= n_inputs)

    Returns
    -------
    float
    """
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    if X.shape[0] == 0:
        return 0.0
    Xb = X[:, : basis.n_inputs]
    lo = np.array([d[0] for d in basis.domain])
    hi = np.array([d[1] for d in basis.domain])
    return float(np.mean(np.any((Xb < lo) | (Xb > hi), axis=1)))


def baselines_from_file(identification: dict[str, Any]) -> list[Any]:
    """The parametric baselines recorded in a model file's ``identification`` section.

    Parameters
    ----------
    identification : dict
        :attr:`SavedModel.identification`.

    Returns
    -------
    list of Structure
    """
    from .structures import BASELINES

    by_name = {cls().name: cls for cls in BASELINES}
    out = []
    for m in identification.get("models") or []:
        if not isinstance(m, dict):
            continue
        cls = by_name.get(str(m.get("name")))
        if cls is None:
            continue
        try:
            theta = np.asarray(m.get("theta"), dtype=float)
        except (TypeError, ValueError):
            raise ModelFileError(f"identification model {m.get('name')!r}: 'theta' is not a list of numbers") from None
        s = cls(theta)
        if theta.shape != (len(s.param_names()),) or not np.all(np.isfinite(theta)):
            raise ModelFileError(f"identification model {m.get('name')!r}: 'theta' must hold "
                                 f"{len(s.param_names())} finite numbers")
        out.append(s)
    return out


def _check_skip(skip: Any, n: int, label: str) -> int:
    if isinstance(skip, bool) or not isinstance(skip, (int, np.integer)) or skip < 0:
        raise ParameterError(f"--skip must be an int >= 0, got {skip!r}")
    if skip >= n - 1:
        raise ParameterError(f"--skip {skip} leaves fewer than 2 of the {n} rows of {label}")
    return int(skip)


def compare_log(model: Any, path: str | os.PathLike[str], *, mode: str = "simulation",
                drive: str | None = None, time: str | None = None, position: str | None = None,
                skip: int = 0, substeps: int = 1, baselines: bool = True) -> CompareResult:
    """Compare a model file's output with a log, by simulation or one-step prediction.

    Parameters
    ----------
    model : path-like or SavedModel
        A model file from ``fsnn fit``.
    path : path-like
        The CSV log.
    mode : {"simulation", "prediction"}
        Free-run simulation of the position, or the one-step force.
    drive : str, optional
        Drive column (force/torque); default the model's target column.
    time, position : str, optional
        Time and position columns; default those recorded in the model file.
    skip : int
        Leading samples left out of the figures.
    substeps : int
        RK4 sub-steps per sample interval.
    baselines : bool
        Simulate the model file's parametric baselines too.

    Returns
    -------
    CompareResult

    Raises
    ------
    DatasetError
        The log lacks a needed column.
    ModelFileError
        The model cannot be simulated (no acceleration term, inputs not the velocity).
    SimulationError
        The simulation became non-finite.
    """
    from ..data import Dataset, read_header
    from ..data.units import axis_kind
    from ..model.modelfile import SavedModel, load_model
    from ..model.workflow import predict_log
    from ..sim.forward import ForwardModel, forward_roles

    if mode not in MODES:
        raise ParameterError(f"mode must be one of {MODES}, got {mode!r}")
    saved = model if isinstance(model, SavedModel) else load_model(model)
    label = os.fspath(path)
    header = read_header(path)
    if mode == "prediction":
        pr = predict_log(saved, path)
        if pr.metrics is None:
            raise DatasetError(f"{label}: no column {saved.target!r} (the model's target), "
                               "needed to score the one-step prediction")
        tgt = str(saved.target)
        y = np.asarray(pr.frame[tgt])
        sk = _check_skip(skip, len(y), label)
        m = fit_metrics(y[sk:], np.asarray(pr.frame["prediction"])[sk:])
        inp = saved.inputs[0]
        r = resid(y[sk:] - np.asarray(pr.frame["prediction"])[sk:],
                  np.asarray(pr.frame[inp])[sk:], input_name=inp) if len(y) - sk > 3 else None
        return CompareResult(mode=mode, metrics=m, skip=sk, n_rows=len(y), output=tgt, drive=None,
                             units={"output": saved.units.get(tgt, "")}, frame=pr.frame, resid=r,
                             axis=saved.axis, outside_domain={"logged": pr.outside_domain_fraction})

    spec = dict(saved.data.get("spec") or {})
    time = time or spec.get("time")
    position = position or spec.get("position")
    drive = drive or saved.target
    if not time:
        raise ParameterError("compare needs the time column (--time): the model file records none")
    if not position:
        raise ParameterError("compare needs the position column (--position): the model file records none")
    if not drive:
        raise ParameterError("compare needs the drive column (--drive): the model file records no target")
    for col, what in ((time, "the time"), (position, "the position"), (drive, "the drive; pass --drive COL")):
        if col not in header:
            raise DatasetError(f"{label}: no column {col!r} ({what}); the columns are: {', '.join(header)}")
    roles = forward_roles(saved.columns, saved.units, position=spec.get("position"))
    derived = {"velocity", "acceleration"}
    for c in saved.inputs:
        if c not in derived and c not in header:
            raise DatasetError(f"{label}: no column {c!r}, an input of the model")
    fm = ForwardModel.from_estimator(saved.estimator, saved.columns, roles)
    units_given = {k: v for k, v in (spec.get("units") or {}).items() if k in (time, position, drive)}
    lspec = {k: spec[k] for k in ("cutoff", "filter_order") if spec.get(k) is not None}
    ds = Dataset.load_like({**lspec, "time": time, "position": position, "units": units_given}, path,
                           columns=[drive], edge=0, decimate=1, must_vary=())
    t = np.asarray(ds.column(time))
    q = np.asarray(ds.column(position))
    v = np.asarray(ds.column("velocity"))
    u = np.asarray(ds.column(drive))
    n = len(t)
    sk = _check_skip(skip, n, label)
    sim = fm.simulate(t, u, float(q[0]), float(v[0]), substeps=substeps, raise_on_error=False)
    if not sim.ok:
        raise SimulationError(f"{label}: the model's simulation became non-finite at line "
                              f"{sim.index + 2} (t = {t[sim.index]:.6g} s): the fitted plant is unstable "
                              "on this drive")
    m = fit_metrics(q[sk:], sim.position[sk:])
    if not math.isfinite(m.rmse):
        raise SimulationError(f"{label}: the compared position has non-finite values")
    base: dict[str, FitMetrics | None] = {}
    if baselines:
        for b in baselines_from_file(saved.identification):
            try:
                rb = b.forward().simulate(t, u, float(q[0]), float(v[0]), substeps=substeps, raise_on_error=False)
            except ParameterError:  # its acceleration coefficient is no positive mass: no plant
                base[b.name] = None
                continue
            base[b.name] = fit_metrics(q[sk:], rb.position[sk:]) if rb.ok else None
    frame = ds.to_frame()
    frame["simulated_position"] = sim.position
    frame["simulated_velocity"] = sim.velocity
    r = resid(q[sk:] - sim.position[sk:], u[sk:], input_name=drive) if n - sk > 3 else None
    pu = ds.units.get(position, "")
    units = {"output": pu, "drive": ds.units.get(drive, ""), "time": ds.units.get(time, "s"),
             "velocity": ds.units.get("velocity", "")}
    axis = saved.axis or axis_kind(ds.units, position, drive)
    basis = saved.estimator.basis_
    vin = [c for c in saved.inputs if roles.get(c) == "velocity"]
    outside = {}
    if basis.n_inputs == 1 and vin:
        outside = {"logged": outside_share(basis, v), "simulated": outside_share(basis, sim.velocity)}
    return CompareResult(mode=mode, metrics=m, skip=sk, n_rows=n, output=position, drive=drive,
                         units=units, frame=frame, baselines=base, resid=r,
                         static_band=fm.static_band(float(q[0])), axis=axis, outside_domain=outside)
