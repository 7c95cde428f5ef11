"""Run scenarios through the compiled kernel: :func:`simulate`, :func:`simulate_batch`,
and their result objects.

The physics lives in :mod:`fsnn_toolbox.sim._kernels` (one numba kernel, plain-Python
twin as ``.py_func``); this module only packs parameters (:func:`pack_scenario`; the
arrays' entries are named in :mod:`fsnn_toolbox.sim.layout`), allocates the logs and turns
the kernel's output into :class:`SimulationResult` / :class:`BatchResult`.  Batches run
through the sim stage's one batch runner, :mod:`fsnn_toolbox.sim.batch`.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._repr import short_repr
from ..errors import ConfigError, ParameterError, SimulationError
from ..model.basis import FourierBasis
from ..model.kernels import basis_kernel_args
from ..model.lr import delta_rule_bound
from . import _kernels as K
from . import layout as L
from .convergence import Convergence, ConvergenceCriterion, criterion_for, weights_convergence
from .laws import LearningGain
from .rloop import model_mismatch
from .scenario import Scenario
from .timeresp import simulation_summary

__all__ = ["simulate", "simulate_batch", "SimulationResult", "BatchResult", "pack_scenario",
           "sampled_loop_factor", "rk4_eigenvalue", "check_run_size", "SIGNAL_NAMES", "INTEGRAL_COLUMN",
           "MAX_STEPS", "MAX_LOG_VALUES"]

SIGNAL_NAMES = L.SIGNAL_NAMES
#: the extra logged column of a controller with integral action (the integrator state
#: ``xi``: ``int e dt`` in rad s for ``pid``, ``int (kp e - q') dt`` in rad for a PI cascade);
#: absent from every other run, so their columns stay :data:`SIGNAL_NAMES`
INTEGRAL_COLUMN = "integral"


def sampled_loop_factor(scenario: Scenario) -> float | None:
    """``(K_v + J_hat lam + B) T / J`` of a sampled run (the discretised ``r``-loop is stable
    only below 2), or None when not sampled.

    Parameters
    ----------
    scenario : Scenario
        The run.

    Returns
    -------
    float or None
    """
    tb = scenario.time
    if tb.mode != "sampled" or tb.sample_period is None:
        return None
    k = scenario.controller.velocity_gain(scenario.plant.inertia)
    return (k + scenario.plant.damping) * tb.sample_period / scenario.plant.inertia


@dataclass
class _Packed:
    pp: np.ndarray
    fkind: int
    fp: np.ndarray
    rkind: int
    rp: np.ndarray
    dkind: int
    dp: np.ndarray
    ckind: int
    cp: np.ndarray
    lawp: np.ndarray
    gains: np.ndarray
    xsel: np.ndarray
    basis: FourierBasis | None
    tb: np.ndarray
    tf: np.ndarray
    x0: np.ndarray
    w0: np.ndarray
    learning: LearningGain | None
    scheme: str
    convergence: ConvergenceCriterion
    pm: tuple[Any, ...] | None = None
    #: per-run figure parameters (``FX_*``: the realised torque error's window and mismatch)
    fx: np.ndarray = field(default_factory=lambda: np.array([math.inf, math.nan, math.nan]))


def _model_slope(sc: Scenario) -> float:
    """Largest ``|dF/dv|`` of a model plant's friction in slip (0 without FSNN velocity
    features), on a grid over its velocity domain (one-sided, away from the jump)."""
    fm = sc.plant.model
    if fm is None or fm.basis is None or "velocity" not in fm.input_roles:
        return 0.0
    k = fm.input_roles.index("velocity")
    lo, hi = fm.basis.domain[k]
    vmax = max(abs(lo), abs(hi))
    out = 0.0
    for sgn in (1.0, -1.0):
        v = sgn * np.linspace(vmax * 1e-4, vmax, 2001)
        f = fm.friction(v)
        d = np.abs(np.diff(f) / np.diff(v))
        out = max(out, float(np.max(d)) - min(fm.slope))
    return max(out, 0.0)


def _auto_substeps(sc: Scenario, k_gain: float) -> int:
    tb = sc.time
    fr = sc.plant.effective_friction
    if sc.plant.model is not None:
        c = sc.plant.damping + (k_gain if tb.mode != "sampled" else 0.0)
        n = math.ceil(tb.step * (c + _model_slope(sc)) / sc.plant.inertia / 0.2)
        return int(min(max(n, 1), 10000))
    if fr is None:
        return 1
    c = sc.plant.damping + (k_gain if tb.mode != "sampled" else 0.0)
    n = fr.auto_substeps(tb.step, c, sc.plant.inertia)
    return int(min(max(n, 1), 10000))


#: RK4's stability region contains the left half-disc of this radius in ``h lambda``
#: (2.785 on the negative real axis, 2.83 on the imaginary axis, 2.62 at 125 degrees)
RK4_STABILITY_RADIUS = 2.6
#: ``h_sub |lambda|`` aimed at by the automatic RK4 sub-steps (accuracy, not only stability)
RK4_SUBSTEP_TARGET = 1.0


def _smooth_friction_slope(sc: Scenario) -> tuple[float, str]:
    """Largest slope ``max |dF/dv|`` (N m s/rad) of a smooth friction curve, and its formula."""
    fr = sc.plant.effective_friction
    if fr is None:
        return 0.0, "no friction"
    if not fr.smooth:
        return 0.0, fr.name
    return fr.max_slope(), fr.slope_formula


def rk4_eigenvalue(sc: Scenario, k_gain: float, adapt_stiffness: float = 0.0) -> tuple[float, str]:
    """A bound on the magnitude of the fastest eigenvalue of the linearised closed loop, 1/s,
    against which the ``rk4`` mode's step is checked, and the formula in words.

    The loop's error dynamics linearised at the steepest point of the friction curve are
    ``J s^2 + (k + B + max|F'|) s + (K + F sup||phi||^2) = 0``, with ``k`` the controller's
    velocity-feedback gain (``K_v + J_hat lam``), ``K`` its position stiffness
    (``K_v lam``) and ``F sup||phi||^2`` the adaptation's (the r-W loop); the larger root's
    magnitude is returned (with the sigma-modification's ``F sigma`` if larger).

    Parameters
    ----------
    sc : Scenario
        The run.
    k_gain : float
        The controller's velocity-feedback gain, N m s/rad.
    adapt_stiffness : float
        ``F sup||phi||^2`` of the adaptive law (0 without one), N m/rad.

    Returns
    -------
    (float, str)
    """
    J = sc.plant.inertia
    slope, how = _smooth_friction_slope(sc)
    stiff = sc.controller.stiffness()
    a = (k_gain + sc.plant.damping + slope) / J
    b = (stiff + adapt_stiffness) / J
    disc = a * a - 4 * b
    lam = 0.5 * (a + math.sqrt(disc)) if disc >= 0 else math.sqrt(b)
    text = (f"|lambda| = {lam:.4g} 1/s from J s^2 + (k + B + max|F'|) s + (K + F sup||phi||^2) with "
            f"J = {J:g}, k = {k_gain:.4g}, B = {sc.plant.damping:g}, max|F'| = {slope:.4g} ({how}), "
            f"K = {stiff:.4g}, F sup||phi||^2 = {adapt_stiffness:.4g}")
    return lam, text


def _rk4_substeps(sc: Scenario, k_gain: float, adapt_stiffness: float) -> tuple[int, float, str]:
    """Sub-steps of the ``rk4`` mode, or :class:`ConfigError` naming a stable step."""
    tb = sc.time
    lam, text = rk4_eigenvalue(sc, k_gain, adapt_stiffness)
    h = tb.step
    z = h * lam
    if tb.substeps is not None:
        if z / tb.substeps > RK4_STABILITY_RADIUS:
            n_ok = math.ceil(z / RK4_STABILITY_RADIUS)
            raise ConfigError(
                f"{sc.name}: time.mode = 'rk4' is unstable at time.step = {h:g} s with time.substeps = "
                f"{tb.substeps}: h |lambda| / substeps = {z / tb.substeps:.3g} > {RK4_STABILITY_RADIUS} "
                f"({text}); use a step <= {_nice_step(RK4_STABILITY_RADIUS / lam):.3g} s (time.substeps >= "
                f"{n_ok}, or leave time.substeps unset for automatic sub-steps) or time.mode = 'continuous'")
        return int(tb.substeps), lam, text
    n = max(1, math.ceil(z / RK4_SUBSTEP_TARGET - 1e-12))
    if n > 10000:
        raise ConfigError(
            f"{sc.name}: time.mode = 'rk4' needs more than 10000 sub-steps per time.step = {h:g} s "
            f"(h |lambda| = {z:.3g}; {text}); use time.step <= "
            f"{_nice_step(RK4_SUBSTEP_TARGET * 10000 / lam):.3g} s or time.mode = 'continuous'")
    return n, lam, text


def _check_explicit_parts(sc: Scenario, k_gain: float, nsub: int) -> None:
    """The explicit part of the continuous and sampled modes' plant step, checked like
    ``rk4``: the RK4 sub-steps of a tanh or Stribeck slip, when ``time.substeps`` is given,
    against ``(B + k + max|F'|) / J`` (the automatic count keeps ``h_sub |lambda| <= 0.2``)."""
    tb = sc.time
    fr = sc.plant.effective_friction
    J = sc.plant.inertia
    if tb.substeps is not None and fr is not None and fr.explicit_slip:
        slope = fr.max_slope()
        c = sc.plant.damping + (k_gain if tb.mode != "sampled" else 0.0)
        lam = (c + slope) / J
        z = tb.step / nsub * lam
        if z > RK4_STABILITY_RADIUS:
            raise ConfigError(
                f"{sc.name}: time.substeps = {nsub} makes the plant's RK4 sub-steps unstable: "
                f"h |lambda| / substeps = {z:.3g} > {RK4_STABILITY_RADIUS} (|lambda| = (B + k + max|F'|) / J "
                f"= {lam:.4g} 1/s, max|F'| = {slope:.4g}); use time.substeps >= "
                f"{math.ceil(tb.step * lam / RK4_STABILITY_RADIUS)} or leave it unset (automatic)")


def _nice_step(h: float) -> float:
    """The largest 1, 2 or 5 x 10^k not above ``h``."""
    e = math.floor(math.log10(h))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0 ** e <= h:
            return m * 10.0 ** e
    return 10.0 ** e


def pack_scenario(sc: Scenario, *, log_weights: bool = False,
                  initial_weights: np.ndarray | None = None) -> _Packed:
    """Kernel arguments of a scenario (validated).

    Parameters
    ----------
    sc : Scenario
        The run.
    log_weights : bool
        Log ``W`` at every log instant (else at the convergence test's coarser grid).
    initial_weights : ndarray, optional
        ``W(0)`` of an adaptive controller (default zeros / ``theta0``).

    Returns
    -------
    _Packed
    """
    pl = sc.plant
    tb = sc.time
    pp, fkind, fp = pl.kernel_params()
    if pl.model is not None and tb.mode == "rk4":
        raise ConfigError(f"{sc.name}: time.mode = 'rk4' cannot run a model plant (plant.model): its "
                          "friction has a static band; use time.mode = 'continuous' or 'sampled'")
    if pl.model is not None and sc.controller.kind == "exact":
        raise ConfigError(f"{sc.name}: controller.kind = 'exact' needs a friction table, not a model "
                          "plant (plant.model); use pd_fsnn with initial_model and frozen = true instead")
    if tb.mode == "rk4" and pl.friction is not None and not pl.friction.smooth:
        from .friction import FRICTION_MODELS

        smooth = ["none", *(n for n, c in FRICTION_MODELS.items() if c.smooth)]
        raise ConfigError(
            f"{sc.name}: time.mode = 'rk4' needs smooth friction ({', '.join(smooth)}), "
            f"got {pl.friction.name!r}: fixed-step RK4 erases jump friction "
            f"at low speed; use time.mode = 'continuous' (exact stick-slip step)"
        )
    rkind, rp = sc.reference.kernel_params()
    dkind, dp = sc.disturbance.kernel_params()
    ctrl = sc.controller
    if tb.mode == "rk4" and ctrl.has_integral:
        raise ConfigError(f"{sc.name}: time.mode = 'rk4' does not integrate the controller's integral "
                          f"action; use time.mode = 'continuous' or 'sampled'")
    ckind, cp, xsel = ctrl.kernel_params(pl.inertia, pl.damping)
    law = sc.law
    lawp = np.array([law.sigma, law.kappa, law.w_max, law.dead_zone])  # LAW_NAMES
    basis = ctrl.build_basis(sc.reference.bounds())
    learning: LearningGain | None = None
    if ctrl.has_fsnn:
        assert basis is not None
        nw = basis.n_neurons
        w0 = np.zeros(nw) if ctrl.initial_weights is None else np.array(ctrl.initial_weights, dtype=float)
        if ctrl.frozen:
            gains = np.zeros(nw)
            learning = LearningGain(0.0, 0.0, delta_rule_bound(basis.sup_phi_norm_sq), 0.0, float("nan"),
                                    "frozen: adaptation off, the FSNN is a fixed feed-forward with its "
                                    "initial weights")
        else:
            t_learn = law.learning_period or (tb.sample_period if tb.mode == "sampled" else None)
            learning = law.resolve(basis.sup_phi_norm_sq, float(t_learn or tb.log_interval), float(cp[L.CP_KV] + cp[L.CP_B_HAT]))
            gains = np.full(nw, learning.adaptation_gain)
    elif ctrl.spec.regressor:
        gains = np.array(law.regressor_gains, dtype=float)
        w0 = np.array(ctrl.theta0, dtype=float)
        learning = LearningGain(float("nan"), float("nan"), float("nan"), float("nan"), float("nan"),
                                f"regressor gains Gamma = diag{tuple(gains.tolist())} given absolutely "
                                "(no delta-rule bound applies)",
                                f"Gamma = diag{tuple(gains.tolist())} given directly (theta' = Gamma Y^T r)")
    else:
        gains = np.zeros(0)
        w0 = np.zeros(0)
    # the controller's velocity-feedback gain (the k of the exact step; its kind's formula)
    k_gain = ctrl.velocity_gain(pl.inertia)
    rk4_text = ""
    rk4_lam = 0.0
    if tb.mode == "rk4":
        stiffness = learning.adaptation_gain * basis.sup_phi_norm_sq if (ctrl.has_fsnn and basis and learning) else 0.0
        nsub, rk4_lam, rk4_text = _rk4_substeps(sc, k_gain, stiffness)
    else:
        nsub = tb.substeps or _auto_substeps(sc, k_gain)
        _check_explicit_parts(sc, k_gain, nsub)
    n_steps = tb.n_steps
    first_end = sc.metrics["first_window"] + 1e-9 * tb.duration
    last_start = tb.duration - sc.metrics["last_window"] - 1e-9 * tb.duration
    mode = L.MODE_NAMES.index(tb.mode)
    if initial_weights is not None:
        wi = np.asarray(initial_weights, dtype=float).ravel()
        if wi.shape != w0.shape or not np.all(np.isfinite(wi)):
            raise ParameterError(f"{sc.name}: initial_weights must be {w0.size} finite numbers "
                                 f"(the controller's weights), got shape {wi.shape}")
        w0 = wi.copy()
    conv = criterion_for(sc)
    wlog_every = (tb.log_every * (1 if log_weights else _weights_grid(sc, conv.period, w0.size)[0])
                  if w0.size else 0)
    tbv = np.array([n_steps, mode, tb.steps_per_sample, tb.log_every, nsub, wlog_every, 1, 0, n_steps],  # TB_NAMES
                   dtype=np.int64)
    tfv = np.array([tb.step, first_end, last_start])  # TF_NAMES
    x0 = np.array([sc.initial["q"], sc.initial["q_dot"], sc.initial["z"]])
    scheme = {
        0: f"continuous-time controller, exact plant step h = {tb.step:g} s ({nsub} sub-step(s)), "
           "weights by explicit Euler at h",
        1: f"continuous-time controller, classical RK4 of the whole loop, h = {tb.step:g} s in {nsub} "
           f"sub-step(s) of {tb.step / nsub:.3g} s (h_sub |lambda| = {tb.step / nsub * rk4_lam:.3g} "
           f"<= {RK4_STABILITY_RADIUS}; {rk4_text})",
        2: f"sampled controller T = {tb.sample_period} s with zero-order hold, plant exact between "
           f"samples (h = {tb.step:g} s, {nsub} sub-step(s))",
    }[mode]
    if pl.model is not None:
        scheme += f"; model plant {pl.model.name} (FSNN friction, exact stick-slip)"
    # the realised torque error is taken after the loop's slowest transient (20 J / (K_v + B))
    # before the last window; the mismatch of the partial inverse dynamics
    t_eps = float(tfv[L.TF_LAST_START]) - 20.0 * pl.inertia / max(ctrl.kv + pl.damping, 1e-300)
    fx = np.array([t_eps, *model_mismatch(sc)])
    return _Packed(pp, int(fkind), fp, int(rkind), rp, int(dkind), dp, int(ckind), cp, lawp, gains,
                   xsel, basis, tbv, tfv, x0, w0, learning, scheme, conv, pl.model_args(), fx)


#: most weight values (samples x weights) the convergence test's weight log holds when the
#: run keeps no history: finer than the log only when memory allows
CONVERGENCE_WEIGHT_VALUES = 4_000_000


def _weights_grid(sc: Scenario, period: float, n_weights: int) -> tuple[int, int]:
    """``(s, k)``: the convergence test's weight samples are every ``s``-th log row, and it
    tests at every ``k``-th of those samples (about 20 tests per reference period, at most
    about 20 000 tests).

    ``W(t - P)`` is interpolated in the samples every ``s`` log rows, not in the test grid:
    a grid of about ``P / 20`` rarely divides ``P``, and interpolating across a grid step
    blends weights of two phases of the reference (in a stick-slip loop ``W`` moves
    quickly within a period), which read as a change of several % per period in a loop
    whose weights repeat to 0.5 %.  ``s = 1`` (every log row) unless the run is so long that
    the samples would exceed :data:`CONVERGENCE_WEIGHT_VALUES` values.  The same whether or
    not the full history is kept."""
    tb = sc.time
    n_log = tb.n_steps // tb.log_every + 1
    s = max(1, math.ceil(n_log * max(n_weights, 1) / CONVERGENCE_WEIGHT_VALUES))
    n_s = (n_log - 1) // s + 1
    k = max(1, int(period / 20.0 / (tb.log_interval * s)), math.ceil(n_s / 20_000))
    return s, k


@short_repr("name", "status", "rms_e=summary.rms_e", "rms_e_last=summary.rms_e_last", "n_log=t.size", "n_weights=weights.size",
            summary=lambda r: simulation_summary(r))
@dataclass
class SimulationResult:
    """One closed-loop run.

    Attributes
    ----------
    name : str
        Scenario name.
    signals : ndarray, shape (n_log, len(columns))
        Logged signals, SI units: ``t`` s, ``q`` rad, ``q_dot`` rad/s, ``q_d`` rad,
        ``q_d_dot`` rad/s, ``e`` rad, ``e_dot`` rad/s, ``r`` rad/s, ``tau`` N m (applied,
        saturated), ``tau_pd`` N m (``K_v r``), ``tau_fsnn`` N m (the adaptive part
        ``W^T phi``, or the regressor's ``Y theta``, or the exact compensation),
        ``friction`` N m (acting on the wheel), ``disturbance`` N m, ``w_norm``
        (``||W||``), ``z`` (LuGre bristle state); with integral action a last column
        ``integral`` (the integrator state, :data:`INTEGRAL_COLUMN`).
    columns : tuple of str
    weights : ndarray
        Final adaptive weights ``W`` (or ``theta``).
    weights_history : ndarray or None
        ``W`` at every log instant (``log_weights=True``).
    learning : LearningGain or None
        The adaptation gain used and the bound it was measured against.
    basis : FourierBasis or None
        The FSNN basis.
    scheme : str
        The numerical scheme, in words.
    status : str
        ``"ok"`` or why the run stopped.
    stopped_at : float or None
        Time (s) of a stop.
    summary : dict
        Metrics: ``rms_e, rms_e_first, rms_e_last`` (rad), ``fsnn_friction_rmse_last``
        (N m), ``max_abs_e`` (rad), ``w_norm_final``, ``weights_converged`` (bool; None
        without adaptive weights: both tests settled), ``weights_settle_time_s`` and
        ``error_settle_time_s`` (s; each test alone, None when it does not settle),
        ``settle_time_s`` (the later of the two; None when not converged) and
        ``convergence_decided_by`` (``"weights"``, ``"error"`` or ``"both"``), by
        :func:`~fsnn_toolbox.sim.convergence.weights_convergence`.
    scenario : Scenario
    elapsed_s : float
        Wall time of the kernel call.
    extra : dict
        Further facts of the run: ``convergence`` (the criterion, the verdict's reason and
        the end-of-run changes; adaptive runs), ``sampled_loop_factor`` (when sampled),
        ``plant_model``, ``axis`` and ``units`` (a model plant), ``replay`` (the figures of
        :func:`~fsnn_toolbox.sim.replay.replay_compare` when the scenario has ``[replay]``).
    replay_signals : dict, optional
        The simulated and measured signals of the replay on the log grid.
    """

    name: str
    signals: np.ndarray
    columns: tuple[str, ...]
    weights: np.ndarray
    weights_history: np.ndarray | None
    learning: LearningGain | None
    basis: FourierBasis | None
    scheme: str
    status: str
    stopped_at: float | None
    summary: dict[str, Any]
    scenario: Scenario
    elapsed_s: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)
    replay_signals: dict[str, np.ndarray] | None = None

    @property
    def t(self) -> np.ndarray:
        """Log times, s."""
        return self.signals[:, L.LOG_T]

    def __getitem__(self, name: str) -> np.ndarray:
        """A logged signal by name."""
        try:
            return self.signals[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no signal {name!r}; signals: {list(self.columns)}") from None

    def to_frame(self) -> Any:
        """The logged signals as a pandas DataFrame (one column per signal)."""
        import pandas as pd

        return pd.DataFrame(self.signals, columns=list(self.columns))

    def to_timeresponse(self, signals: Sequence[str] | None = None) -> Any:
        """The run as a ``control.TimeResponseData`` labelled with the CSV's signal names.

        Parameters
        ----------
        signals : sequence of str, optional
            Logged signals to include (default all; see
            :func:`~fsnn_toolbox.sim.timeresp.to_timeresponse`).

        Returns
        -------
        control.TimeResponseData
        """
        from .timeresp import to_timeresponse

        return to_timeresponse(self, signals)

    def plot(self, signals: Sequence[str] | None = None, **kwargs: Any) -> Any:
        """Plot logged signals with python-control's ``time_response_plot``.

        Parameters
        ----------
        signals : sequence of str, optional
            Logged signals (default ``q_d, q, e, tau, tau_fsnn, friction``).
        **kwargs
            Passed to ``control.TimeResponseData.plot``.

        Returns
        -------
        control.ControlPlot
        """
        from .timeresp import DEFAULT_PLOT_SIGNALS, plot_simulation

        return plot_simulation(self, DEFAULT_PLOT_SIGNALS if signals is None else signals, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: scenario, scheme, learning gain, status and metrics."""
        return {
            "name": self.name,
            "status": self.status,
            "stopped_at_s": self.stopped_at,
            "scheme": self.scheme,
            "learning": None if self.learning is None else self.learning.to_dict(),
            "basis": None if self.basis is None else self.basis.to_dict(),
            "metrics": dict(self.summary),
            "elapsed_s": self.elapsed_s,
            "scenario": self.scenario.to_dict(),
            **self.extra,
        }


def _summary(acc: np.ndarray, wfinal: np.ndarray) -> dict[str, Any]:
    def rms(s: float, n: float) -> float:
        return math.sqrt(s / n) if n > 0 else float("nan")

    return {
        "rms_e": rms(acc[L.ACC_SSE], acc[L.ACC_N]),
        "rms_e_first": rms(acc[L.ACC_SSE_FIRST], acc[L.ACC_N_FIRST]),
        "rms_e_last": rms(acc[L.ACC_SSE_LAST], acc[L.ACC_N_LAST]),
        "fsnn_friction_rmse_last": rms(acc[L.ACC_SSE_FRICTION_LAST], acc[L.ACC_N_LAST]),
        "max_abs_e": float(acc[L.ACC_MAX_E]),
        "w_norm_final": float(np.linalg.norm(wfinal)) if wfinal.size else 0.0,
    }


#: the velocity trace of the batch's hunting figures, not kept by a single run (its log has it)
_NO_TRACE = np.zeros(0)

#: steps of one run, and logged values of one call, above which ``allow_long=True`` is needed
#: (override with the environment variables FSNN_MAX_STEPS and FSNN_MAX_LOG_VALUES)
MAX_STEPS = 50_000_000
MAX_LOG_VALUES = 100_000_000
#: neuron-steps of one run (FSNN_MAX_NEURON_STEPS): a closed-loop basis too large for the run
MAX_NEURON_STEPS = 5_000_000_000
#: neuron-steps (steps x FSNN weights) from which one run's closed loop is compiled for its
#: basis shape (the feature loops unrolled) rather than for its plain form.  Measured
#: (benchmarks/bench_compile.py, paper_n5: 101 neurons, 4e5 steps): the shape's loop costs
#: about 46 s of CPU to compile once and saves about 3 ns per neuron-step (0.08 s against
#: 0.20 s for that run), so a run pays its compile back by itself only past about 1.5e10
#: neuron-steps; below, every shape shares the one loop compiled per form (the main job's
#: five loops: one compile instead of three).  The batch kernel (sweeps) keeps the
#: specialisation.  The features, and so the results, are the same bit for bit.  Override
#: with the environment variable FSNN_SPECIALISE_NEURON_STEPS (0: every run specialised).
SPECIALISE_NEURON_STEPS = 10_000_000_000


def _loop_neurons(sc: Scenario) -> int:
    c = sc.controller
    if not c.has_fsnn:  # every FSNN controller (pd_fsnn and cascade_fsnn)
        return 0
    from ..model.basis import n_neurons

    m = len(c.inputs)
    nh = tuple(c.n_harmonics) if isinstance(c.n_harmonics, (list, tuple)) else (int(c.n_harmonics),) * m
    return n_neurons(nh, c.form, len(c.jump) * (2 if c.jump_kind == "stribeck" else 1))


def check_run_size(scenarios: Sequence[Scenario], *, n_logged_weights: int = 0,
                   allow_long: bool = False) -> None:
    """Refuse, before allocating, runs longer or finer than the set limits.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The runs of one call.
    n_logged_weights : int
        Weights logged at every log instant (0 unless ``log_weights``).
    allow_long : bool
        Skip the check (the explicit flag, ``--allow-long`` on the CLI).

    Raises
    ------
    ResourceLimitError
        Naming the steps or logged values needed and the limit.
    ParameterError
        An ``FSNN_MAX_*`` environment variable that is not a number >= 0.
    """
    if allow_long or not scenarios:
        return
    from .._inputs import _limit
    from ..errors import ResourceLimitError

    max_steps = int(_limit("FSNN_MAX_STEPS", MAX_STEPS))
    max_log = int(_limit("FSNN_MAX_LOG_VALUES", MAX_LOG_VALUES))
    max_work = int(_limit("FSNN_MAX_NEURON_STEPS", MAX_NEURON_STEPS))
    total_log = 0
    for sc in scenarios:
        tb = sc.time
        nn = _loop_neurons(sc)
        if nn * tb.n_steps > max_work:
            raise ResourceLimitError(
                f"scenario {sc.name!r}: an FSNN of {nn} neurons over {tb.n_steps} steps is "
                f"{nn * tb.n_steps:.3g} neuron-steps, over the limit of {max_work:.3g}: use fewer "
                "harmonics, a shorter run or allow_long=True (fsnn simulate --allow-long)")
        if tb.n_steps > max_steps:
            raise ResourceLimitError(
                f"scenario {sc.name!r}: {tb.duration:g} s at step {tb.step:g} s is {tb.n_steps} steps, "
                f"over the limit of {max_steps}; pass allow_long=True (fsnn simulate --allow-long) to run it"
            )
        per_row = L.N_SIGNALS + n_logged_weights
        total_log += (tb.n_steps // tb.log_every + 1) * per_row
    if total_log > max_log:
        raise ResourceLimitError(
            f"{len(scenarios)} run(s) would log {total_log} values ({8 * total_log / 2**30:.2f} GiB), over "
            f"the limit of {max_log}; log less often (time.log_interval) or pass allow_long=True"
        )


def simulate(scenario: Scenario, *, log_weights: bool = False, raise_on_failure: bool = True,
             oracle: bool = False, progress: Callable[[float], None] | None = None,
             chunk_steps: int | None = None, allow_long: bool = False,
             initial_weights: np.ndarray | None = None) -> SimulationResult:
    """Simulate one closed loop.

    Every run with adaptive weights measures their convergence
    (:mod:`~fsnn_toolbox.sim.convergence`: the change of ``W`` over one reference period
    and the fall of the per-period RMS error, against stated tolerances, independent of the
    run's length): ``summary["weights_converged"]`` (bool; None without adaptive weights)
    and ``summary["weights_settle_time_s"]`` (s, None when not converged), with the
    details under ``extra["convergence"]``.

    Parameters
    ----------
    scenario : Scenario
    log_weights : bool
        Keep ``W`` at every log instant (``weights_history``).  The convergence test
        does not need it (it runs on its own coarser weight log either way, with the same
        result).
    raise_on_failure : bool
        Raise :class:`~fsnn_toolbox.errors.SimulationError` when the run blows up
        (default); otherwise return the partial result with ``status`` set.
    oracle : bool
        Run the kernel's plain-Python twin instead (slow; for tests).
    progress : callable, optional
        Called with the fraction done (0..1) between chunks of the run.
    chunk_steps : int, optional
        Steps per kernel call when ``progress`` is given (default: about 0.25 s of work,
        1 000 000 steps); rounded to a multiple of the sample period.  Chunked and
        unchunked runs give the same bits.
    allow_long : bool
        Run even past :data:`MAX_STEPS` steps or :data:`MAX_LOG_VALUES` logged values.
    initial_weights : ndarray, optional
        ``W(0)`` of the adaptive controller (default zeros; the regressor's ``theta0``).
        With ``law.adaptation_gain = 0`` this runs a network with frozen weights.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        Naming the time and the cause of a blow-up.
    ResourceLimitError
        The run is longer or finer than the limits and ``allow_long`` is False.
    """
    pk = pack_scenario(scenario, log_weights=log_weights, initial_weights=initial_weights)
    check_run_size([scenario], n_logged_weights=pk.w0.size if log_weights else 0, allow_long=allow_long)
    tb = scenario.time
    n_log = tb.n_steps // tb.log_every + 1
    columns = L.SIGNAL_NAMES + ((INTEGRAL_COLUMN,) if scenario.controller.has_integral else ())
    log = np.zeros((n_log, len(columns)))
    n_steps_total = int(pk.tb[L.TB_N_STEPS])
    nw = pk.w0.size
    wlog_every = int(pk.tb[L.TB_WLOG_EVERY])
    n_wlog = n_steps_total // wlog_every + 1 if wlog_every > 0 else 1
    wlog = np.zeros((n_wlog, max(nw, 1)))
    acc = np.zeros(L.N_ACC)
    status = np.zeros(2)
    w = pk.w0.copy()
    from .._inputs import _limit

    special = int(_limit("FSNN_SPECIALISE_NEURON_STEPS", SPECIALISE_NEURON_STEPS))
    bargs = basis_kernel_args(pk.basis, specialised=nw > 0 and n_steps_total * nw >= special)
    scratch = np.zeros(K.scratch_size(int(bargs[-1]), nw, pk.xsel.shape[0]))
    fn = getattr(K._loop_core, "py_func", K._loop_core) if oracle else K._loop_core
    n_steps = n_steps_total
    unit = int(pk.tb[L.TB_STEPS_PER_SAMPLE]) * int(pk.tb[L.TB_LOG_EVERY])
    if progress is None and chunk_steps is None:
        chunk = n_steps
    else:
        chunk = max(unit, (int(chunk_steps or 1_000_000) // unit) * unit)
    tbk = pk.tb.copy()
    t0 = _time.perf_counter()
    nrows = 0
    start = 0
    while True:
        stop = min(start + chunk, n_steps)
        tbk[L.TB_START] = start
        tbk[L.TB_STOP] = stop
        nrows = fn(pk.pp, pk.fkind, pk.fp, pk.rkind, pk.rp, pk.dkind, pk.dp, pk.ckind, pk.cp,
                   pk.lawp, pk.gains, pk.xsel, *bargs, tbk, pk.tf, pk.fx, pk.x0, w, log,
                   wlog if nw else np.zeros((1, 0)), acc, _NO_TRACE, status, scratch, pk.pm)
        if progress is not None:
            progress(stop / n_steps if n_steps else 1.0)
        if stop >= n_steps or status[L.ST_CODE] != 0:
            break
        start = stop
    elapsed = _time.perf_counter() - t0
    code = int(status[L.ST_CODE])
    stopped = float(status[L.ST_TIME]) if code else None
    summ = _summary(acc, w)
    conv = _convergence(scenario, pk, log[:nrows], wlog, nrows, code == 0, log_weights)
    summ["weights_converged"] = None if conv is None else conv.converged
    # each test's own settle time; the combined one (the later) and which test decided it
    summ["weights_settle_time_s"] = None if conv is None else conv.weights_settle_time_s
    summ["error_settle_time_s"] = None if conv is None else conv.error_settle_time_s
    summ["settle_time_s"] = None if conv is None else conv.settle_time_s
    summ["convergence_decided_by"] = None if conv is None else conv.decided_by
    wh = wlog[: min(nrows, n_wlog)] if (log_weights and wlog_every > 0) else None
    res = SimulationResult(
        name=scenario.name, signals=log[:nrows], columns=columns, weights=w,
        weights_history=wh, learning=pk.learning, basis=pk.basis, scheme=pk.scheme,
        status=L.STATUS_TEXT[code], stopped_at=stopped, summary=summ, scenario=scenario,
        elapsed_s=elapsed,
    )
    if conv is not None:
        res.extra["convergence"] = conv.to_dict()
    f = sampled_loop_factor(scenario)
    if f is not None:
        res.extra["sampled_loop_factor"] = f
    info = scenario.plant.model_info
    if info is not None:
        # a plant from a fitted model file: its units are the run's
        res.extra["plant_model"] = dict(info)
        if info.get("axis"):
            res.extra["axis"] = info["axis"]
        res.extra["units"] = dict(info["units"])
    if scenario.replay is not None and code == 0:
        from .replay import replay_compare

        res.extra["replay"], res.replay_signals = replay_compare(
            res, scenario.replay, disturbance_offset=float(scenario.disturbance.params.get("offset", 0.0)))
    if code and raise_on_failure:
        extra = ""
        if f is not None and f > 2:
            extra = f" (the sampled loop factor (K_v + J lam + B) T / J = {f:.3g} > 2: unstable)"
        raise SimulationError(
            f"{scenario.name}: simulation stopped at t = {stopped:.6g} s: {L.STATUS_TEXT[code]}{extra}"
        )
    return res


def _convergence(sc: Scenario, pk: _Packed, log: np.ndarray, wlog: np.ndarray, nrows: int,
                 ok: bool, log_weights: bool) -> Convergence | None:
    """The convergence measurement of a finished run (None without adaptive weights)."""
    if pk.w0.size == 0 or pk.tb[L.TB_WLOG_EVERY] <= 0:
        return None
    tb = sc.time
    s, k = _weights_grid(sc, pk.convergence.period, pk.w0.size)
    every = int(pk.tb[L.TB_WLOG_EVERY])
    n_w = min(wlog.shape[0], (nrows - 1) * tb.log_every // every + 1) if nrows else 0
    W = wlog[:n_w]
    tw = np.arange(n_w) * (every * tb.step)
    if log_weights and s > 1:
        W = W[::s]
        tw = tw[::s]
    return weights_convergence(tw, W, log[:, L.LOG_T], log[:, L.LOG_E], pk.convergence,
                               status_ok=ok, test_every=k)


@short_repr("runs=names", "elapsed_s")
@dataclass
class BatchResult:
    """Many closed loops run at once (:func:`simulate_batch`).

    Attributes
    ----------
    names : list of str
    metrics : dict of str -> ndarray
        Per run: ``rms_e, rms_e_first, rms_e_last, fsnn_friction_rmse_last, max_abs_e,
        w_norm_final`` (rad, N m), at the log instants.  The batch keeps no logs, so it
        does not measure the weights' convergence (no ``weights_converged``); run the
        scenario with :func:`simulate` for that.
    status : list of str
    stopped_at : ndarray
        Stop time (s) or NaN.
    weights : ndarray, shape (n_runs, n_weights)
    elapsed_s : float
    """

    names: list[str]
    metrics: dict[str, np.ndarray]
    status: list[str]
    stopped_at: np.ndarray
    weights: np.ndarray
    elapsed_s: float

    def to_frame(self) -> Any:
        """One row per run."""
        import pandas as pd

        df = pd.DataFrame(self.metrics)
        df.insert(0, "name", self.names)
        df["status"] = self.status
        df["stopped_at_s"] = self.stopped_at
        return df

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"names": self.names, "status": self.status, "stopped_at_s": self.stopped_at.tolist(),
                "metrics": {k: v.tolist() for k, v in self.metrics.items()},
                "elapsed_s": self.elapsed_s}


def simulate_batch(scenarios: Sequence[Scenario], *, threads: int | None = None,
                   allow_long: bool = False, batch_major: bool = True) -> BatchResult:
    """Run many closed loops in one compiled call (parallel over runs, no Python loop over
    time steps).

    The scenarios must share the time base and the FSNN basis (sweeps over gains,
    friction levels, references, seeds of the initial state...).

    Parameters
    ----------
    scenarios : sequence of Scenario
    threads : int, optional
        numba threads to use (default: numba's current setting).
    allow_long : bool
        Run even past :data:`MAX_STEPS` steps per run.

    batch_major : bool
        The runs it takes through the batch-major kernel (lanes over runs, phi shared when
        the FSNN inputs are exogenous; bit-identical to the per-run kernel; see
        :func:`fsnn_toolbox.sim.batch.run_stacked`), default; False: every run through the
        per-run kernel.

    Returns
    -------
    BatchResult
    """
    if not scenarios:
        raise ParameterError("simulate_batch needs at least one scenario")
    from .batch import family_key, run_stacked, stack_runs

    check_run_size(scenarios[:1], allow_long=allow_long)
    packs = [pack_scenario(s) for s in scenarios]
    for s, p in zip(scenarios, packs):
        if p.pm is not None:
            raise ParameterError(f"simulate_batch: scenario {s.name!r} has a model plant (plant.model); "
                                 "run it with simulate")
    p0 = packs[0]
    k0 = family_key(p0)
    for s, p in zip(scenarios, packs):
        k = family_key(p)
        if k[:2] != k0[:2]:
            raise ParameterError(f"simulate_batch: scenario {s.name!r} has another time base than "
                                 f"{scenarios[0].name!r}")
        if k[2:] != k0[2:]:
            raise ParameterError(f"simulate_batch: scenario {s.name!r} has another FSNN basis/inputs "
                                 f"than {scenarios[0].name!r}")
    out = run_stacked(stack_runs(packs), threads=threads, batch_major=batch_major)
    w = np.array(out.weights).reshape(len(packs), p0.w0.size)
    sums = [_summary(out.acc[i], w[i]) for i in range(len(packs))]
    metrics = {k: np.array([s[k] for s in sums]) for k in sums[0]}
    codes = out.status[:, L.ST_CODE].astype(int)
    return BatchResult(
        names=[s.name for s in scenarios], metrics=metrics,
        status=[L.STATUS_TEXT[c] for c in codes],
        stopped_at=np.where(codes > 0, out.status[:, L.ST_TIME], np.nan), weights=w,
        elapsed_s=out.elapsed_s,
    )
