"""Predicting friction-induced hunting: the describing function and the switch-model cycle.

Two predictions of the stick-slip limit cycle of a loop with integral action, to set beside
the simulation (:func:`fsnn_toolbox.sim.hunting.hunting`):

* :func:`df_prediction` -- classical describing-function analysis with python-control
  (:func:`control.describing_function_response`): the loop seen by the friction,
  ``L(s) = v / (-F) = s / (J s^2 + B s + C(s))`` (``C`` the controller from ``-q`` to the
  torque), closed by the *static* friction curve ``F(v)``.  For any passive curve
  (``F(v) v > 0``: Coulomb, Stribeck, LuGre's steady state, a fitted FSNN) the describing
  function is real and positive, so ``-1/N(A)`` lies on the negative real axis; a PID loop
  ``L(s) = s^2 / (J s^3 + (B + kd) s^2 + kp s + ki)`` crosses the real axis only at
  ``w = sqrt(kp / J)`` with ``L = +J / (kd + B - J ki / kp)`` (positive for every
  stabilising gain set), so the describing function predicts no limit cycle at all, while
  the loop hunts.  It fails because the cycle is made by *sticking*: while ``v = 0`` the
  friction is not a function of ``v`` (it balances the drive up to the static level), the
  velocity is far from sinusoidal, and the integrator, not the velocity, carries the loop
  to the next breakaway.
* :func:`switch_model_cycle` -- the exact limit cycle of the loop with the Coulomb +
  static ("switch") friction model: kinetic levels during slip, a static band
  ``[F(0-), F(0+)]`` at rest.  Slip phases are linear (solved by the matrix exponential,
  the stop located by root finding) and stick phases are a ramp of the integrator (the
  breakaway time in closed form), so the breakaway-to-breakaway map is computed exactly
  and iterated to its fixed point.  This is the piecewise-linear analysis of friction
  limit cycles (Olsson and Astrom 2001, "Friction generated limit cycles", IEEE TCST
  9(4); the algebraic analysis of Armstrong-Helouvry and Amin 1996, Automatica 32(5),
  for PID with Coulomb + static friction); the implementation here is the toolbox's own.
  No closed-form formula for the amplitude and period was found in a source that could be
  checked here, so none is quoted.  It holds where the kinetic friction during slip is
  close to a constant (a Stribeck velocity small against the slip speed); it ignores the
  pre-sliding (bristle) creep of LuGre while stuck.

:func:`static_band_from_model` gives the one-sided limits ``F(0-)``, ``F(0+)`` of a fitted
model file (its jump neurons at zero velocity), so a user's own axis and PID gains give
"expect hunting of amplitude A and period T" before the machine shows it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, ModelFileError, ParameterError

__all__ = ["hunting_check", "HuntingCheck", "loop_coefficients", "loop_linear_part", "df_prediction", "df_agrees",
           "switch_model_cycle", "SwitchCycle", "static_band_from_model", "friction_levels"]


# ---------------------------------------------------------------------------- the loop
def loop_coefficients(controller: Any) -> tuple[float, float, float, float, float]:
    """The controller as ``u = cy y + cv v + ci xi``, ``xi' = ay y + av v`` about a constant
    target (``y = q - q_target``).

    Parameters
    ----------
    controller : Controller
        ``pid``, ``spring``, ``pd``, or a ``cascade`` (P or PI velocity loop).

    Returns
    -------
    (cy, cv, ci, ay, av) : floats
    """
    c = controller
    if c.kind == "pid":
        return -c.kp, -c.kd, c.ki, -1.0, 0.0
    if c.kind == "spring":
        return -c.kp, -c.kd, 0.0, -1.0, 0.0
    if c.kind == "pd":
        return -c.kv * c.lam, -c.kv, 0.0, -1.0, 0.0
    if c.kind == "cascade":
        g = c.gain
        return -g * c.kv * c.kp, -g * c.kv, g * c.ki, -c.kp, -1.0
    raise ParameterError(f"hunting prediction: controller kind {c.kind!r} is not a fixed linear "
                         f"loop (use pid, spring, pd or cascade)")


def loop_linear_part(inertia: float, damping: float, controller: Any) -> Any:
    """``L(s) = v / (-F)``: the loop as seen by the friction force, a python-control
    transfer function.

    Parameters
    ----------
    inertia, damping : float
        ``J`` (kg m^2 or kg) and ``B`` of the plant.
    controller : Controller

    Returns
    -------
    control.TransferFunction
        ``s^2 / (J s^3 + (B - cv) s^2 - (cy + ci av) s - ci ay)`` (``ci = 0``: the
        second-order ``s / (J s^2 + (B - cv) s - cy)``).
    """
    import control as ct

    cy, cv, ci, ay, av = loop_coefficients(controller)
    J, B = float(inertia), float(damping)
    if ci == 0.0:
        return ct.tf([1.0, 0.0], [J, B - cv, -cy])
    return ct.tf([1.0, 0.0, 0.0], [J, B - cv, -(cy + ci * av), -ci * ay])


def df_prediction(L: Any, curve: Callable[[Any], Any], amplitudes: Any = None,
                  omega: Any = None) -> list[dict[str, float]]:
    """Limit cycles predicted by the describing function of a static friction curve.

    Parameters
    ----------
    L : LTI system
        The loop seen by the friction (:func:`loop_linear_part`), input ``-F``, output ``v``.
    curve : callable
        ``F(v)``, the static friction curve (N or N m at a velocity).
    amplitudes : array_like, optional
        Velocity amplitudes to try (default ``logspace(-4, 2, 60)``).
    omega : array_like, optional
        Frequencies, rad/s (default ``logspace(-3, 3, 600)``; python-control refines each
        intersection found on this grid).

    Returns
    -------
    list of dict
        One per intersection ``L(jw) N(A) = -1``: ``velocity_amplitude``,
        ``frequency_rad_s``, ``period_s`` and ``position_amplitude`` (``A / w``); empty when
        the describing function predicts no limit cycle.
    """
    import warnings

    import control as ct

    A = np.logspace(-4, 2, 60) if amplitudes is None else np.asarray(amplitudes, dtype=float)
    w = np.logspace(-3, 3, 600) if omega is None else np.asarray(omega, dtype=float)

    def F(x: float) -> float:
        return float(np.asarray(curve(np.array([x], dtype=float))).reshape(-1)[0])

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = ct.describing_function_response(L, F, A, omega=w, warn_nyquist=False)
    out = []
    for a, om in (resp.intersections if resp.intersections is not None else []):
        a, om = float(a), float(om)
        out.append({"velocity_amplitude": a, "frequency_rad_s": om, "period_s": 2 * math.pi / om,
                    "position_amplitude": a / om})
    return out


def df_agrees(prediction: list[dict[str, float]], hunting: bool, amplitude: float | None,
              period_s: float | None, rel_tol: float = 0.25) -> bool:
    """Whether a describing-function prediction matches what the simulation saw.

    Parameters
    ----------
    prediction : list of dict
        From :func:`df_prediction`.
    hunting : bool
        The simulation hunts.
    amplitude, period_s : float or None
        The simulated cycle.
    rel_tol : float
        Relative tolerance on amplitude and period.

    Returns
    -------
    bool
        True when both say "no cycle", or one predicted cycle matches the simulated one in
        amplitude and period within ``rel_tol``.
    """
    if not prediction:
        return not hunting
    if not hunting or amplitude is None or period_s is None:
        return False
    return any(abs(p["position_amplitude"] - amplitude) <= rel_tol * amplitude
               and abs(p["period_s"] - period_s) <= rel_tol * period_s for p in prediction)


# ---------------------------------------------------------------------------- switch model
@dataclass
class SwitchCycle:
    """The Coulomb + static ("switch") model's stick-slip cycle (:func:`switch_model_cycle`).

    Attributes
    ----------
    hunting : bool
        A limit cycle was reached (its breakaways repeat).
    amplitude, mean : float or None
        Half the peak-to-peak of ``q`` over the cycle, and the mean of its extremes.
    slip_interval_s, period_s : float or None
        Time between breakaways, and between breakaways in the same direction, s.
    stick_fraction : float or None
        Fraction of the cycle spent stuck.
    breakaways : list of (t, q, direction)
        Every breakaway of the iteration.
    reason : str
    levels : dict
        The friction levels used (static band, kinetic levels, viscous).
    """

    hunting: bool
    amplitude: float | None
    mean: float | None
    slip_interval_s: float | None
    period_s: float | None
    stick_fraction: float | None
    breakaways: list[tuple[float, float, int]] = field(repr=False)
    reason: str
    levels: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (without the breakaway list)."""
        return {k: getattr(self, k) for k in ("hunting", "amplitude", "mean", "slip_interval_s", "period_s",
                                               "stick_fraction", "reason", "levels")}


def switch_model_cycle(inertia: float, damping: float, controller: Any, *, static_band: tuple[float, float],
                       kinetic: tuple[float, float], viscous: float = 0.0, target: float = 1.0,
                       q0: float = 0.0, max_events: int = 400, rtol: float = 1e-7) -> SwitchCycle:
    """The exact stick-slip limit cycle of a linear loop with Coulomb + static friction.

    Parameters
    ----------
    inertia, damping : float
        ``J`` and ``B`` of the plant.
    controller : Controller
        A linear controller (:func:`loop_coefficients`); hunting needs integral action.
    static_band : (float, float)
        ``(F(0-), F(0+))``: at rest the axis stays stuck while the net drive lies in it
        (``F(0-) < 0 < F(0+)``).
    kinetic : (float, float)
        Kinetic friction levels while slipping backwards (< 0) and forwards (> 0).
    viscous : float
        Viscous friction coefficient during slip (added to ``damping``).
    target : float
        The constant reference.
    q0 : float
        Start position (at rest).
    max_events : int
        Most stick/slip phases to follow.
    rtol : float
        Relative repeat tolerance of the breakaway positions.

    Returns
    -------
    SwitchCycle
    """
    from scipy.linalg import expm
    from scipy.optimize import brentq

    fm, fp = (float(x) for x in static_band)
    km, kp_ = (float(x) for x in kinetic)
    if not (fm < 0 < fp and km < 0 < kp_):
        raise ParameterError(f"switch_model_cycle: need F(0-) < 0 < F(0+) and kinetic levels of "
                             f"both signs, got band {static_band!r}, kinetic {kinetic!r}")
    cy, cv, ci, ay, av = loop_coefficients(controller)
    J = float(inertia)
    Bt = float(damping) + float(viscous)
    levels = {"static_minus": fm, "static_plus": fp, "kinetic_minus": km, "kinetic_plus": kp_,
              "viscous": float(viscous)}
    A = np.array([[0.0, 1.0, 0.0], [cy / J, (cv - Bt) / J, ci / J], [ay, av, 0.0]])
    lam = np.abs(np.linalg.eigvals(A))
    lam = lam[lam > 0]
    dt = 0.02 / float(np.max(lam)) if lam.size else 1e-3
    t_max = 500.0 * (1.0 / float(np.min(lam)) if lam.size else 1.0)

    def mat(s: int) -> np.ndarray:
        M = np.zeros((4, 4))
        M[:3, :3] = A
        M[1, 3] = -(kp_ if s > 0 else km) / J
        return M

    mats = {s: mat(s) for s in (1, -1)}
    steps = {s: expm(mats[s] * dt) for s in (1, -1)}

    def advance(X: np.ndarray, s: int, tau: float) -> np.ndarray:
        return np.asarray(expm(mats[s] * tau) @ np.append(X, 1.0))[:3]

    t = 0.0
    X = np.array([q0 - target, 0.0, 0.0])
    ymin = ymax = X[0]
    br: list[tuple[float, float, int]] = []
    extremes: list[tuple[float, float, float]] = []  # (t, ymin, ymax) of each slip
    sticks: list[tuple[float, float]] = []
    for _ in range(max_events):
        # at rest: stuck or slipping at once
        y, xi = X[0], X[2]
        a0 = cy * y + ci * xi
        if fm <= a0 <= fp:
            rate = ci * ay * y
            if rate == 0.0:
                return SwitchCycle(False, None, None, None, None, None, br,
                                   f"no hunting: stuck for good at q = {y + target:.6g} (net drive {a0:.4g} "
                                   f"inside the static band and no integral action moving it)", levels)
            tb = (fp - a0) / rate if rate > 0 else (fm - a0) / rate
            sticks.append((t, tb))
            t += tb
            X = np.array([y, 0.0, xi + ay * y * tb])
            s = 1 if rate > 0 else -1
        else:
            s = 1 if a0 > fp else -1
        br.append((t, X[0] + target, s))
        # repeat test on breakaways in the same direction (two back)
        if len(br) >= 6 and all(abs(br[-k][1] - br[-k - 2][1]) <= rtol * max(1e-12, abs(br[-k][1] - target))
                                for k in (1, 2)):
            break
        if len(br) >= 6 and abs(br[-1][1] - target) < 1e-9 * max(1e-12, abs(br[0][1] - target)):
            return SwitchCycle(False, None, None, None, None, None, br,
                               "no hunting: the stick-slip cycles shrink towards the target", levels)
        # slip in direction s until the velocity returns to zero
        lo_y = hi_y = X[0]
        tau = 0.0
        Xa = np.append(X, 1.0)
        E = steps[s]
        vpeak = 0.0
        creeping = False
        while True:
            Xn = E @ Xa
            if Xn[1] * s <= 0.0:
                break
            Xa = Xn
            tau += dt
            lo_y, hi_y = min(lo_y, Xa[0]), max(hi_y, Xa[0])
            vpeak = max(vpeak, abs(Xa[1]))
            if abs(Xa[1]) <= 1e-12 * vpeak:
                # the slip's own equilibrium is reached without a stop (overdamped): at rest
                creeping = True
                break
            if tau > t_max:
                return SwitchCycle(False, None, None, None, None, None, br,
                                   "no stick: the axis keeps slipping (unstable or no friction cycle)", levels)
        X0 = Xa[:3].copy()
        if creeping:
            X = X0
            X[1] = 0.0
            t += tau
            extremes.append((t, lo_y, hi_y))
            continue

        def vel(d: float, X0: np.ndarray = X0, s: int = s) -> float:
            return float(advance(X0, s, d)[1])

        d = brentq(vel, 0.0, dt, xtol=1e-14) if vel(0.0) * s > 0 else 0.0
        X = advance(X0, s, d)
        X[1] = 0.0
        t += tau + d
        lo_y, hi_y = min(lo_y, X[0]), max(hi_y, X[0])
        extremes.append((t, lo_y, hi_y))
        ymin, ymax = min(ymin, lo_y), max(ymax, hi_y)
    else:
        return SwitchCycle(False, None, None, None, None, None, br,
                           f"undecided: the breakaways did not repeat within {max_events} events", levels)
    # the last full cycle: the last two slips
    lo = min(e[1] for e in extremes[-2:])
    hi = max(e[2] for e in extremes[-2:])
    period = br[-1][0] - br[-3][0]
    stick = sum(s_[1] for s_ in sticks[-2:])
    alternating = br[-1][2] != br[-2][2]
    return SwitchCycle(True, float(0.5 * (hi - lo)), float(0.5 * (hi + lo) + target), float(0.5 * period),
                       float(period if alternating else 0.5 * period), float(stick / period),
                       [(float(a), float(b), int(c)) for a, b, c in br],
                       f"stick-slip limit cycle of the switch model ({len(br)} breakaways to repeat "
                       f"within {rtol:g})", levels)


# ---------------------------------------------------------------------------- levels
def friction_levels(friction: Any) -> tuple[tuple[float, float], tuple[float, float], float]:
    """``(static band, kinetic levels, viscous)`` of a simulator friction model.

    Parameters
    ----------
    friction : FrictionModel
        Coulomb (with ``fs``), Stribeck, Karnopp, LuGre (its steady state).

    Returns
    -------
    ((F(0-), F(0+)), (-Fc, Fc), fv)
    """
    p = friction.params
    fc = float(p.get("fc", 0.0))
    fs = float(friction.breakaway) or fc
    fv = float(p.get("fv", p.get("sigma2", 0.0)))
    if not fc > 0:
        raise ParameterError(f"friction model {friction.name!r} has no Coulomb level for the switch model")
    return (-fs, fs), (-fc, fc), fv


def static_band_from_model(path: str | Path, velocity_input: str | None = None,
                           slip_velocity: float | None = None) -> dict[str, Any]:
    """The one-sided friction limits at zero velocity of a fitted model file, and its curve.

    The band is the forward model's (:meth:`fsnn_toolbox.sim.forward.ForwardModel.static_band`,
    the one the identified plant sticks in) when the file describes a plant (an acceleration
    term); otherwise the FSNN part evaluated with the velocity input at ``0+`` and ``0-``
    (``+-1e-12``: the jump neurons give the one-sided limits), every other input and linear
    regressor at zero — the same limits for a velocity-only friction model.

    Parameters
    ----------
    path : path-like
        A model file written by ``fsnn fit`` with a velocity input.
    velocity_input : str, optional
        The name of the velocity input (default: the only basis input).
    slip_velocity : float, optional
        Where the kinetic levels are read from (default 0.3 of the input domain's smaller
        half-width).

    Returns
    -------
    dict
        ``static_band`` (F(0-), F(0+)); ``kinetic`` and ``viscous``, the intercepts and
        the mean slope of lines fitted to the curve over ``v_slip <= |v| <= 3 v_slip`` on
        each side; ``curve`` (callable ``F(v)``); ``velocity_input``; ``slip_velocity``.
    """
    from ..model.modelfile import load_model

    m = load_model(path)
    names = list(m.inputs)
    if velocity_input is None:
        if len(names) != 1:
            raise ConfigError(f"{path}: the model has inputs {names}; name the velocity input")
        velocity_input = names[0]
    if velocity_input not in names:
        raise ConfigError(f"{path}: no input {velocity_input!r}; the model's inputs: {names}")
    j = names.index(velocity_input)
    ncol = len(m.columns)

    def curve(v: Any) -> np.ndarray:
        vv = np.atleast_1d(np.asarray(v, dtype=float))
        X = np.zeros((vv.size, ncol))
        X[:, j] = vv
        return np.asarray(m.predict(X), dtype=float)

    basis = m.estimator.basis_
    lo, hi = basis.domain[j]
    vs = float(slip_velocity) if slip_velocity is not None else 0.3 * min(abs(lo), abs(hi))
    f0 = curve(np.array([-1e-12, 1e-12]))
    try:
        from ..sim.forward import ForwardModel, forward_roles

        fm = ForwardModel.from_estimator(m.estimator, m.columns, forward_roles(m.columns, m.units))
        f0 = np.array(fm.static_band(0.0))
    except (ModelFileError, ValueError):  # no acceleration term: not a plant, the FSNN's limits
        pass
    # kinetic levels and viscous slope: a line F = F_k + f_v v fitted on each side over
    # [v_slip, 3 v_slip] (past the Stribeck drop, inside the domain)
    kin = []
    slopes = []
    for sgn in (-1.0, 1.0):
        vv = sgn * np.linspace(vs, min(3 * vs, 0.95 * (hi if sgn > 0 else -lo)), 41)
        coef = np.polyfit(vv, curve(vv), 1)
        slopes.append(float(coef[0]))
        kin.append(float(coef[1]))
    fv = max(0.0, 0.5 * (slopes[0] + slopes[1]))
    return {"static_band": (float(f0[0]), float(f0[1])), "kinetic": (kin[0], kin[1]), "viscous": fv,
            "curve": curve, "velocity_input": velocity_input, "slip_velocity": vs}


# ---------------------------------------------------------------------------- together
@dataclass
class HuntingCheck:
    """The simulated steady state beside the two predictions (:func:`hunting_check`).

    Attributes
    ----------
    simulation : HuntingResult or None
        From :func:`fsnn_toolbox.sim.hunting.hunting` (None with ``simulate=False``).
    df_prediction : list of dict or None
        Describing-function limit cycles (empty: none predicted; None: not computed, see
        ``notes``).
    df_agrees : bool or None
        The describing function matches the simulation (None without simulation or
        without a prediction).
    switch_model : SwitchCycle or None
        The Coulomb + static band cycle (None when the loop or reference does not allow it).
    friction_source : str
        Where the friction curve and band came from.
    notes : list of str
        Why a prediction was not made, in words.
    """

    simulation: Any
    df_prediction: list[dict[str, float]] | None
    df_agrees: bool | None
    switch_model: SwitchCycle | None
    friction_source: str
    notes: list[str] = field(default_factory=list)

    @property
    def expectation(self) -> str:
        """One sentence: what to expect on the machine (from the simulation; from the
        switch model when the friction came from a fitted model or nothing was simulated)."""
        sim = self.simulation
        if sim is not None and not self.friction_source.startswith("fitted model"):
            if sim.hunting:
                return (f"expect hunting of amplitude {sim.amplitude:.4g} and period {sim.period_s:.4g} s "
                        f"(slip every {sim.slip_interval_s:.4g} s)")
            return "expect no hunting"
        sw = self.switch_model
        if sw is not None and sw.hunting:
            return (f"expect hunting of amplitude {sw.amplitude:.4g} and period {sw.period_s:.4g} s "
                    f"(slip every {sw.slip_interval_s:.4g} s; switch model)")
        return "expect no hunting (switch model)" if sw is not None else "no prediction"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the simulation's fields at the top level, then the predictions."""
        d: dict[str, Any] = {}
        if self.simulation is not None:
            d.update(self.simulation.to_dict())
        d["df_prediction"] = self.df_prediction
        d["df_agrees"] = self.df_agrees
        d["switch_model"] = None if self.switch_model is None else self.switch_model.to_dict()
        d["friction_source"] = self.friction_source
        d["expectation"] = self.expectation
        d["notes"] = list(self.notes)
        return d


def hunting_check(scenario: Any, *, model_file: str | Path | None = None, velocity_input: str | None = None,
                  simulate: bool = True, duration: float | None = None,
                  transient_s: float | None = None, progress: Any = None) -> HuntingCheck:
    """Simulate a loop past its transient and set the predictions beside it.

    Parameters
    ----------
    scenario : Scenario
        The loop; the predictions need a constant target (reference ``step`` or
        ``none``) and a linear controller (``pid``, ``spring``, ``pd``, ``cascade``).
    model_file : path-like, optional
        A fitted model file: its static band and curve replace the scenario's friction in
        the predictions (the identified axis; the simulation keeps the scenario's plant).
    velocity_input : str, optional
        The model's velocity input name (default its only input).
    simulate : bool
        Run the simulation too (default); False gives the predictions alone.
    duration, transient_s : float, optional
        Passed to :func:`fsnn_toolbox.sim.hunting.hunting`.
    progress : callable, optional
        Passed to :func:`fsnn_toolbox.sim.hunting.hunting` (called with each run's length).

    Returns
    -------
    HuntingCheck
    """
    from ..sim.hunting import hunting

    notes: list[str] = []
    sim = hunting(scenario, duration=duration, transient_s=transient_s, progress=progress)[0] if simulate else None
    pl = scenario.plant
    ctrl = scenario.controller
    ref = scenario.reference
    curve: Callable[[Any], Any] | None = None
    band = kin = None
    fv = 0.0
    info = getattr(pl, "model_info", None)
    if model_file is None and info and info.get("file"):
        # the plant is a fitted model: its own static band and curve feed the predictions
        model_file = info["file"]
    if model_file is not None:
        mb = static_band_from_model(model_file, velocity_input)
        curve, band, kin, fv = mb["curve"], mb["static_band"], mb["kinetic"], mb["viscous"]
        source = (f"fitted model {model_file}: F(0-) = {band[0]:.4g}, F(0+) = {band[1]:.4g}, kinetic "
                  f"{kin[0]:.4g} / {kin[1]:.4g} and viscous {fv:.4g} (fitted over {mb['slip_velocity']:.4g} "
                  f"<= |v| <= {3 * mb['slip_velocity']:.4g}), with the scenario's J and B")
        levels = [*band, *kin, fv]
        if not all(math.isfinite(x) and abs(x) < 1e100 for x in levels):
            notes.append("the fitted model's friction levels are not finite numbers of a usable size: "
                         "nothing to predict")
            curve = band = kin = None
        elif max(abs(x) for x in levels) == 0.0:
            notes.append("the fitted model's friction is zero near v = 0: nothing to predict")
            curve = band = kin = None
    else:
        fr = pl.effective_friction
        if fr is None:
            source = "no friction"
            notes.append("the plant has no friction: nothing to predict")
        else:
            curve = fr
            source = f"scenario friction {fr!r}"
            try:
                band, kin, fv = friction_levels(fr)
            except ParameterError as exc:
                notes.append(f"switch model: {exc}")
    target: float | None = None
    if ref.kind == "step":
        target = float(ref.params.get("offset", 0.0) + ref.params.get("gain", 1.0) * ref.params["value"])
    elif ref.kind == "none":
        target = float(ref.params.get("offset", 0.0))
    else:
        notes.append(f"predictions need a constant target (reference kind step or none), not {ref.kind!r}")
    df: list[dict[str, float]] | None = None
    sw: SwitchCycle | None = None
    try:
        L = loop_linear_part(pl.inertia, pl.damping, ctrl)
    except ParameterError as exc:
        notes.append(str(exc))
        L = None
    if L is not None and curve is not None and target is not None:
        df = df_prediction(L, curve)
        if band is not None and kin is not None:
            try:
                sw = switch_model_cycle(pl.inertia, pl.damping, ctrl, static_band=band, kinetic=kin,
                                        viscous=fv, target=target, q0=float(scenario.initial["q"]))
            except ParameterError as exc:
                notes.append(f"switch model: {exc}")
    agrees = None if (sim is None or df is None) else df_agrees(df, sim.hunting, sim.amplitude, sim.period_s)
    return HuntingCheck(sim, df, agrees, sw, source, notes)
