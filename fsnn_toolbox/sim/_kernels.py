"""The compiled closed-loop kernel: the one implementation of the sim stage's physics.

:func:`closed_loop` runs one closed loop (plant, friction, reference, controller,
weight law) over a fixed time grid; :func:`closed_loop_batch` runs many of them in
parallel (``numba.prange`` over runs).  Both keep their plain-Python twin as
``.py_func`` (the test oracle).  The Fourier features come from
:func:`fsnn_toolbox.model._kernels.phi_row` (the one implementation of the basis).

Numerical scheme (``mode``)
---------------------------
0  continuous-time controller, *exact* plant step.  The controller is evaluated at
   the start of each step of length ``h``; its torque is split as ``a - k v`` where
   ``k`` is its velocity-feedback gain (``K_v + J_hat lam``), so that within the step
   the plant ``J v' = a + d - (B + k) v - F(v)`` is solved exactly for Coulomb,
   viscous and Karnopp friction (exponentials, with the zero-velocity event located
   in closed form and sticking while ``|a + d| <= F_s``); for Stribeck and tanh
   friction by RK4 sub-steps with the zero crossing located by bisection; for LuGre by
   linearly implicit Euler sub-steps of ``(v, z)``; for a fitted-model plant
   (``FK_MODEL``: the friction of a model file, FSNN and jump neurons included) by
   :func:`_interval`, the forward model's stick-slip step, with ``k`` added to its
   slopes.  The weights are integrated by explicit Euler with the same ``h``.
1  continuous-time controller, classical RK4 of the whole loop (plant + weights),
   smooth friction only (none, viscous, tanh, tanh_stribeck), in ``n_sub`` sub-steps of
   ``h / n_sub`` per step (the simulator picks ``n_sub`` from the loop's fastest
   eigenvalue, friction slope included, or refuses the step).  Used to cross-check
   python-control; refused for jump friction (RK4 erases it at low speed).
2  sampled-data controller: period ``T = steps_per_sample h``, zero-order hold,
   the plant integrated exactly (as in mode 0, with ``k = 0``) between samples; the
   weights are updated once per sample, ``W += T F (phi r - ...)``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .._jitcache import guard_cache
from ..model import kernels as _model_kernels
from . import layout as L
from . import rloop as _rloop
from .friction import dispatch as _friction_dispatch
from .friction import stepping as _stepping
from .layout import N_ACC, N_SIGNALS, SIGNAL_NAMES, STATUS_TEXT
from .rloop import torque_error

# The one implementation of the basis (model stage), compiled here with inline="always" so
# that the per-step call does not pay the array-argument reference counting of a call
# boundary (about 2x on the 17-neuron loop).  Same source, same features bit for bit.
_phi_row_dispatcher = _model_kernels.phi_row
phi_row = nb.njit(cache=True, nogil=True, inline="always")(
    getattr(_phi_row_dispatcher, "py_func", _phi_row_dispatcher))  # plain function when JIT is off

__all__ = ["FK_MODEL", "friction_dir", "closed_loop", "scratch_size", "closed_loop_batch", "control_law", "friction_curve",
           "plant_step", "friction_state_rate", "signal_eval", "hunting_figures", "trace_start", "N_SIGNALS", "SIGNAL_NAMES", "N_ACC",
           "STATUS_TEXT"]

_JIT = {"cache": True, "nogil": True}
_INLINE = {"cache": True, "nogil": True, "inline": "always"}

_TAU_BLOWUP = 1e9


# --------------------------------------------------------------------------- signals
@nb.njit(**_INLINE)
def signal_eval(kind, p, t, out):  # pragma: no cover
    """Signal value and its first two time derivatives into ``out[0:3]``.

    kind 0: zero; 1: multisine ``p = [offset, n, A1, w1, ph1, ...]``
    (``offset + sum A sin(w t + ph)``); 2: ramp ``p = [offset, rate]``;
    3: linear chirp ``p = [offset, A, w0, w1, T]`` (``A sin(w0 t + (w1 - w0) t^2 / (2T))``);
    4: a logged signal, linear interpolation ``p = [dt, n, x(n), x'(n), x''(n)]`` on the
    uniform grid ``t_k = k dt`` (held at the last sample past it);
    5: a logged signal, zero-order hold ``p = [dt, n, x(n)]`` (derivatives zero);
    6: step ``p = [offset, value, time]`` (``offset`` before ``time``, ``value`` from it on;
    derivatives zero: the step's impulse is not fed forward).
    """
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    if kind == 1:
        out[0] = p[0]
        n = int(p[1])
        for i in range(n):
            a = p[2 + 3 * i]
            w = p[3 + 3 * i]
            ph = p[4 + 3 * i]
            s = math.sin(w * t + ph)
            c = math.cos(w * t + ph)
            out[0] += a * s
            out[1] += a * w * c
            out[2] -= a * w * w * s
    elif kind == 2:
        out[0] = p[0] + p[1] * t
        out[1] = p[1]
    elif kind == 3:
        a = p[1]
        w0 = p[2]
        k = (p[3] - p[2]) / p[4]
        th = w0 * t + 0.5 * k * t * t
        wt = w0 + k * t
        s = math.sin(th)
        c = math.cos(th)
        out[0] = p[0] + a * s
        out[1] = a * wt * c
        out[2] = a * (k * c - wt * wt * s)
    elif kind == 4:
        n = int(p[1])
        x = t / p[0]
        i = int(math.floor(x)) if x > 0.0 else 0
        if i >= n - 1:
            i = n - 2
            f = 1.0
        else:
            f = x - i if x > 0.0 else 0.0
        for j in range(3):
            a = p[2 + j * n + i]
            out[j] = a + f * (p[3 + j * n + i] - a)
    elif kind == 5:
        n = int(p[1])
        # the sample at or before t; a time within 1 % of the step before grid point k
        # reads sample k (logsignal.GRID_TOLERANCE: the run's step and the log's fitted
        # one differ in the last digits, which must not shift a sample)
        x = t / p[0] + 0.01
        i = int(math.floor(x)) if x > 0.0 else 0
        if i > n - 1:
            i = n - 1
        out[0] = p[2 + i]
    elif kind == 6:
        out[0] = p[1] if t >= p[2] else p[0]


# --------------------------------------------------------------------------- friction
# Every friction kind's physics lives in its own module of sim/friction (curve, static band,
# plant step); the integer dispatch over the registered kinds is generated from the registry
# (sim/friction/dispatch.py) and inlined here: one compiled loop for every kind.
_FD = _friction_dispatch.load()
friction_curve = _FD.friction_curve
_friction_actual = _FD.friction_actual
plant_step = _FD.plant_step
friction_state_rate = _FD.state_rate
# the exact linear step and its stop time (sim/friction/stepping.py), under their old names
_lin_advance = _stepping.lin_advance
_time_to_zero = _stepping.time_to_zero


# --------------------------------------------------------------------------- fitted plant
# The friction of a fitted model file (fsnn_toolbox.sim.forward.ForwardModel) and its exact
# stick-slip interval: the one implementation, used by the forward simulation
# (sim/_forward.py) and by the closed loop (friction kind FK_MODEL).  Not inlined: inlining
# the RK4 stages (four friction evaluations, each with the basis inlined) into the interval
# loop made the first compile take minutes on a loaded machine.
_CALL = {"cache": True, "nogil": True}
#: friction kind code of a fitted-model plant (``[plant] model``)
FK_MODEL = 8


@nb.njit(**_CALL)
def friction_dir(s, v, q, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx, jkind,
                 jvs, w, xin, work, phi):  # pragma: no cover
    """Friction ``F_s(v, q)`` in the direction ``s`` (+1 or -1); ``c0, c1 = [+, -]``."""
    k = 0 if s > 0.0 else 1
    f = c0[k] + c1[k] * v
    if use_phi:
        for i in range(xsel.shape[0]):
            xin[i] = q if xsel[i] == 0 else v
        phi_row(xin, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, phi)
        base = phi.shape[0] - jidx.shape[0]
        for j in range(jidx.shape[0]):
            if jkind[j] == 0:
                phi[base + j] = s
            else:
                r = xin[jidx[j]] / jvs[j]
                phi[base + j] = s * math.exp(-r * r)
        acc = 0.0
        for i in range(phi.shape[0]):
            acc += w[i] * phi[i]
        f += acc
    return f


@nb.njit(**_CALL)
def _rk4_dir(s, q, v, u, m, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
             jkind, jvs, w, xin, work, phi, h, out):  # pragma: no cover
    k1 = (u - friction_dir(s, v, q, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form,
                           jidx, jkind, jvs, w, xin, work, phi)) / m
    q2 = q + 0.5 * h * v
    v2 = v + 0.5 * h * k1
    k2 = (u - friction_dir(s, v2, q2, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form,
                           jidx, jkind, jvs, w, xin, work, phi)) / m
    q3 = q + 0.5 * h * v2
    v3 = v + 0.5 * h * k2
    k3 = (u - friction_dir(s, v3, q3, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form,
                           jidx, jkind, jvs, w, xin, work, phi)) / m
    q4 = q + h * v3
    v4 = v + h * k3
    k4 = (u - friction_dir(s, v4, q4, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form,
                           jidx, jkind, jvs, w, xin, work, phi)) / m
    out[0] = q + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    out[1] = v + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@nb.njit(**_CALL)
def _breakaway(u, q, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx, jkind, jvs,
               w, xin, work, phi):  # pragma: no cover
    """Direction in which a body at rest leaves under ``u`` (0: it stays stuck)."""
    fp = friction_dir(1.0, 0.0, q, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
                      jkind, jvs, w, xin, work, phi)
    fn = friction_dir(-1.0, 0.0, q, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
                      jkind, jvs, w, xin, work, phi)
    up = u - fp  # > 0: the drive beats the friction of positive motion
    dn = fn - u  # > 0: the drive beats the friction of negative motion
    if up > 0.0 and up >= dn:
        return 1.0
    if dn > 0.0:
        return -1.0
    return 0.0


@nb.njit(**_CALL)
def _interval(q, v, u, dt, m, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
              jkind, jvs, w, nsub, xin, work, phi, tmp, x):  # pragma: no cover
    """Advance ``(q, v)`` over one log interval ``dt`` under the held drive ``u`` into ``x``."""
    trem = dt
    h = dt / nsub
    for _ in range(4 * nsub + 16):
        if trem <= 0.0:
            break
        if v == 0.0:
            s = _breakaway(u, q, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
                           jkind, jvs, w, xin, work, phi)
            if s == 0.0:
                break  # stuck for the rest of the interval: u is constant over it
        else:
            s = 1.0 if v > 0.0 else -1.0
        if not use_phi:
            k = 0 if s > 0.0 else 1
            b = u - c0[k]
            tz = _time_to_zero(v, b, c1[k], m) if v != 0.0 else math.inf
            if tz >= trem:
                _lin_advance(q, v, b, c1[k], m, trem, tmp)
                q = tmp[0]
                v = tmp[1]
                if v * s < 0.0:  # round-off past the stop
                    v = 0.0
                trem = 0.0
                break
            _lin_advance(q, v, b, c1[k], m, tz, tmp)
            q = tmp[0]
            v = 0.0
            trem -= tz
            continue
        hh = h if h < trem else trem
        _rk4_dir(s, q, v, u, m, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
                 jkind, jvs, w, xin, work, phi, hh, tmp)
        if tmp[1] * s > 0.0:
            q = tmp[0]
            v = tmp[1]
            trem -= hh
            if not (abs(v) < math.inf and abs(q) < math.inf):
                break
            continue
        # the body stops inside the sub-step: bisection on the step length
        a = 0.0
        b2 = hh
        for _ in range(50):
            mid = 0.5 * (a + b2)
            _rk4_dir(s, q, v, u, m, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form,
                     jidx, jkind, jvs, w, xin, work, phi, mid, tmp)
            if tmp[1] * s > 0.0:
                a = mid
            else:
                b2 = mid
        _rk4_dir(s, q, v, u, m, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
                 jkind, jvs, w, xin, work, phi, b2, tmp)
        q = tmp[0]
        v = 0.0
        trem -= b2
    x[0] = q
    x[1] = v


@nb.njit(**_INLINE)
def _model_step(pm, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """Advance ``x = [q, v, z]`` of a fitted-model plant by ``dt`` under the constant force
    ``a`` and the extra linear damping ``c`` (plant damping plus the controller's velocity
    gain in continuous mode): :func:`_interval` with the slopes ``c1_s + c``.

    ``pm = (c0, c1, c1_work, use_phi, xsel, center, omega, lo, hi, nh, form, jidx, jkind,
    jvs, w, xin, work, phi)`` (:meth:`fsnn_toolbox.sim.plant.Plant.model_args`)."""
    c1 = pm[1]
    c1e = pm[2]
    c1e[0] = c1[0] + c
    c1e[1] = c1[1] + c
    _interval(x[0], x[1], a, dt, J, pm[0], c1e, pm[3], pm[4], pm[5], pm[6], pm[7], pm[8], pm[9],
              pm[10], pm[11], pm[12], pm[13], pm[14], nsub, pm[15], pm[16], pm[17], tmp, x)


@nb.njit(**_INLINE)
def _model_friction(pm, q, v, a):  # pragma: no cover
    """Friction of a fitted-model plant acting at ``(q, v)`` under the net applied force
    ``a``: the curve ``F_s(v, q)`` in slip; at rest ``a`` itself inside the static band
    ``[F_-(0, q), F_+(0, q)]``, the band's edge outside it."""
    if v != 0.0:
        s = 1.0 if v > 0.0 else -1.0
        return friction_dir(s, v, q, pm[0], pm[1], pm[3], pm[4], pm[5], pm[6], pm[7], pm[8],
                            pm[9], pm[10], pm[11], pm[12], pm[13], pm[14], pm[15], pm[16], pm[17])
    fp = friction_dir(1.0, 0.0, q, pm[0], pm[1], pm[3], pm[4], pm[5], pm[6], pm[7], pm[8],
                      pm[9], pm[10], pm[11], pm[12], pm[13], pm[14], pm[15], pm[16], pm[17])
    fn = friction_dir(-1.0, 0.0, q, pm[0], pm[1], pm[3], pm[4], pm[5], pm[6], pm[7], pm[8],
                      pm[9], pm[10], pm[11], pm[12], pm[13], pm[14], pm[15], pm[16], pm[17])
    if a > fp:
        return fp
    if a < fn:
        return fn
    return a


# --------------------------------------------------------------------------- control
@nb.njit(**_INLINE)
def control_law(ckind, cp, pp, fkind, fp, q, v, z, xi, rs, xsel, xin,
                center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, w, phi, out):  # pragma: no cover
    """Evaluate the controller at one instant.

    ``rs = [q_d, q_d', q_d'']``; ``cp``, ``pp`` and the controller kinds as named in
    :mod:`fsnn_toolbox.sim.layout` (``CP_*``, ``PP_*``, ``CK_*``).  Controller kinds: 0 open loop, 1 PD (``K_v r``),
    2 partial inverse dynamics, 3 PD + FSNN (with the partial inverse dynamics),
    4 regressor adaptive (``theta = [J, B, Fc]``), 5 exact compensation, 6 spring-damper
    (``kp e + kd e'``), 7 the drive's cascade ``G kv (kp e - q')`` with
    ``cp = [G kv, kp, 0, 0, kp, kv]`` (so ``r = e' + kp e``), 8 cascade + FSNN, 9 PID
    ``kp e + kd e' + ki xi`` with ``cp = [0, 0, 0, 0, kp, kd, ki, xi_max, conditional]``.
    ``xi`` is the integrator state (``int e dt`` for PID; ``int (kp e - q') dt`` for a
    cascade with a PI velocity loop, ``cp[6] = G ki``: added only when ``cp[6] != 0``, so
    a cascade without ``ki`` gives the same bits as before).  Fills
    ``phi`` (features or regressor) and writes
    ``out`` (``CL_*``) ``= [tau (saturated), tau_pd, tau_adaptive, k (velocity gain inside
    tau), r, e, e']``.
    """
    kv = cp[L.CP_KV]
    lam = cp[L.CP_LAM]
    e = rs[0] - q
    ed = rs[1] - v
    r = ed + lam * e
    tau_pd = kv * r
    tau_ad = 0.0
    k = kv
    tau = 0.0
    if ckind == L.CK_OPEN_LOOP:
        tau_pd = 0.0
        k = 0.0
    elif ckind == L.CK_PD:
        tau = tau_pd
    elif ckind == L.CK_INVERSE_DYNAMICS or ckind == L.CK_PD_FSNN or ckind == L.CK_CASCADE or ckind == L.CK_CASCADE_FSNN:
        if ckind == L.CK_CASCADE or ckind == L.CK_CASCADE_FSNN:
            tau_pd = kv * (lam * e - v)
            if cp.shape[0] > L.CP_KI and cp[L.CP_KI] != 0.0:
                tau_pd += cp[L.CP_KI] * xi
            tau = tau_pd
            k = kv
        else:
            tau = cp[L.CP_J_HAT] * (rs[2] + lam * ed) + cp[L.CP_B_HAT] * (rs[1] + lam * e) + tau_pd
            k = kv + cp[L.CP_J_HAT] * lam
        if ckind == L.CK_PD_FSNN or ckind == L.CK_CASCADE_FSNN:
            for i in range(xsel.shape[0]):
                code = xsel[i]
                if code == 0:
                    xin[i] = q
                elif code == 1:
                    xin[i] = v
                elif code == 2:
                    xin[i] = rs[0]
                elif code == 3:
                    xin[i] = rs[1]
                elif code == 4:
                    xin[i] = rs[2]
                elif code == 5:
                    xin[i] = e
                elif code == 6:
                    xin[i] = ed
                else:
                    xin[i] = r
            phi_row(xin, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, phi)
            # four partial sums: the dot product is latency-bound otherwise (same order in
            # the Python twin, so still bit-identical)
            n = phi.shape[0]
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            s3 = 0.0
            n4 = n - n % 4
            for i in range(0, n4, 4):
                s0 += w[i] * phi[i]
                s1 += w[i + 1] * phi[i + 1]
                s2 += w[i + 2] * phi[i + 2]
                s3 += w[i + 3] * phi[i + 3]
            for i in range(n4, n):
                s0 += w[i] * phi[i]
            tau_ad = (s0 + s1) + (s2 + s3)
            tau += tau_ad
    elif ckind == L.CK_REGRESSOR:
        phi[0] = rs[2] + lam * ed
        phi[1] = rs[1] + lam * e
        phi[2] = 1.0 if rs[1] > 0.0 else (-1.0 if rs[1] < 0.0 else 0.0)
        tau_ad = w[0] * phi[0] + w[1] * phi[1] + w[2] * phi[2]
        tau = tau_ad + tau_pd
        k = kv + w[0] * lam
    elif ckind == L.CK_EXACT:
        # the true friction at the measured velocity; at rest, in the desired direction
        tau_ad = friction_curve(fkind, fp, v if v != 0.0 else rs[1], z)
        tau = pp[L.PP_J] * (rs[2] + lam * ed) + pp[L.PP_B] * (rs[1] + lam * e) + tau_ad + tau_pd
        k = kv + pp[L.PP_J] * lam
    elif ckind == L.CK_PID:
        tau_pd = cp[L.CP_KP] * e + cp[L.CP_KD] * ed + cp[L.CP_KI] * xi
        tau = tau_pd
        k = cp[L.CP_KD]
    else:
        tau_pd = cp[L.CP_KP] * e + cp[L.CP_KD] * ed
        tau = tau_pd
        k = cp[L.CP_KD]
    tmax = pp[L.PP_TAU_MAX]
    if tau > tmax:
        tau = tmax
        k = 0.0
    elif tau < -tmax:
        tau = -tmax
        k = 0.0
    out[L.CL_TAU] = tau
    out[L.CL_TAU_PD] = tau_pd
    out[L.CL_TAU_AD] = tau_ad
    out[L.CL_K] = k
    out[L.CL_R] = r
    out[L.CL_E] = e
    out[L.CL_E_DOT] = ed


@nb.njit(**_INLINE)
def _adapt(w, gains, phi, r, lawp, dt):  # pragma: no cover
    """One explicit-Euler step of ``W' = F (phi r - sigma W - kappa |r| W)`` with the dead
    zone (no adaptation while ``|r| < d0``) and the projection onto ``||W|| <= w_max``
    (``lawp``: ``LAW_*``; ``w_max <= 0``: none)."""
    if abs(r) < lawp[L.LAW_DEAD_ZONE]:
        return
    sig = lawp[L.LAW_SIGMA] + lawp[L.LAW_KAPPA] * abs(r)
    for i in range(w.shape[0]):
        w[i] += dt * gains[i] * (phi[i] * r - sig * w[i])
    wmax = lawp[L.LAW_W_MAX]
    if wmax > 0.0:
        n2 = 0.0
        for i in range(w.shape[0]):
            n2 += w[i] * w[i]
        if n2 > wmax * wmax:
            f = wmax / math.sqrt(n2)
            for i in range(w.shape[0]):
                w[i] *= f


@nb.njit(**_INLINE)
def _integrate(ckind, cp, pp, cl, v, xi, dt):  # pragma: no cover
    """One explicit-Euler step of the integrator ``xi' = e`` (PID) or ``xi' = kp e - q'``
    (the cascade's PI velocity loop), with the anti-windup options: ``cp[L.CP_XI_MAX] > 0``
    clamps ``|xi|``; ``cp[L.CP_CONDITIONAL] != 0`` is conditional integration (the integrator
    holds while the torque is at its limit and the error would drive it further).  ``cl`` is
    the controller output of this step (``CL_*``)."""
    if ckind == L.CK_PID:
        ein = cl[L.CL_E]
    else:
        ein = cp[L.CP_LAM] * cl[L.CL_E] - v
    if cp[L.CP_CONDITIONAL] != 0.0 and abs(cl[L.CL_TAU]) >= pp[L.PP_TAU_MAX] and ein * cl[L.CL_TAU] > 0.0:
        return
    xi[0] += dt * ein
    lim = cp[L.CP_XI_MAX]
    if lim > 0.0:
        if xi[0] > lim:
            xi[0] = lim
        elif xi[0] < -lim:
            xi[0] = -lim


@nb.njit(**_JIT)
def _rhs(t, q, v, w, ckind, cp, pp, fkind, fp, rkind, rp, dkind, dp, gains, lawp, xsel, xin,
         center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, phi, rs, ds, cout, dw):  # pragma: no cover
    """Closed-loop derivative for the RK4 mode: returns ``v'`` and writes ``W'`` into ``dw``."""
    signal_eval(rkind, rp, t, rs)
    signal_eval(dkind, dp, t, ds)
    control_law(ckind, cp, pp, fkind, fp, q, v, 0.0, 0.0, rs, xsel, xin,
                center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, w, phi, cout)
    r = cout[L.CL_R]
    for i in range(w.shape[0]):
        dw[i] = 0.0
    if w.shape[0] > 0 and not abs(r) < lawp[L.LAW_DEAD_ZONE]:
        sig = lawp[L.LAW_SIGMA] + lawp[L.LAW_KAPPA] * abs(r)
        for i in range(w.shape[0]):
            dw[i] = gains[i] * (phi[i] * r - sig * w[i])
    fr = friction_curve(fkind, fp, v, 0.0)
    return (cout[L.CL_TAU] + ds[0] - pp[L.PP_B] * v - fr) / pp[L.PP_J]


# --------------------------------------------------------------------------- the loop
@nb.njit(**_INLINE)
def trace_start(log_every, h, t_last, n_log):  # pragma: no cover
    """First log row kept in the velocity trace of the hunting figures: three rows before
    the first log instant ``t = j log_every h >= t_last`` (a slip onset counts after a stick
    of >= 3 rows), at least 0."""
    j = int(t_last / (log_every * h)) if t_last > 0.0 else 0
    if j > n_log:
        j = n_log
    while j > 0 and ((j - 1) * log_every) * h >= t_last:
        j -= 1
    while j < n_log and (j * log_every) * h < t_last:
        j += 1
    return j - 3 if j > 3 else 0


@nb.njit(**_JIT)
def hunting_figures(acc, vtr, jb, log_every, h, t_last):  # pragma: no cover
    """The hunting accumulators of a finished run (as :mod:`fsnn_toolbox.sim.hunting`):
    slip onsets after a stick of >= 3 log instants with ``|q'| <= 0.01 max|q'|``, counted
    from ``t_last`` on, and the times of the first and last (``ACC_SLIPS_LAST``,
    ``ACC_SLIP_FIRST``, ``ACC_SLIP_LAST``).  ``vtr`` holds ``q'`` of the log rows from
    ``jb`` (:func:`trace_start`) on; the run logged ``acc[L.ACC_N]`` rows."""
    vth = 0.01 * acc[L.ACC_V_MAX]
    rows = int(acc[L.ACC_N])
    nsl = 0
    t1 = math.nan
    t2 = math.nan
    run = 0
    for j in range(jb, rows):
        t = (j * log_every) * h
        if abs(vtr[j - jb]) <= vth:
            run += 1
        else:
            if run >= 3 and t >= t_last:
                nsl += 1
                if nsl == 1:
                    t1 = t
                t2 = t
            run = 0
    acc[L.ACC_SLIPS_LAST] = nsl
    acc[L.ACC_SLIP_FIRST] = t1
    acc[L.ACC_SLIP_LAST] = t2


@nb.njit(**_INLINE)
def accumulate(acc, tf, fx, t, q, v, e, e_dot, r, tau, tau_ad, fr, dist, qd_dot, qd_ddot, lam):  # pragma: no cover
    """Add one log instant to a run's figures (``acc``, named by ``layout.ACC_*``): the one
    place the single-run and the batch-major kernels accumulate them."""
    acc[L.ACC_SSE] += e * e
    acc[L.ACC_N] += 1.0
    if t <= tf[L.TF_FIRST_END]:
        acc[L.ACC_SSE_FIRST] += e * e
        acc[L.ACC_N_FIRST] += 1.0
    if t >= tf[L.TF_LAST_START]:
        acc[L.ACC_SSE_LAST] += e * e
        acc[L.ACC_N_LAST] += 1.0
        dfr = tau_ad - fr
        acc[L.ACC_SSE_FRICTION_LAST] += dfr * dfr
        if abs(e) > acc[L.ACC_MAX_E_LAST]:
            acc[L.ACC_MAX_E_LAST] = abs(e)
        if abs(r) > acc[L.ACC_SUP_R_LAST]:
            acc[L.ACC_SUP_R_LAST] = abs(r)
        if q < acc[L.ACC_Q_MIN_LAST]:
            acc[L.ACC_Q_MIN_LAST] = q
        if q > acc[L.ACC_Q_MAX_LAST]:
            acc[L.ACC_Q_MAX_LAST] = q
    if abs(e) > acc[L.ACC_MAX_E]:
        acc[L.ACC_MAX_E] = abs(e)
    acc[L.ACC_SS_TAU] += tau * tau
    if abs(tau) > acc[L.ACC_MAX_TAU]:
        acc[L.ACC_MAX_TAU] = abs(tau)
    if v == 0.0:
        acc[L.ACC_N_STUCK] += 1.0
    if abs(v) > acc[L.ACC_V_MAX]:
        acc[L.ACC_V_MAX] = abs(v)
    if t >= fx[L.FX_T_EPS]:
        # the torque error the r-loop sees: friction - FSNN - disturbance, and the
        # partial inverse dynamics' mismatch (J - J_hat)(q_d'' + lam e') + (B - B_hat)(q_d' + lam e)
        d = abs(torque_error(fr, tau_ad, dist, e, e_dot, qd_dot, qd_ddot, lam,
                             fx[L.FX_DJ], fx[L.FX_DB]))
        if d > acc[L.ACC_EPS_REALISED]:
            acc[L.ACC_EPS_REALISED] = d


@nb.njit(_nrt=False, **_JIT)
def _loop_core(pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
               center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size,
               tb, tf, fx, x0, w, log, wlog, acc, vtr, status, scratch, pm=None):  # pragma: no cover
    """The loop of :func:`closed_loop` without the runtime (no allocation, no reference
    counting in the hot loop): ``scratch`` holds every work array (:func:`scratch_size`).

    Parameters (all arrays, float64 unless said; their entries are named in
    :mod:`fsnn_toolbox.sim.layout`)
    ----------
    pp : ``PP_*`` (``J, B, tau_max, v_blowup``)
    fkind, fp : friction kind code and parameters (already scaled by the normal force)
    rkind, rp, dkind, dp : reference and disturbance signals (see :func:`signal_eval`)
    ckind, cp : controller kind (``CK_*``) and parameters (``CP_*``)
    lawp, gains : ``LAW_*`` and the per-weight adaptation gains
    xsel : int64, FSNN input codes (0 q, 1 q', 2 q_d, 3 q_d', 4 q_d'', 5 e, 6 e', 7 r)
    center .. jvs, work_size : the basis (:func:`fsnn_toolbox.model.kernels.basis_kernel_args`)
    tb : int64 ``TB_*`` (``start, stop``: the chunk of steps to run, ``0, n_steps`` for all)
    tf : ``TF_*`` (``h``, the end of the first and the start of the last metric window)
    fx : ``FX_*`` (the realised torque error's window start and model mismatch)
    x0 : ``X_*``
    w : adaptive weights (in/out)
    log : (n_log, N_SIGNALS) output, or (n_log, N_SIGNALS + 1) to log the integrator state
    ``xi`` as a last column; wlog : (n_wlog, len(w)) weight history
    acc : (N_ACC,) accumulators at the log instants (``ACC_*``; the hunting ones are filled
    by :func:`hunting_figures` afterwards); vtr : ``q'`` of the log rows from
    :func:`trace_start` on (length 0: not kept); status : ``ST_*``
    pm : tuple, optional
        A fitted-model plant (``fkind = FK_MODEL``; see :func:`_model_step`): its friction
        and the work arrays it needs (allocated by the caller).  None for every other
        friction kind (the branch is compiled out).
    """
    # the basis shape code as a compile-time constant: one compiled loop per basis shape
    # (model._kernels.shape_code), the basis loops unroll; the same features bit for bit
    nb.literally(form)
    n_steps = tb[L.TB_N_STEPS]
    mode = tb[L.TB_MODE]
    sps = tb[L.TB_STEPS_PER_SAMPLE]
    log_every = tb[L.TB_LOG_EVERY]
    nsub = tb[L.TB_N_SUB]
    wlog_every = tb[L.TB_WLOG_EVERY]
    store = tb[L.TB_STORE_LOG]
    h = tf[L.TF_H]
    J = pp[L.PP_J]
    B = pp[L.PP_B]
    vmax = pp[L.PP_V_BLOWUP]
    lam = cp[L.CP_LAM]
    nw = w.shape[0]
    ws = max(work_size, 1)
    o = 0
    work = scratch[o:o + ws]
    o += ws
    phi = scratch[o:o + max(nw, 1)]
    o += max(nw, 1)
    xin = scratch[o:o + max(xsel.shape[0], 1)]
    o += max(xsel.shape[0], 1)
    rs = scratch[o + L.SCR_RS:o + L.SCR_RS + 3]
    ds = scratch[o + L.SCR_DS:o + L.SCR_DS + 3]
    cout = scratch[o + L.SCR_COUT:o + L.SCR_COUT + L.N_CL]
    x = scratch[o + L.SCR_X:o + L.SCR_X + 3]
    cl = scratch[o + L.SCR_CL:o + L.SCR_CL + L.N_CL]
    xi = scratch[o + L.SCR_XI:o + L.SCR_XI + 1]
    o += L.N_SCR_FIXED
    w1 = scratch[o:o + nw]
    k1 = scratch[o + nw:o + 2 * nw]
    k2 = scratch[o + 2 * nw:o + 3 * nw]
    k3 = scratch[o + 3 * nw:o + 4 * nw]
    k4 = scratch[o + 4 * nw:o + 5 * nw]
    # the plant step's output and its memo of the full step's exponentials (_lin_advance)
    tmp = scratch[o + 5 * nw:o + 5 * nw + L.SCR_TMP]
    # a chunk [start, stop) of the run; the state, weights, accumulators and scratch carry
    # over between chunks, which start at multiples of the sample period
    start = tb[L.TB_START] if tb.shape[0] > L.TB_STOP else 0
    stop = tb[L.TB_STOP] if tb.shape[0] > L.TB_STOP else n_steps
    if start == 0:
        x[L.X_Q] = x0[L.X_Q]
        x[L.X_V] = x0[L.X_V]
        x[L.X_Z] = x0[L.X_Z]
        xi[0] = 0.0
        status[L.ST_CODE] = 0.0
        status[L.ST_TIME] = 0.0
        for i in range(acc.shape[0]):
            acc[i] = 0.0
        acc[L.ACC_Q_MIN_LAST] = math.inf
        acc[L.ACC_Q_MAX_LAST] = -math.inf
    jb = trace_start(log_every, h, tf[L.TF_LAST_START], n_steps // log_every + 1) if vtr.shape[0] > 0 else 0
    a_held = 0.0
    k_held = 0.0
    # integral action: PID, or a cascade with a PI velocity loop
    has_int = ckind == L.CK_PID or ((ckind == L.CK_CASCADE or ckind == L.CK_CASCADE_FSNN)
                                  and cp.shape[0] > L.CP_KI and cp[L.CP_KI] != 0.0)
    log_int = log.shape[1] > N_SIGNALS
    ilog = (start + log_every - 1) // log_every
    iw = (start + wlog_every - 1) // wlog_every if wlog_every > 0 else 0
    for step in range(start, stop + 1):
        if step == stop and stop < n_steps:
            break
        t = step * h
        signal_eval(rkind, rp, t, rs)
        signal_eval(dkind, dp, t, ds)
        q = x[L.X_Q]
        v = x[L.X_V]
        is_sample = mode != L.MODE_SAMPLED or step % sps == 0
        if is_sample:
            control_law(ckind, cp, pp, fkind, fp, q, v, x[L.X_Z], xi[0], rs, xsel, xin,
                        center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, w, phi, cout)
            for i in range(L.N_CL):
                cl[i] = cout[i]
            tau = cout[L.CL_TAU]
            if not (abs(tau) <= _TAU_BLOWUP):
                status[L.ST_CODE] = 3.0
                status[L.ST_TIME] = t
                return ilog
        else:
            # held torque; log the errors at this instant
            e = rs[0] - q
            ed = rs[1] - v
            cl[L.CL_R] = ed + lam * e
            cl[L.CL_E] = e
            cl[L.CL_E_DOT] = ed
        if step % log_every == 0:
            e = cl[L.CL_E]
            dist = ds[0]
            if pm is not None:
                fr = _model_friction(pm, q, v, cl[L.CL_TAU] + dist - B * v)
            else:
                fr = _friction_actual(fkind, fp, v, x[L.X_Z], cl[L.CL_TAU] + dist - B * v)
            if store != 0 and ilog < log.shape[0]:
                wn = 0.0
                for i in range(nw):
                    wn += w[i] * w[i]
                row = log[ilog]
                row[L.LOG_T] = t
                row[L.LOG_Q] = q
                row[L.LOG_Q_DOT] = v
                row[L.LOG_Q_D] = rs[0]
                row[L.LOG_Q_D_DOT] = rs[1]
                row[L.LOG_E] = e
                row[L.LOG_E_DOT] = cl[L.CL_E_DOT]
                row[L.LOG_R] = cl[L.CL_R]
                row[L.LOG_TAU] = cl[L.CL_TAU]
                row[L.LOG_TAU_PD] = cl[L.CL_TAU_PD]
                row[L.LOG_TAU_FSNN] = cl[L.CL_TAU_AD]
                row[L.LOG_FRICTION] = fr
                row[L.LOG_DISTURBANCE] = dist
                row[L.LOG_W_NORM] = math.sqrt(wn)
                row[L.LOG_Z] = x[L.X_Z]
                if log_int:
                    row[L.LOG_INTEGRAL] = xi[0]
            if ilog >= jb and ilog - jb < vtr.shape[0]:
                vtr[ilog - jb] = v
            ilog += 1
            accumulate(acc, tf, fx, t, q, v, e, cl[L.CL_E_DOT], cl[L.CL_R], cl[L.CL_TAU], cl[L.CL_TAU_AD],
                       fr, dist, rs[1], rs[2], lam)
        if wlog_every > 0 and step % wlog_every == 0 and iw < wlog.shape[0]:
            for i in range(nw):
                wlog[iw, i] = w[i]
            iw += 1
        if step == n_steps:
            break
        if mode == L.MODE_RK4:
            # classical RK4 of (q, v, W), smooth friction only, in nsub sub-steps of h / nsub
            # (the simulator picks nsub from the loop's fastest eigenvalue)
            hs = h / nsub
            for isub in range(nsub):
                ts = t + isub * hs
                q = x[L.X_Q]
                v = x[L.X_V]
                for i in range(nw):
                    w1[i] = w[i]
                a1 = _rhs(ts, q, v, w1, ckind, cp, pp, fkind, fp, rkind, rp, dkind, dp, gains, lawp,
                          xsel, xin, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, phi,
                          rs, ds, cout, k1)
                qa = q + 0.5 * hs * v
                va = v + 0.5 * hs * a1
                for i in range(nw):
                    w1[i] = w[i] + 0.5 * hs * k1[i]
                a2 = _rhs(ts + 0.5 * hs, qa, va, w1, ckind, cp, pp, fkind, fp, rkind, rp, dkind, dp,
                          gains, lawp, xsel, xin, center, omega, lo, hi, nh, form, jidx, jkind, jvs,
                          work, phi, rs, ds, cout, k2)
                qb = q + 0.5 * hs * va
                vb = v + 0.5 * hs * a2
                for i in range(nw):
                    w1[i] = w[i] + 0.5 * hs * k2[i]
                a3 = _rhs(ts + 0.5 * hs, qb, vb, w1, ckind, cp, pp, fkind, fp, rkind, rp, dkind, dp,
                          gains, lawp, xsel, xin, center, omega, lo, hi, nh, form, jidx, jkind, jvs,
                          work, phi, rs, ds, cout, k3)
                qc = q + hs * vb
                vc = v + hs * a3
                for i in range(nw):
                    w1[i] = w[i] + hs * k3[i]
                a4 = _rhs(ts + hs, qc, vc, w1, ckind, cp, pp, fkind, fp, rkind, rp, dkind, dp,
                          gains, lawp, xsel, xin, center, omega, lo, hi, nh, form, jidx, jkind, jvs,
                          work, phi, rs, ds, cout, k4)
                x[L.X_Q] = q + hs / 6.0 * (v + 2.0 * va + 2.0 * vb + vc)
                x[L.X_V] = v + hs / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
                for i in range(nw):
                    w[i] += hs / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                if lawp[L.LAW_W_MAX] > 0.0:
                    _adapt(w, gains, phi, 0.0, lawp, 0.0)
        else:
            if is_sample:
                if mode == L.MODE_CONTINUOUS:
                    k_held = cl[L.CL_K]
                    a_held = cl[L.CL_TAU] + k_held * v
                else:
                    k_held = 0.0
                    a_held = cl[L.CL_TAU]
                if nw > 0 and (ckind == L.CK_PD_FSNN or ckind == L.CK_REGRESSOR or ckind == L.CK_CASCADE_FSNN):
                    _adapt(w, gains, phi, cl[L.CL_R], lawp, h if mode == L.MODE_CONTINUOUS else h * sps)
                if has_int:
                    _integrate(ckind, cp, pp, cl, v, xi, h if mode == L.MODE_CONTINUOUS else h * sps)
            # the disturbance is exogenous: its midpoint value over the step
            signal_eval(dkind, dp, t + 0.5 * h, ds)
            if pm is not None:
                _model_step(pm, J, B + k_held, a_held + ds[0], h, nsub, x, tmp)
            else:
                plant_step(fkind, fp, J, B + k_held, a_held + ds[0], h, nsub, x, tmp)
        if not (math.isfinite(x[L.X_Q]) and math.isfinite(x[L.X_V])):
            status[L.ST_CODE] = 1.0
            status[L.ST_TIME] = t + h
            return ilog
        if not abs(x[L.X_V]) <= vmax:
            status[L.ST_CODE] = 2.0
            status[L.ST_TIME] = t + h
            return ilog
        if nw > 0 and not math.isfinite(w[0]):
            status[L.ST_CODE] = 4.0
            status[L.ST_TIME] = t + h
            return ilog
    return ilog


@nb.njit(**_JIT)
def scratch_size(work_size, nw, n_inputs):  # pragma: no cover
    """Length of the ``scratch`` array of :func:`_loop_core`."""
    return max(work_size, 1) + max(nw, 1) + max(n_inputs, 1) + L.N_SCR_FIXED + 5 * nw + L.SCR_TMP


@nb.njit(**_JIT)
def closed_loop(pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
                center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size,
                tb, tf, fx, x0, w, log, wlog, acc, vtr, status, pm=None):  # pragma: no cover
    """Run one closed loop; see the module docstring for the scheme.  Returns the number of
    logged rows.  The arguments are those of :func:`_loop_core` (documented there), less
    ``scratch``, which is allocated here.
    """
    scratch = np.zeros(scratch_size(work_size, w.shape[0], xsel.shape[0]))
    return _loop_core(pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
                      center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size,
                      tb, tf, fx, x0, w, log, wlog, acc, vtr, status, scratch, pm)


@nb.njit(parallel=True, **_JIT)
def closed_loop_batch(pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
                      center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size,
                      tb, tf, fx, x0, w, acc, status):  # pragma: no cover
    """Many closed loops in parallel: every per-run argument has a leading run axis
    (``pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, fx, x0, w, acc,
    status``); the basis and the time base are shared.  Logs are not stored: each run's
    figures are its accumulators (``acc[i]``, :data:`fsnn_toolbox.sim.layout.ACC_NAMES`,
    the hunting ones included).  A run's figures depend on its own arguments only (not on
    the thread count or on the other runs of the batch)."""
    n = pp.shape[0]
    log = np.empty((1, N_SIGNALS))
    wlog = np.empty((1, w.shape[1]))
    tbb = tb.copy()
    tbb[L.TB_WLOG_EVERY] = 0
    tbb[L.TB_STORE_LOG] = 0
    if tbb.shape[0] > L.TB_STOP:
        tbb[L.TB_START] = 0
        tbb[L.TB_STOP] = tbb[L.TB_N_STEPS]
    log_every = tbb[L.TB_LOG_EVERY]
    n_log = tbb[L.TB_N_STEPS] // log_every + 1
    jb = trace_start(log_every, tf[L.TF_H], tf[L.TF_LAST_START], n_log)
    for i in nb.prange(n):
        vtr = np.empty(n_log - jb)
        closed_loop(pp[i], fkind[i], fp[i], rkind[i], rp[i], dkind[i], dp[i], ckind[i], cp[i],
                    lawp[i], gains[i], xsel, center, omega, lo, hi, nh, form, jidx, jkind, jvs,
                    work_size, tbb, tf, fx[i], x0[i], w[i], log, wlog, acc[i], vtr, status[i])
        hunting_figures(acc[i], vtr, jb, log_every, tf[L.TF_H], tf[L.TF_LAST_START])


# numba's cache does not see changes in other files: the basis (model stage), the layout's
# constants, the r-loop's torque error and the friction kinds (through their generated
# dispatch, which registers the kinds' modules) are compiled in (see fsnn_toolbox._jitcache)
guard_cache(__name__, [_model_kernels, L, _rloop, _FD, _stepping])
