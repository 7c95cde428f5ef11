"""Fit a log by either criterion and score the FSNN and the parametric baselines by both.

:func:`identify_log` is what ``fsnn fit`` runs: the least-squares (equation-error) FSNN of
:func:`fsnn_toolbox.model.fit_log`, the two parametric baselines fitted on the same
samples, optionally all three refined by output error (``criterion="simulation"``, see
:mod:`fsnn_toolbox.ident.oe`), and each scored one step ahead and in free-run simulation on
the estimation part and on the held-back last part.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ModelFileError, ParameterError
from ..model.metrics import FitMetrics, fit_metrics, residual_autocorrelation
from ..model.resid import ResidAnalysis, resid
from ..model.workflow import FitResult, fit_log
from ..sim.forward import forward_roles
from .oe import OEInfo, SimSeries, refine_simulation, simulation_error
from .structures import BASELINES, FSNNStructure, Structure

__all__ = ["CRITERIA", "ModelScore", "IdentResult", "identify_log", "load_series"]

#: fit criteria
CRITERIA = ("equation", "simulation")


@dataclass
class ModelScore:
    """One model's parameters and figures.

    Attributes
    ----------
    name : str
        ``FSNN``, ``Coulomb+viscous+offset`` or ``direction-dependent``.
    n_params : int
        Parameters.
    theta : list of float
        Parameters (names in ``param_names``).
    param_names, param_units : list of str
        Their names and units (``''`` unknown).
    equation : dict
        ``{"estimation": FitMetrics, "validation": FitMetrics or None}`` of the force,
        one step ahead.
    simulation : dict
        Same, of the free-run simulated position (None where it could not be computed).
    static_band : (float, float)
        ``(F(0-), F(0+))``.
    oe : OEInfo or None
        The output-error refinement (None for least squares).
    """

    name: str
    n_params: int
    theta: list[float]
    param_names: list[str]
    param_units: list[str]
    equation: dict[str, FitMetrics | None]
    simulation: dict[str, FitMetrics | None]
    static_band: tuple[float, float]
    oe: OEInfo | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        def md(d: dict[str, FitMetrics | None]) -> dict[str, Any]:
            return {k: (v.to_dict() if v is not None else None) for k, v in d.items()}

        return {"name": self.name, "n_params": self.n_params, "theta": list(self.theta),
                "param_names": self.param_names, "param_units": self.param_units,
                "equation": md(self.equation), "simulation": md(self.simulation),
                "static_band": list(self.static_band),
                "oe": self.oe.to_dict() if self.oe else None}


@dataclass
class IdentResult:
    """:func:`identify_log`'s result.

    Attributes
    ----------
    fit : FitResult
        The FSNN (refined weights when ``criterion="simulation"``) with its one-step
        metrics and its model file document (with an ``identification`` section).
    criterion : str
        ``"equation"`` or ``"simulation"``.
    models : list of ModelScore
        The FSNN first, then the baselines.
    units : dict
        ``force``, ``position``, ``velocity``, ``acceleration`` units (``''`` unknown).
    resid_equation : ResidAnalysis
        Of the FSNN's one-step residual on the estimation part (input: the velocity).
    resid_simulation : ResidAnalysis or None
        Of its simulated-position error on the held-back part (input: the drive).
    note : str
        Why the simulation figures are missing, when they are.
    """

    fit: FitResult
    criterion: str
    models: list[ModelScore]
    units: dict[str, str]
    resid_equation: ResidAnalysis
    resid_simulation: ResidAnalysis | None = None
    note: str = ""

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model file (atomically).

        Parameters
        ----------
        path : path-like
            Destination.
        """
        self.fit.save(path)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: the fit's, plus ``criterion``, ``models``, ``resid``."""
        d = self.fit.to_dict()
        d["criterion"] = self.criterion
        d["models"] = [m.to_dict() for m in self.models]
        d["quantity_units"] = dict(self.units)
        d["resid"] = {"equation": self.resid_equation.to_dict(),
                      "simulation": self.resid_simulation.to_dict() if self.resid_simulation else None}
        d["simulation_note"] = self.note or None
        return d


def load_series(ds_like: Any, spec: dict[str, Any], path: str | os.PathLike[str], drive: str,
                *, edge: int | None = None) -> tuple[SimSeries, Any]:
    """Load a log at its own sample rate for simulation (the fit's filter, no decimation).

    Parameters
    ----------
    ds_like : type
        :class:`~fsnn_toolbox.data.Dataset` (passed to avoid a module-level import).
    spec : dict
        The fit's load spec (time, position, cutoff, ...).
    path : path-like
        The log.
    drive : str
        Drive column.
    edge : int, optional
        Rows dropped at each end (default the spec's).

    Returns
    -------
    (SimSeries, Dataset)
    """
    over: dict[str, Any] = {"columns": [drive], "decimate": 1, "must_vary": ()}
    if edge is not None:
        over["edge"] = edge
    ds = ds_like.load_like(spec, path, **over)
    time, pos = spec["time"], spec["position"]
    series = SimSeries(np.array(ds.column(time)), np.array(ds.column(pos)),
                       np.array(ds.column("velocity")), np.array(ds.column(drive)))
    return series, ds


def _scales(R: np.ndarray, f: np.ndarray) -> np.ndarray:
    rms_f = float(np.sqrt(np.mean(f * f))) or 1.0
    rms_r = np.sqrt(np.mean(R * R, axis=0))
    return np.where(rms_r > 0, rms_f / np.where(rms_r > 0, rms_r, 1.0), rms_f)


def _check_plant(kw: dict[str, Any]) -> None:
    """Refuse, before fitting, a structure the simulation criterion cannot simulate."""
    from ..data.units import infer_units

    if not (kw.get("time") and kw.get("position")):
        raise ParameterError("--criterion simulation needs --time and --position (the simulated "
                             "output is the position)")
    linear = list(kw.get("linear") or ())
    inputs = list(kw.get("inputs") or ())
    units = infer_units(inputs + linear, kw.get("units"))
    roles = forward_roles(inputs + linear, units, position=kw.get("position"))
    if not any(roles.get(c) == "acceleration" for c in linear):
        raise ParameterError("--criterion simulation needs the acceleration as a linear term "
                             "(--linear acceleration): its coefficient is the mass or inertia")
    bad = [c for c in inputs if roles.get(c) not in ("velocity", "position")]
    if bad:
        raise ParameterError(f"--criterion simulation: basis input {bad[0]!r} is neither the velocity "
                             "nor the position, so the forward model cannot compute it")


def identify_log(path: str | os.PathLike[str], *, criterion: str = "equation",
                 baselines: bool = True, oe_window: float | None = None, oe_windows: int | None = None,
                 oe_ridge: float = 1e-2, oe_max_nfev: int = 60, substeps: int = 1,
                 **fit_kwargs: Any) -> IdentResult:
    """Fit an FSNN to a log by the equation or the simulation error, beside the baselines.

    Parameters
    ----------
    path : path-like
        The CSV log.
    criterion : {"equation", "simulation"}
        ``equation``: least squares (or the delta rule) of the one-step force;
        ``simulation``: that, refined by output error over truncated windows (needs
        ``time`` and ``position``, an acceleration term and a velocity input).
    baselines : bool
        Also fit and score the parametric baselines.
    oe_window : float, optional
        Window length (s) of the truncated simulation error.  Default: the duration of the
        held-back part (the horizon the validation judges a free run on), or a quarter of
        the estimation part when nothing is held back.
    oe_windows : int, optional
        Number of windows instead (the estimation part cut into that many).
    oe_ridge : float
        Regularisation towards the least-squares solution (see :mod:`.oe`).
    oe_max_nfev : int
        Most criterion evaluations per model.
    substeps : int
        RK4 sub-steps per sample interval in the simulations.
    **fit_kwargs
        :func:`fsnn_toolbox.model.fit_log` arguments (``target``, ``inputs``, ``linear``,
        ``time``, ``position``, ...).

    Returns
    -------
    IdentResult

    Raises
    ------
    ParameterError
        ``criterion="simulation"`` on a structure or log that cannot be simulated.
    """
    from ..data import Dataset
    from ..model.modelfile import model_to_dict

    if criterion not in CRITERIA:
        raise ParameterError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    if criterion == "simulation":
        _check_plant(fit_kwargs)
        if fit_kwargs.get("stick_band") is not None:
            raise ParameterError("stick_band='events' pins the curve's one-sided limits by least "
                                 "squares; the simulation criterion's refinement would move them "
                                 "(use one or the other)")
    res = fit_log(path, **fit_kwargs)
    ds = res.dataset
    target = res.target
    time, position = fit_kwargs.get("time"), fit_kwargs.get("position")
    units = ds.units
    roles = forward_roles(res.columns, units, position=position)
    vel = next((c for c in res.columns if roles.get(c) == "velocity"), None)
    acc = next((c for c in res.linear if roles.get(c) == "acceleration"), None)
    fu = units.get(target, "")
    qunits = {"force": fu, "position": units.get(position, "") if position else "",
              "velocity": units.get(vel, "") if vel else "",
              "acceleration": units.get(acc, "") if acc else ""}
    valid_fraction = float(fit_kwargs.get("valid_fraction", 0.2))
    est, val = ds.split(valid_fraction)

    note = ""
    can_sim = True
    try:
        fsnn = FSNNStructure(res.model, res.columns, roles)
    except (ModelFileError, ParameterError) as exc:  # the structure is not a plant: say why
        can_sim, note = False, str(exc)
        fsnn = None
    if can_sim and not (time and position):
        can_sim, note = False, "simulation figures need --time and --position"
    if criterion == "simulation" and not can_sim:
        raise ParameterError(f"--criterion simulation: {note}")

    structs: list[tuple[Structure | None, str]] = [(fsnn, "FSNN")]
    if baselines and vel is not None and acc is not None:
        for cls in BASELINES:
            b = cls()
            b.fit_lstsq(est.column(vel), est.column(acc), est.column(target))
            structs.append((b, b.name))

    series_est = series_val = None
    if can_sim:
        spec = ds.spec()
        series, sds = load_series(Dataset, spec, path, target)
        t_split = float(val.column(str(time))[0]) if len(val) else math.inf
        k = int(np.searchsorted(series.time, t_split))
        series_est, series_val = series.part(0, k), series.part(k, len(series))

    Xe = est.matrix(res.columns)
    ye = est.column(target)
    models: list[ModelScore] = []
    for st, name in structs:
        oe = None
        if st is None:
            continue
        if isinstance(st, FSNNStructure):
            R = st.regressors(None, None, Xe)
        else:
            assert vel is not None and acc is not None  # baselines exist only then
            R = st.regressors(est.column(vel), est.column(acc))
        if criterion == "simulation" and series_est is not None and series_val is not None:
            win = oe_window
            if win is None and oe_windows is None and len(series_val) > 1:
                win = float(series_val.time[-1] - series_val.time[0])
            cons = getattr(st.estimator, "constraints_", None) if isinstance(st, FSNNStructure) else None
            theta, oe = refine_simulation(st, series_est, scales=_scales(R, ye), window=win,
                                          n_windows=oe_windows or 4, ridge=oe_ridge, substeps=substeps,
                                          max_nfev=oe_max_nfev, constraints=cons)
            st.theta = theta
        def one_step(part: Any, st: Structure = st) -> FitMetrics:
            if isinstance(st, FSNNStructure):
                return fit_metrics(part.column(target), st.predict(None, None, part.matrix(res.columns)))
            assert vel is not None and acc is not None
            return fit_metrics(part.column(target), st.predict(part.column(vel), part.column(acc)))

        eq = {"estimation": one_step(est), "validation": one_step(val) if len(val) else None}
        sim: dict[str, FitMetrics | None] = {"estimation": None, "validation": None}
        band = (math.nan, math.nan)
        try:
            # a structure whose acceleration coefficient is not a positive mass is no plant:
            # it keeps its one-step figures and scores nothing by simulation
            fm = st.forward() if can_sim and series_est is not None and series_val is not None else None
        except ParameterError:
            fm = None
        if fm is not None and series_est is not None and series_val is not None:
            band = fm.static_band(float(series_est.position[0]))
            for part_name, part in (("estimation", series_est), ("validation", series_val)):
                if len(part) >= 2:
                    try:
                        sim[part_name] = simulation_error(st, part, substeps=substeps)[0]
                    except Exception:  # noqa: BLE001 - a model that blows up scores nothing
                        sim[part_name] = None
        names = st.param_names()
        models.append(ModelScore(name=name, n_params=len(st.theta), theta=[float(x) for x in st.theta],
                                 param_names=names,
                                 param_units=st.param_units(fu, qunits["velocity"], qunits["acceleration"]),
                                 equation=eq, simulation=sim, static_band=band, oe=oe))

    # the FSNN's refined weights into the estimator and its figures into the fit result
    if fsnn is not None and criterion == "simulation":
        res.model.weights_ = np.array(fsnn.theta, dtype=float)
        m_est = models[0].equation["estimation"]
        assert m_est is not None
        m_val = models[0].equation["validation"]
        res = dataclasses.replace(res, estimation=m_est, validation=m_val,
                                  residual_acf=residual_autocorrelation(ye - res.model.predict(Xe)))
    res_e = ye - res.model.predict(Xe)
    r_eq = resid(res_e, Xe[:, 0], input_name=res.inputs[0])
    r_sim = None
    if can_sim and series_val is not None and len(series_val) > 3 and fsnn is not None:
        try:
            _, qs = simulation_error(fsnn, series_val, substeps=substeps)
            r_sim = resid(series_val.position - qs, series_val.drive, input_name=target)
        except Exception:  # noqa: BLE001
            r_sim = None

    ident = {
        "criterion": criterion,
        "quantity_units": qunits,
        "simulation": ({"time": time, "position": position, "drive": target, "substeps": substeps,
                        "valid_start_time": float(series_val.time[0]) if series_val is not None and len(series_val) else None}
                       if can_sim else None),
        "oe": {"window": oe_window, "n_windows": oe_windows, "ridge": oe_ridge} if criterion == "simulation" else None,
        "models": [m.to_dict() for m in models],
    }
    doc = res.document
    metrics = {**(doc.get("metrics") or {}), "estimation": res.estimation.to_dict(),
               "validation": res.validation.to_dict() if res.validation else None}
    new_doc = model_to_dict(res.model, target=target, units=dict(doc.get("units") or {}), metrics=metrics,
                            data=doc.get("data"), axis=doc.get("axis"), identification=ident,
                            stick_band=doc.get("stick_band"))
    res = dataclasses.replace(res, document=new_doc)
    return IdentResult(fit=res, criterion=criterion, models=models, units=qunits,
                       resid_equation=r_eq, resid_simulation=r_sim, note=note)
