"""Simulation error and output-error fitting over truncated windows.

The simulation error of a structure on a part of a log is its forward model
(:class:`~fsnn_toolbox.sim.forward.ForwardModel`) driven by the logged force from the
logged initial state, against the logged position.  Output-error fitting minimises it.

Over a long run an integrating plant drifts: a small force bias becomes a position error
growing with time, the criterion is dominated by the end of the run and has many local
minima.  As Forgione & Piga ("dynoNet", 2021) do, the fit therefore minimises the
*truncated* simulation error: the estimation part is cut into windows, each simulated from
the measured position and (derived) velocity at its start, and the squared position errors
of all windows are summed.  It starts from the equation-error (least-squares) solution and
is regularised towards it,

    ``J(theta) = mean_w,k (q_sim - q)^2 / var(q) + ridge / p * sum_i ((theta_i - theta0_i) / s_i)^2``

with ``s_i = rms(f) / rms(R_i)`` (``R_i`` the i-th regressor of the one-step model): a
change of ``s_i`` in ``theta_i`` moves the one-step force by about its RMS, so the
penalty is unit-free and the same for 2 or 10 harmonics.  The minimiser is SciPy's
trust-region reflective least squares with a forward-difference Jacobian; each column costs
one parallel run of all windows in the numba kernel (see ``benchmarks/bench_emps.py`` for
the measured cost against CasADi).

Under shape constraints (``G theta >= h``, ``E theta = e`` of a shaped FSNN, see
:mod:`fsnn_toolbox.model.shape`) the minimiser is a Levenberg-Marquardt method whose every
step is the constrained linear least-squares problem of the linearised criterion, solved as
a QP (:func:`~fsnn_toolbox.model.shape.solve_shaped_lstsq`), so every iterate keeps the
shape: the refinement cannot buy a smaller simulation error with a curve that feeds energy in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..model.metrics import FitMetrics, fit_metrics
from .structures import Structure

__all__ = ["SimSeries", "windows", "simulation_error", "refine_simulation", "OEInfo"]


@dataclass(frozen=True)
class SimSeries:
    """A log at its own sample rate, for simulation.

    Attributes
    ----------
    time, position, velocity, drive : ndarray
        Time (s), measured position, derived (or logged) velocity, drive force or torque.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    drive: np.ndarray

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def part(self, start: int, stop: int) -> SimSeries:
        """Rows ``start:stop``.

        Parameters
        ----------
        start, stop : int
            Row bounds.

        Returns
        -------
        SimSeries
        """
        return SimSeries(self.time[start:stop], self.position[start:stop],
                         self.velocity[start:stop], self.drive[start:stop])


def windows(n: int, length: int) -> tuple[np.ndarray, np.ndarray]:
    """Cut ``n`` samples into consecutive windows of ``length`` samples (the last one
    takes the remainder when it is at least half a window, else joins the previous one).

    Parameters
    ----------
    n, length : int
        Samples and window length (>= 2).

    Returns
    -------
    (ndarray, ndarray)
        Start and stop indices.
    """
    length = max(2, min(int(length), n))
    starts = list(range(0, n, length))
    if len(starts) > 1 and n - starts[-1] < length // 2:
        starts.pop()
    stops = starts[1:] + [n]
    return np.array(starts, dtype=np.int64), np.array(stops, dtype=np.int64)


def simulation_error(structure: Structure, series: SimSeries, *, skip: int = 0, substeps: int = 1,
                     theta: np.ndarray | None = None) -> tuple[FitMetrics, np.ndarray]:
    """Free-run simulation over the whole ``series`` from its first sample, and its metrics.

    Parameters
    ----------
    structure : Structure
        The model.
    series : SimSeries
        Log part.
    skip : int
        Leading samples left out of the metrics.
    substeps : int
        RK4 sub-steps per sample interval.
    theta : ndarray, optional
        Parameters (default the structure's).

    Returns
    -------
    (FitMetrics, ndarray)
        Metrics of the position and the simulated position.

    Raises
    ------
    SimulationError
        The simulation became non-finite.
    """
    fm = structure.forward(theta)
    res = fm.simulate(series.time, series.drive, float(series.position[0]),
                      float(series.velocity[0]), substeps=substeps)
    return fit_metrics(series.position[skip:], res.position[skip:]), res.position


@dataclass(frozen=True)
class OEInfo:
    """What an output-error refinement did.

    Attributes
    ----------
    n_windows, window_samples : int
        Windows and their length.
    ridge : float
        Regularisation weight.
    cost_start, cost_end : float
        Truncated criterion (without the penalty) at the start and the end.
    n_evaluations : int
        Window simulations run (one per Jacobian column and step).
    seconds : float
        Wall time.
    status : str
        SciPy's message.
    """

    n_windows: int
    window_samples: int
    ridge: float
    cost_start: float
    cost_end: float
    n_evaluations: int
    seconds: float
    status: str

    def to_dict(self) -> dict[str, Any]:
        """Plain dict."""
        from dataclasses import asdict

        return asdict(self)


def _constrained_lm(fun: Any, theta0: np.ndarray, s: np.ndarray, constraints: Any, max_nfev: int,
                    diff_step: float = 1e-5) -> tuple[np.ndarray, str]:
    """Levenberg-Marquardt on ``||fun(theta)||^2`` with every step a QP under the constraints,
    in the scaled variables ``z = theta / s``; ``max_nfev`` counts every evaluation (Jacobian
    columns included)."""
    from ..model.shape import solve_shaped_lstsq

    th = theta0.copy()
    r = fun(th)
    cost = float(r @ r)
    nfev = 1
    mu = 1e-3
    Gs = constraints.G * s[None, :]
    Es = constraints.E * s[None, :]
    p = th.shape[0]
    status = "evaluation budget used"
    while nfev + p + 1 <= max_nfev:
        J = np.empty((r.shape[0], p))
        for i in range(p):
            step = diff_step * max(1.0, abs(th[i] / s[i]))
            t2 = th.copy()
            t2[i] += step * s[i]
            J[:, i] = (fun(t2) - r) / step
        nfev += p
        accepted = False
        while nfev < max_nfev:
            # min ||r + J dz||^2 + mu ||J||^2 ||dz||^2  s.t.  G(theta + s dz) >= h, E(...) = e
            lam = mu * float(np.mean(np.sum(J * J, axis=0)))
            dz, _ = solve_shaped_lstsq(J, -r, Gs, constraints.h - constraints.G @ th, E=Es,
                                       e=constraints.e - constraints.E @ th, ridge=lam)
            t_new = th + s * dz
            r_new = fun(t_new)
            nfev += 1
            c_new = float(r_new @ r_new)
            if c_new < cost:
                rel = (cost - c_new) / max(cost, 1e-300)
                th, r, cost = t_new, r_new, c_new
                mu = max(mu / 3, 1e-9)
                accepted = True
                if rel < 1e-8:
                    return th, "converged (relative cost change below 1e-8)"
                break
            mu *= 10
            if mu > 1e8:
                return th, "no descent step under the constraints (converged)"
        if not accepted:
            break
    return th, status


def refine_simulation(structure: Structure, series: SimSeries, *, scales: np.ndarray,
                      window: float | None = None, n_windows: int = 4, ridge: float = 1e-2,
                      substeps: int = 1, max_nfev: int = 60,
                      constraints: Any = None) -> tuple[np.ndarray, OEInfo]:
    """Output-error refinement of ``structure.theta`` over truncated windows of ``series``.

    Parameters
    ----------
    structure : Structure
        Starting point (the least-squares fit); not changed.
    series : SimSeries
        The estimation part at its own sample rate.
    scales : ndarray
        ``s_i`` of the penalty (see the module docstring), > 0.
    window : float, optional
        Window length in s; default the span of ``series`` over ``n_windows``.
    n_windows : int
        Windows when ``window`` is not given.
    ridge : float
        Weight of the penalty towards the starting point (>= 0).
    substeps : int
        RK4 sub-steps per interval.
    max_nfev : int
        Most criterion evaluations of the minimiser (its Jacobians not counted; with
        ``constraints`` they are, and the budget is ``max_nfev * (p + 1) / 4`` evaluations).
    constraints : ShapeConstraints, optional
        ``G theta >= h``, ``E theta = e`` on the parameters (a shaped FSNN's
        ``constraints_``): every iterate keeps them.

    Returns
    -------
    (ndarray, OEInfo)
        The refined parameters and what was done.
    """
    import time as _time

    from scipy.optimize import least_squares

    n = len(series)
    if n < 4:
        raise ParameterError(f"output-error fitting needs at least 4 samples, got {n}")
    if not (math.isfinite(ridge) and ridge >= 0):
        raise ParameterError(f"the output-error ridge must be >= 0, got {ridge!r}")
    dt = float(np.median(np.diff(series.time)))
    if window is None:
        length = max(2, n // max(1, int(n_windows)))
    else:
        if not (math.isfinite(window) and window > 0):
            raise ParameterError(f"the output-error window must be > 0 s, got {window!r}")
        length = max(2, int(round(window / dt)))
    starts, stops = windows(n, length)
    mask = np.ones(n, dtype=bool)
    mask[starts] = False  # the first sample of a window is its measured initial state
    t = np.ascontiguousarray(series.time)
    u = np.ascontiguousarray(series.drive)
    q = series.position
    q0 = q[starts].astype(float)
    v0 = series.velocity[starts].astype(float)
    qscale = float(np.std(q[mask])) or 1.0
    nres = int(mask.sum())
    theta0 = np.array(structure.theta, dtype=float)
    s = np.asarray(scales, dtype=float)
    if s.shape != theta0.shape or not np.all(np.isfinite(s) & (s > 0)):
        raise ParameterError("refine_simulation: scales must be finite, > 0, one per parameter")
    pen = math.sqrt(ridge / theta0.shape[0])
    counter = [0]
    big = 10.0  # residual of a window sample that blew up (in units of std(q))

    def data_res(theta: np.ndarray) -> np.ndarray:
        counter[0] += 1
        try:
            fm = structure.forward(theta)
        except ParameterError:  # a non-physical mass: as bad as a blow-up
            return np.full(nres, big / math.sqrt(nres))
        qs, _ = fm.simulate_windows(t, u, starts, stops, q0, v0, substeps=substeps)
        r = (qs[mask] - q[mask]) / qscale
        r[~np.isfinite(r)] = big
        np.clip(r, -big, big, out=r)
        return r / math.sqrt(nres)

    def fun(theta: np.ndarray) -> np.ndarray:
        return np.concatenate([data_res(theta), pen * (theta - theta0) / s])

    t0 = _time.perf_counter()
    c_start = float(np.sum(data_res(theta0) ** 2))
    if constraints is not None:
        budget = max(theta0.shape[0] + 2, int(max_nfev * (theta0.shape[0] + 1) / 4))
        theta, message = _constrained_lm(fun, theta0, s, constraints, budget)
    else:
        sol = least_squares(fun, theta0, x_scale=s, diff_step=1e-5, method="trf", max_nfev=max_nfev)
        theta, message = sol.x, str(sol.message)
    c_end = float(np.sum(data_res(theta) ** 2))
    if not c_end <= c_start:  # never hand back something worse than the start
        theta, c_end = theta0, c_start
    info = OEInfo(n_windows=int(starts.shape[0]), window_samples=int(length), ridge=float(ridge),
                  cost_start=c_start, cost_end=c_end, n_evaluations=counter[0],
                  seconds=_time.perf_counter() - t0, status=message)
    return theta, info
