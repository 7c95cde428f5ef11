"""python-control blocks: the wheel and the PD + FSNN controller as ``control.nlsys``.

The adaptation law is the controller's state (like python-control's
``examples/mrac_siso_lyapunov.py``), so a python-control user can ``interconnect`` the
blocks with their own (filters, observers, disturbances) and run
``control.input_output_response``.  The update and output functions call the sim
stage's compiled functions (:func:`~fsnn_toolbox.sim._kernels.control_law`,
:func:`~fsnn_toolbox.sim._kernels.friction_curve`): there is no second copy of the
physics.

Signals: the plant has inputs ``tau, d`` (N m), states ``q, q_dot`` (and ``z`` for
LuGre), outputs ``q, q_dot``; the controller has inputs ``q, q_dot``, states ``W[i]``
(or ``theta[J], theta[B], theta[Fc]``), output ``tau``.  The reference ``q_d(t)`` is
generated inside the controller from the scenario.

Jump friction (Coulomb, Stribeck, Karnopp) makes python-control's variable-step solvers
fail or crawl: use a smooth model (``TanhCoulomb``) there, and the toolbox's
:func:`~fsnn_toolbox.sim.simulate` for stick-slip.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import MissingExtraError, ParameterError
from ..model.kernels import basis_kernel_args
from . import _kernels as K
from . import layout as L
from .scenario import Scenario
from .simulator import pack_scenario

__all__ = ["plant_nlsys", "controller_nlsys", "closed_loop_nlsys"]


def _has_state(fkind: int) -> bool:
    """The friction kind integrates an internal state ``z`` (its ``n_states``)."""
    from .friction import kind_of

    cls = kind_of(fkind)
    return cls is not None and cls.n_states > 0


def _control() -> Any:
    try:
        import control
    except ImportError:  # pragma: no cover
        raise MissingExtraError("python-control interop needs python-control: pip install control") from None
    return control


def plant_nlsys(scenario: Scenario, name: str = "plant", dt: float | None = None) -> Any:
    """The wheel ``J q'' + B q' + F(q') = sat(tau) + d`` as a ``control.nlsys``.

    Parameters
    ----------
    scenario : Scenario
        Its plant (inertia, damping, friction with the normal force, torque limit).
    name : str
        System name.
    dt : float, optional
        Make a discrete-time block with this period (s): the input is held over the
        period and the plant advanced by the toolbox's exact stick-slip step (any friction,
        jumps included).  ``None``: continuous time.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``tau, d``; states ``q, q_dot`` (+ ``z`` for LuGre); outputs ``q, q_dot``.
    """
    ct = _control()
    pk = pack_scenario(scenario)
    if pk.pm is not None:
        from ..errors import ConfigError

        raise ConfigError(f"{scenario.name}: plant_nlsys does not take a model plant (plant.model); "
                          "simulate it with fsnn simulate")
    J, B, tmax = float(pk.pp[L.PP_J]), float(pk.pp[L.PP_B]), float(pk.pp[L.PP_TAU_MAX])
    fkind, fp = pk.fkind, pk.fp
    lugre = _has_state(pk.fkind)  # a friction state z (LuGre's bristles)

    def upd(t: float, x: np.ndarray, u: np.ndarray, params: dict[str, Any]) -> np.ndarray:
        v = float(x[1])
        z = float(x[2]) if lugre else 0.0
        tau = min(max(float(u[0]), -tmax), tmax)
        fr = K.friction_curve(fkind, fp, v, z)
        acc = (tau + float(u[1]) - B * v - fr) / J
        if lugre:
            return np.array([v, acc, K.friction_state_rate(fkind, fp, v, z)])
        return np.array([v, acc])

    def out(t: float, x: np.ndarray, u: np.ndarray, params: dict[str, Any]) -> np.ndarray:
        return np.array([x[0], x[1]])

    states = ["q", "q_dot", "z"] if lugre else ["q", "q_dot"]
    if dt is not None:
        nsub = int(pk.tb[L.TB_N_SUB])
        tmp = np.empty(2)

        def upd_d(t: float, x: np.ndarray, u: np.ndarray, params: dict[str, Any]) -> np.ndarray:
            xx = np.array([x[0], x[1], x[2] if lugre else 0.0])
            tau = min(max(float(u[0]), -tmax), tmax)
            K.plant_step(fkind, fp, J, B, tau + float(u[1]), float(dt), nsub, xx, tmp)
            return xx if lugre else xx[:2]

        return ct.nlsys(upd_d, out, inputs=["tau", "d"], outputs=["q", "q_dot"], states=states,
                        name=name, dt=dt)
    return ct.nlsys(upd, out, inputs=["tau", "d"], outputs=["q", "q_dot"], states=states, name=name)


def law_rate(w: np.ndarray, gains: np.ndarray, phi: np.ndarray, r: float, lawp: np.ndarray) -> np.ndarray:
    """``W' = F (phi r - sigma W - kappa |r| W)``, zero while ``|r| < d0``, without the outward
    radial part on the sphere ``||W|| = w_max`` (``lawp``: :data:`~fsnn_toolbox.sim.layout.LAW_NAMES`).

    Parameters
    ----------
    w, gains, phi : ndarray
        Weights, adaptation gains ``F`` and features.
    r : float
        Filtered error, rad/s.
    lawp : ndarray
        ``[sigma, kappa, w_max (<= 0: none), d0]`` (``LAW_*``).

    Returns
    -------
    ndarray
        ``W'``.
    """
    if abs(r) < lawp[L.LAW_DEAD_ZONE]:
        return np.zeros(w.shape[0])
    dw = gains * (phi * r - (lawp[L.LAW_SIGMA] + lawp[L.LAW_KAPPA] * abs(r)) * w)
    wmax = lawp[L.LAW_W_MAX]
    if wmax > 0:
        n2 = float(w @ w)
        if n2 >= wmax * wmax:
            radial = float(w @ dw)
            if radial > 0:
                dw = dw - radial / n2 * w
    return dw


def controller_nlsys(scenario: Scenario, name: str = "controller", dt: float | None = None) -> Any:
    """The scenario's controller (PD, inverse dynamics, PD + FSNN, regressor, exact) as a
    ``control.nlsys`` with the adaptation law as its states (continuous time, or sampled
    with period ``dt``: ``W[k+1] = W[k] + dt F (phi r - ...)``, as the sampled simulator).

    ``W' = F (phi(x) r - sigma W - kappa |r| W)`` (zero while ``|r| < d0``); the
    projection on ``||W|| <= w_max`` removes the outward radial component on the sphere.

    Parameters
    ----------
    scenario : Scenario
        Its controller, weight law and reference (and the plant's values for the estimates).
    name : str
        System name.
    dt : float, optional
        Sample period (s) of a discrete-time block; ``None``: continuous time.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``q, q_dot``; states ``W[i]`` / ``theta[...]`` (none for fixed controllers);
        output ``tau``.
    """
    ct = _control()
    pk = pack_scenario(scenario)
    if scenario.controller.has_integral:
        raise ParameterError("controller_nlsys: integral action (pid, PI cascade) is not available "
                             "as a python-control block; simulate it with fsnn_toolbox.sim.simulate")
    if pk.ckind == L.CK_EXACT and _has_state(pk.fkind):
        raise ParameterError("controller_nlsys: exact compensation of a friction with an internal "
                             "state (LuGre) needs the plant's state; not available as a separate block")
    bargs = basis_kernel_args(pk.basis)
    work_size = int(bargs[-1])
    bargs = bargs[:-1]
    nw = pk.w0.size
    work = np.empty(max(work_size, 1))
    phi = np.empty(max(nw, 1))
    xin = np.empty(max(pk.xsel.size, 1))
    rs = np.empty(3)
    cout = np.empty(L.N_CL)
    lawp = pk.lawp
    gains = pk.gains

    def evaluate(t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        K.signal_eval(pk.rkind, pk.rp, float(t), rs)
        w = np.ascontiguousarray(x, dtype=np.float64) if nw else np.zeros(0)
        K.control_law(pk.ckind, pk.cp, pk.pp, pk.fkind, pk.fp, float(u[0]), float(u[1]), 0.0, 0.0, rs,
                      pk.xsel, xin, *bargs, work, w, phi, cout)
        return w

    def upd(t: float, x: np.ndarray, u: np.ndarray, params: dict[str, Any]) -> np.ndarray:
        if not nw:
            return np.zeros(0)
        w = evaluate(t, x, u)
        return law_rate(w, gains, phi[:nw], cout[L.CL_R], lawp)

    def out(t: float, x: np.ndarray, u: np.ndarray, params: dict[str, Any]) -> np.ndarray:
        evaluate(t, x, u)
        return np.array([cout[L.CL_TAU]])

    if pk.ckind == L.CK_REGRESSOR:
        states: list[str] = ["theta[J]", "theta[B]", "theta[Fc]"]
    else:
        states = [f"W[{i}]" for i in range(nw)]
    if dt is not None:
        def upd_d(t: float, x: np.ndarray, u: np.ndarray, params: dict[str, Any]) -> np.ndarray:
            if not nw:
                return np.zeros(0)
            w = evaluate(t, x, u).copy()
            K._adapt(w, gains, phi, cout[L.CL_R], lawp, float(dt))
            return w

        return ct.nlsys(upd_d, out, inputs=["q", "q_dot"], outputs=["tau"], states=states or 0,
                        name=name, dt=dt)
    return ct.nlsys(upd, out, inputs=["q", "q_dot"], outputs=["tau"], states=states or 0, name=name)


def closed_loop_nlsys(scenario: Scenario, dt: float | None = None) -> Any:
    """The plant and the controller ``interconnect``-ed: input ``d`` (disturbance torque),
    outputs ``q, q_dot, tau``.  With ``dt``: the sampled loop (both blocks discrete), the
    same loop step for step as :func:`~fsnn_toolbox.sim.simulate` in ``sampled`` mode with
    ``sample_period = step = dt`` (and a zero disturbance).

    Use with ``control.input_output_response(sys, T, U, X0)``; the initial state is
    ``[q0, q_dot0, (z0,) W0...]`` (see :func:`initial_state`).

    Parameters
    ----------
    scenario : Scenario
    dt : float, optional
        Sample period (s) of a discrete-time loop; ``None``: continuous time.

    Returns
    -------
    control.InterconnectedSystem
    """
    ct = _control()
    plant = plant_nlsys(scenario, dt=dt)
    ctrl = controller_nlsys(scenario, dt=dt)
    return ct.interconnect([plant, ctrl], inplist=["plant.d"], inputs=["d"],
                           outlist=["plant.q", "plant.q_dot", "controller.tau"],
                           outputs=["q", "q_dot", "tau"], name="closed_loop")


def initial_state(scenario: Scenario) -> np.ndarray:
    """Initial state of :func:`closed_loop_nlsys`.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    ndarray
        ``[q0, q_dot0, (z0,) W0...]``.
    """
    pk = pack_scenario(scenario)
    x = [scenario.initial["q"], scenario.initial["q_dot"]]
    if _has_state(pk.fkind):
        x.append(scenario.initial["z"])
    return np.concatenate([np.array(x), pk.w0])


__all__ += ["initial_state"]
