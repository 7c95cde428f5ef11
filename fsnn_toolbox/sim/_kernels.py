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
import os

import numba as nb
import numpy as np

from .._jitcache import drop_stale_cache
from ..model._kernels import phi_row as _phi_row_dispatcher

# numba keys a cache on the source file of the cached function only; the loop below compiles
# ``phi_row`` (from the model stage) into itself, so an edit there must drop this cache
drop_stale_cache(__file__, [os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "model",
                                         "_kernels.py")])

# The one implementation of the basis (model stage), compiled here with inline="always" so
# that the per-step call does not pay the array-argument reference counting of a call
# boundary (about 2x on the 17-neuron loop).  Same source, same features bit for bit.
phi_row = nb.njit(cache=True, nogil=True, inline="always")(
    getattr(_phi_row_dispatcher, "py_func", _phi_row_dispatcher))  # plain function when JIT is off

__all__ = ["FK_MODEL", "friction_dir", "closed_loop", "scratch_size", "closed_loop_batch", "control_law", "friction_curve",
           "plant_step", "signal_eval", "N_SIGNALS", "SIGNAL_NAMES", "N_ACC", "STATUS_TEXT"]

_JIT = {"cache": True, "nogil": True}
_INLINE = {"cache": True, "nogil": True, "inline": "always"}

#: logged columns, in order
SIGNAL_NAMES = ("t", "q", "q_dot", "q_d", "q_d_dot", "e", "e_dot", "r", "tau", "tau_pd",
                "tau_fsnn", "friction", "disturbance", "w_norm", "z")
N_SIGNALS = len(SIGNAL_NAMES)
#: accumulators: sse_all, n_all, sse_first, n_first, sse_last, n_last, sse_fric_last, max|e|
N_ACC = 8
STATUS_TEXT = {
    0: "ok",
    1: "the plant state (q, q_dot) became non-finite",
    2: "the velocity exceeded the blow-up limit",
    3: "the control torque became non-finite or exceeded the blow-up limit",
    4: "the adaptive weights became non-finite",
}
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
        # the sample at or before t (a hair of tolerance so t = k dt lands on sample k)
        x = t / p[0] + 1e-9
        i = int(math.floor(x)) if x > 0.0 else 0
        if i > n - 1:
            i = n - 1
        out[0] = p[2 + i]
    elif kind == 6:
        out[0] = p[1] if t >= p[2] else p[0]


# --------------------------------------------------------------------------- friction
@nb.njit(**_INLINE)
def _slip_force(kind, fp, s, v):  # pragma: no cover
    """Kinetic friction in slip with direction ``s`` (Stribeck and tanh kinds), N m."""
    if kind == 6:
        return fp[0] * math.tanh(v / fp[5]) + fp[4] * v
    g = fp[0] + (fp[1] - fp[0]) * math.exp(-(abs(v) / fp[2]) ** fp[3])
    if kind == 7:
        return g * math.tanh(v / fp[5]) + fp[4] * v
    return s * g + fp[4] * v


@nb.njit(**_INLINE)
def friction_curve(kind, fp, v, z):  # pragma: no cover
    """Friction torque as a function of the velocity (and the LuGre state ``z``),
    ``sign(0) = 0``: what an ideal compensator that measures ``v`` would apply, N m."""
    if kind == 0:
        return 0.0
    s = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    if kind == 1 or kind == 2:
        return s * fp[0] + fp[4] * v
    if kind == 4:
        if abs(v) < fp[6]:
            return 0.0
        return s * fp[0] + fp[4] * v
    if kind == 5:
        g = fp[0] + (fp[1] - fp[0]) * math.exp(-(v / fp[2]) ** 2)
        zd = v - fp[7] * abs(v) * z / g
        return fp[7] * z + fp[8] * zd + fp[4] * v
    if kind == 3:
        if s == 0.0:
            return 0.0
    return _slip_force(kind, fp, s, v)


@nb.njit(**_INLINE)
def _friction_actual(kind, fp, v, z, a):  # pragma: no cover
    """Friction acting at a state under the net applied torque ``a`` (sticking balances
    ``a`` up to the breakaway level), N m."""
    if (kind == 1 or kind == 3 or kind == 4) and v == 0.0:
        if abs(a) <= fp[1]:
            return a
        s = 1.0 if a > 0.0 else -1.0
        return s * fp[1]
    if kind == 4 and abs(v) < fp[6]:
        if abs(a) <= fp[1]:
            return a
    return friction_curve(kind, fp, v, z)


# --------------------------------------------------------------------------- exact step
@nb.njit(**_INLINE)
def _lin_advance(q, v, b, c, J, t, out):  # pragma: no cover
    """Exact solution of ``J v' = b - c v``, ``q' = v`` over ``t`` into ``out[0:2]``."""
    k = c / J
    x = k * t
    if abs(x) < 1e-9:
        acc = (b - c * v) / J
        out[0] = q + v * t + 0.5 * acc * t * t
        out[1] = v + acc * t
        return
    vinf = b / c
    if out.shape[0] >= 5 and out[2] == x:
        # the exponentials of the last step of this length (out[2:5] = x, e, em1: a caller's
        # memo, the batch-major kernel's; the same numbers as computing them again)
        e = out[3]
        em1 = out[4]
    else:
        e = math.exp(-x)
        em1 = -math.expm1(-x)
        if out.shape[0] >= 5:
            out[2] = x
            out[3] = e
            out[4] = em1
    out[1] = vinf + (v - vinf) * e
    out[0] = q + vinf * t + (v - vinf) * em1 / k


@nb.njit(**_INLINE)
def _time_to_zero(v, b, c, J):  # pragma: no cover
    """Time for ``J v' = b - c v`` to reach ``v = 0`` from ``v != 0`` (inf if never)."""
    if abs(c) * 1e-12 * abs(v) >= abs(b) or b == 0.0:
        return math.inf
    if c == 0.0:
        t = -v * J / b
        return t if t > 0.0 else math.inf
    vinf = b / c
    arg = -v / vinf
    if arg <= -1.0:
        return math.inf
    t = math.log1p(arg) * J / c
    if t > 0.0 and math.isfinite(t):
        return t
    return math.inf


@nb.njit(**_INLINE)
def _rk4_slip(kind, fp, s, q, v, a, c, J, dt, out):  # pragma: no cover
    """One RK4 step of ``J v' = a - c v - F_slip(s, v)``, ``q' = v``."""
    k1 = (a - c * v - _slip_force(kind, fp, s, v)) / J
    v2 = v + 0.5 * dt * k1
    k2 = (a - c * v2 - _slip_force(kind, fp, s, v2)) / J
    v3 = v + 0.5 * dt * k2
    k3 = (a - c * v3 - _slip_force(kind, fp, s, v3)) / J
    v4 = v + dt * k3
    k4 = (a - c * v4 - _slip_force(kind, fp, s, v4)) / J
    out[0] = q + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    out[1] = v + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@nb.njit(**_INLINE)
def plant_step(kind, fp, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """Advance the plant state ``x = [q, v, z]`` by ``dt`` under the constant torque ``a``
    and the linear damping ``c`` (``J v' = a - c v - F``), in place.

    Sticking (Coulomb, Stribeck, Karnopp): a wheel at rest stays at rest while
    ``|a| <= F_s``, and leaves in the direction of ``a`` otherwise.
    """
    q = x[0]
    v = x[1]
    if kind == 0 or kind == 2 or kind == 1 or kind == 4:
        cc = c + fp[4]
        fc = fp[0] if kind != 2 else 0.0
        fs = fp[1] if kind != 2 else 0.0
        if kind == 2:
            _lin_advance(q, v, a, cc, J, dt, tmp)
            x[0] = tmp[0]
            x[1] = tmp[1]
            return
        if kind == 0:
            _lin_advance(q, v, a, c, J, dt, tmp)
            x[0] = tmp[0]
            x[1] = tmp[1]
            return
        if kind == 4 and v != 0.0 and abs(v) < fp[6] and abs(a) <= fs:
            v = 0.0  # Karnopp: inside the band the body sticks
        trem = dt
        for _ in range(6):
            if v == 0.0:
                if abs(a) <= fs:
                    break
                s = 1.0 if a > 0.0 else -1.0
            else:
                s = 1.0 if v > 0.0 else -1.0
            b = a - s * fc
            if v != 0.0 and cc >= 0.0 and abs(v) * J >= 2.0 * trem * abs(b - cc * v):
                # no stop within trem: |v'| is largest at the start (cc >= 0), so the time to
                # zero is >= 2 trem; the branch below is the same without the log1p
                tz = math.inf
            else:
                tz = _time_to_zero(v, b, cc, J) if v != 0.0 else math.inf
            if tz >= trem:
                _lin_advance(q, v, b, cc, J, trem, tmp)
                q = tmp[0]
                v = tmp[1]
                if v * s < 0.0:  # round-off past the stop
                    v = 0.0
                break
            _lin_advance(q, v, b, cc, J, tz, tmp)
            q = tmp[0]
            v = 0.0
            trem -= tz
        x[0] = q
        x[1] = v
        return
    if kind == 5:
        # LuGre: linearly implicit (backward) Euler of (v, z) with the bristle rate
        # alpha = sigma0 |v| / g(v) frozen over each sub-step: L-stable for the stiff z
        z = x[2]
        s0 = fp[7]
        s1 = fp[8]
        d = c + s1 + fp[4]
        h = dt / nsub
        for _ in range(nsub):
            g = fp[0] + (fp[1] - fp[0]) * math.exp(-(v / fp[2]) ** 2)
            al = s0 * abs(v) / g
            den = 1.0 + h * al
            e = s0 - s1 * al
            v1 = (J * v + h * a - h * e * z / den) / (J + h * d + h * h * e / den)
            z = (z + h * v1) / den
            v = v1
            q = q + h * v1
        x[0] = q
        x[1] = v
        x[2] = z
        return
    # Stribeck and tanh kinds: RK4 sub-steps; for Stribeck the zero crossing is located
    h = dt / nsub
    trem = dt
    fs = fp[1]
    if kind != 3:
        for _ in range(nsub):
            _rk4_slip(kind, fp, 0.0, q, v, a, c, J, h, tmp)
            q = tmp[0]
            v = tmp[1]
        x[0] = q
        x[1] = v
        return
    for _ in range(nsub + 8):
        if trem <= 0.0:
            break
        if v == 0.0:
            if abs(a) <= fs:
                break
            s = 1.0 if a > 0.0 else -1.0
        else:
            s = 1.0 if v > 0.0 else -1.0
        hh = h if h < trem else trem
        _rk4_slip(kind, fp, s, q, v, a, c, J, hh, tmp)
        if tmp[1] * s > 0.0:
            q = tmp[0]
            v = tmp[1]
            trem -= hh
            continue
        # zero crossing inside the sub-step: bisection on the step length
        lo = 0.0
        hi = hh
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            _rk4_slip(kind, fp, s, q, v, a, c, J, mid, tmp)
            if tmp[1] * s > 0.0:
                lo = mid
            else:
                hi = mid
        _rk4_slip(kind, fp, s, q, v, a, c, J, hi, tmp)
        q = tmp[0]
        v = 0.0
        trem -= hi
    x[0] = q
    x[1] = v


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

    ``rs = [q_d, q_d', q_d'']``.  ``cp = [kv, lam, J_hat, B_hat, kp, kd]``;
    ``pp = [J, B, tau_max, ...]``.  Controller kinds: 0 open loop, 1 PD (``K_v r``),
    2 partial inverse dynamics, 3 PD + FSNN (with the partial inverse dynamics),
    4 regressor adaptive (``theta = [J, B, Fc]``), 5 exact compensation, 6 spring-damper
    (``kp e + kd e'``), 7 the drive's cascade ``G kv (kp e - q')`` with
    ``cp = [G kv, kp, 0, 0, kp, kv]`` (so ``r = e' + kp e``), 8 cascade + FSNN, 9 PID
    ``kp e + kd e' + ki xi`` with ``cp = [0, 0, 0, 0, kp, kd, ki, xi_max, conditional]``.
    ``xi`` is the integrator state (``int e dt`` for PID; ``int (kp e - q') dt`` for a
    cascade with a PI velocity loop, ``cp[6] = G ki``: added only when ``cp[6] != 0``, so
    a cascade without ``ki`` gives the same bits as before).  Fills
    ``phi`` (features or regressor) and writes
    ``out = [tau (saturated), tau_pd, tau_adaptive, k (velocity gain inside tau), r, e, e']``.
    """
    kv = cp[0]
    lam = cp[1]
    e = rs[0] - q
    ed = rs[1] - v
    r = ed + lam * e
    tau_pd = kv * r
    tau_ad = 0.0
    k = kv
    tau = 0.0
    if ckind == 0:
        tau_pd = 0.0
        k = 0.0
    elif ckind == 1:
        tau = tau_pd
    elif ckind == 2 or ckind == 3 or ckind == 7 or ckind == 8:
        if ckind == 7 or ckind == 8:
            tau_pd = kv * (lam * e - v)
            if cp.shape[0] > 6 and cp[6] != 0.0:
                tau_pd += cp[6] * xi
            tau = tau_pd
            k = kv
        else:
            tau = cp[2] * (rs[2] + lam * ed) + cp[3] * (rs[1] + lam * e) + tau_pd
            k = kv + cp[2] * lam
        if ckind == 3 or ckind == 8:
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
    elif ckind == 4:
        phi[0] = rs[2] + lam * ed
        phi[1] = rs[1] + lam * e
        phi[2] = 1.0 if rs[1] > 0.0 else (-1.0 if rs[1] < 0.0 else 0.0)
        tau_ad = w[0] * phi[0] + w[1] * phi[1] + w[2] * phi[2]
        tau = tau_ad + tau_pd
        k = kv + w[0] * lam
    elif ckind == 5:
        # the true friction at the measured velocity; at rest, in the desired direction
        tau_ad = friction_curve(fkind, fp, v if v != 0.0 else rs[1], z)
        tau = pp[0] * (rs[2] + lam * ed) + pp[1] * (rs[1] + lam * e) + tau_ad + tau_pd
        k = kv + pp[0] * lam
    elif ckind == 9:
        tau_pd = cp[4] * e + cp[5] * ed + cp[6] * xi
        tau = tau_pd
        k = cp[5]
    else:
        tau_pd = cp[4] * e + cp[5] * ed
        tau = tau_pd
        k = cp[5]
    tmax = pp[2]
    if tau > tmax:
        tau = tmax
        k = 0.0
    elif tau < -tmax:
        tau = -tmax
        k = 0.0
    out[0] = tau
    out[1] = tau_pd
    out[2] = tau_ad
    out[3] = k
    out[4] = r
    out[5] = e
    out[6] = ed


@nb.njit(**_INLINE)
def _adapt(w, gains, phi, r, lawp, dt):  # pragma: no cover
    """One explicit-Euler step of ``W' = F (phi r - sigma W - kappa |r| W)`` with the dead
    zone (no adaptation while ``|r| < d0``) and the projection onto ``||W|| <= w_max``.
    ``lawp = [sigma, kappa, w_max (<= 0: none), d0]``."""
    if abs(r) < lawp[3]:
        return
    sig = lawp[0] + lawp[1] * abs(r)
    for i in range(w.shape[0]):
        w[i] += dt * gains[i] * (phi[i] * r - sig * w[i])
    wmax = lawp[2]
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
    (the cascade's PI velocity loop), with the anti-windup options of ``cp[7:9]``:
    ``cp[7] > 0`` clamps ``|xi| <= cp[7]``; ``cp[8] != 0`` is conditional integration (the
    integrator holds while the torque is at its limit and the error would drive it further).
    ``cl`` is the controller output of this step (``cl[0]`` the saturated torque, ``cl[5]`` e)."""
    if ckind == 9:
        ein = cl[5]
    else:
        ein = cp[1] * cl[5] - v
    if cp[8] != 0.0 and abs(cl[0]) >= pp[2] and ein * cl[0] > 0.0:
        return
    xi[0] += dt * ein
    lim = cp[7]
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
    r = cout[4]
    for i in range(w.shape[0]):
        dw[i] = 0.0
    if w.shape[0] > 0 and not abs(r) < lawp[3]:
        sig = lawp[0] + lawp[1] * abs(r)
        for i in range(w.shape[0]):
            dw[i] = gains[i] * (phi[i] * r - sig * w[i])
    fr = friction_curve(fkind, fp, v, 0.0)
    return (cout[0] + ds[0] - pp[1] * v - fr) / pp[0]


# --------------------------------------------------------------------------- the loop
@nb.njit(_nrt=False, **_JIT)
def _loop_core(pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
                center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size,
                tb, tf, x0, w, log, wlog, acc, status, scratch, pm=None):  # pragma: no cover
    """The loop of :func:`closed_loop` without the runtime (no allocation, no reference
    counting in the hot loop): ``scratch`` holds every work array (:func:`scratch_size`).

    Parameters (all arrays, float64 unless said)
    ----------
    pp : [J, B, tau_max, v_blowup]
    fkind, fp : friction kind code and parameters (already scaled by the normal force)
    rkind, rp, dkind, dp : reference and disturbance signals (see :func:`signal_eval`)
    ckind, cp : controller kind and ``[kv, lam, J_hat, B_hat, kp, kd]``
    lawp, gains : ``[sigma, kappa, w_max, d0]`` and the per-weight adaptation gains
    xsel : int64, FSNN input codes (0 q, 1 q', 2 q_d, 3 q_d', 4 q_d'', 5 e, 6 e', 7 r)
    center .. jvs, work_size : the basis (``FourierBasis.kernel_args()`` and ``work_size``)
    tb : int64 ``[n_steps, mode, steps_per_sample, log_every, n_sub, wlog_every, store_log,
         start, stop]`` (``start, stop``: the chunk of steps to run, ``0, n_steps`` for all)
    tf : ``[h, first_window_end, last_window_start]``
    x0 : ``[q0, v0, z0]``
    w : adaptive weights (in/out)
    log : (n_log, N_SIGNALS) output, or (n_log, N_SIGNALS + 1) to log the integrator state
    ``xi`` as a last column; wlog : (n_wlog, len(w)) weight history
    acc : (N_ACC,) metric accumulators (at log instants); status : ``[code, time]``
    pm : tuple, optional
        A fitted-model plant (``fkind = FK_MODEL``; see :func:`_model_step`): its friction
        and the work arrays it needs (allocated by the caller).  None for every other
        friction kind (the branch is compiled out).
    """
    # the basis shape code as a compile-time constant: one compiled loop per basis shape
    # (model._kernels.shape_code), the basis loops unroll; the same features bit for bit
    nb.literally(form)
    n_steps = tb[0]
    mode = tb[1]
    sps = tb[2]
    log_every = tb[3]
    nsub = tb[4]
    wlog_every = tb[5]
    store = tb[6]
    h = tf[0]
    J = pp[0]
    B = pp[1]
    vmax = pp[3]
    nw = w.shape[0]
    ws = max(work_size, 1)
    o = 0
    work = scratch[o:o + ws]
    o += ws
    phi = scratch[o:o + max(nw, 1)]
    o += max(nw, 1)
    xin = scratch[o:o + max(xsel.shape[0], 1)]
    o += max(xsel.shape[0], 1)
    rs = scratch[o:o + 3]
    ds = scratch[o + 3:o + 6]
    cout = scratch[o + 6:o + 13]
    x = scratch[o + 15:o + 18]
    cl = scratch[o + 18:o + 25]
    xi = scratch[o + 25:o + 26]
    o += 26
    w1 = scratch[o:o + nw]
    k1 = scratch[o + nw:o + 2 * nw]
    k2 = scratch[o + 2 * nw:o + 3 * nw]
    k3 = scratch[o + 3 * nw:o + 4 * nw]
    k4 = scratch[o + 4 * nw:o + 5 * nw]
    # the plant step's output and its memo of the full step's exponentials (_lin_advance)
    tmp = scratch[o + 5 * nw:o + 5 * nw + 5]
    # a chunk [start, stop) of the run (tb[7], tb[8]); the state, weights, accumulators and
    # scratch carry over between chunks, which start at multiples of the sample period
    start = tb[7] if tb.shape[0] > 8 else 0
    stop = tb[8] if tb.shape[0] > 8 else n_steps
    if start == 0:
        x[0] = x0[0]
        x[1] = x0[1]
        x[2] = x0[2]
        xi[0] = 0.0
        status[0] = 0.0
        status[1] = 0.0
        for i in range(acc.shape[0]):
            acc[i] = 0.0
    a_held = 0.0
    k_held = 0.0
    # integral action: PID, or a cascade with a PI velocity loop
    has_int = ckind == 9 or ((ckind == 7 or ckind == 8) and cp.shape[0] > 6 and cp[6] != 0.0)
    log_int = log.shape[1] > N_SIGNALS
    ilog = (start + log_every - 1) // log_every
    iw = (start + wlog_every - 1) // wlog_every if wlog_every > 0 else 0
    for step in range(start, stop + 1):
        if step == stop and stop < n_steps:
            break
        t = step * h
        signal_eval(rkind, rp, t, rs)
        signal_eval(dkind, dp, t, ds)
        q = x[0]
        v = x[1]
        is_sample = mode != 2 or step % sps == 0
        if is_sample:
            control_law(ckind, cp, pp, fkind, fp, q, v, x[2], xi[0], rs, xsel, xin,
                        center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, w, phi, cout)
            for i in range(7):
                cl[i] = cout[i]
            tau = cout[0]
            if not (abs(tau) <= _TAU_BLOWUP):
                status[0] = 3.0
                status[1] = t
                return ilog
        else:
            # held torque; log the errors at this instant
            e = rs[0] - q
            ed = rs[1] - v
            cl[4] = ed + cp[1] * e
            cl[5] = e
            cl[6] = ed
        if step % log_every == 0:
            e = cl[5]
            dist = ds[0]
            if pm is not None:
                fr = _model_friction(pm, q, v, cl[0] + dist - B * v)
            else:
                fr = _friction_actual(fkind, fp, v, x[2], cl[0] + dist - B * v)
            if store != 0 and ilog < log.shape[0]:
                wn = 0.0
                for i in range(nw):
                    wn += w[i] * w[i]
                row = log[ilog]
                row[0] = t
                row[1] = q
                row[2] = v
                row[3] = rs[0]
                row[4] = rs[1]
                row[5] = e
                row[6] = cl[6]
                row[7] = cl[4]
                row[8] = cl[0]
                row[9] = cl[1]
                row[10] = cl[2]
                row[11] = fr
                row[12] = dist
                row[13] = math.sqrt(wn)
                row[14] = x[2]
                if log_int:
                    row[15] = xi[0]
            ilog += 1
            acc[0] += e * e
            acc[1] += 1.0
            if t <= tf[1]:
                acc[2] += e * e
                acc[3] += 1.0
            if t >= tf[2]:
                acc[4] += e * e
                acc[5] += 1.0
                dfr = cl[2] - fr
                acc[6] += dfr * dfr
            if abs(e) > acc[7]:
                acc[7] = abs(e)
        if wlog_every > 0 and step % wlog_every == 0 and iw < wlog.shape[0]:
            for i in range(nw):
                wlog[iw, i] = w[i]
            iw += 1
        if step == n_steps:
            break
        if mode == 1:
            # classical RK4 of (q, v, W), smooth friction only, in nsub sub-steps of h / nsub
            # (the simulator picks nsub from the loop's fastest eigenvalue)
            hs = h / nsub
            for isub in range(nsub):
                ts = t + isub * hs
                q = x[0]
                v = x[1]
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
                x[0] = q + hs / 6.0 * (v + 2.0 * va + 2.0 * vb + vc)
                x[1] = v + hs / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
                for i in range(nw):
                    w[i] += hs / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                if lawp[2] > 0.0:
                    _adapt(w, gains, phi, 0.0, lawp, 0.0)
        else:
            if is_sample:
                if mode == 0:
                    k_held = cl[3]
                    a_held = cl[0] + k_held * v
                else:
                    k_held = 0.0
                    a_held = cl[0]
                if nw > 0 and (ckind == 3 or ckind == 4 or ckind == 8):
                    _adapt(w, gains, phi, cl[4], lawp, h if mode == 0 else h * sps)
                if has_int:
                    _integrate(ckind, cp, pp, cl, v, xi, h if mode == 0 else h * sps)
            # the disturbance is exogenous: its midpoint value over the step
            signal_eval(dkind, dp, t + 0.5 * h, ds)
            if pm is not None:
                _model_step(pm, J, B + k_held, a_held + ds[0], h, nsub, x, tmp)
            else:
                plant_step(fkind, fp, J, B + k_held, a_held + ds[0], h, nsub, x, tmp)
        if not (math.isfinite(x[0]) and math.isfinite(x[1])):
            status[0] = 1.0
            status[1] = t + h
            return ilog
        if not abs(x[1]) <= vmax:
            status[0] = 2.0
            status[1] = t + h
            return ilog
        if nw > 0 and not math.isfinite(w[0]):
            status[0] = 4.0
            status[1] = t + h
            return ilog
    return ilog


@nb.njit(**_JIT)
def scratch_size(work_size, nw, n_inputs):  # pragma: no cover
    """Length of the ``scratch`` array of :func:`_loop_core`."""
    return max(work_size, 1) + max(nw, 1) + max(n_inputs, 1) + 26 + 5 * nw + 5


@nb.njit(**_JIT)
def closed_loop(pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
                center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size,
                tb, tf, x0, w, log, wlog, acc, status, pm=None):  # pragma: no cover
    """Run one closed loop; see the module docstring for the scheme.  Returns the number of
    logged rows.  The arguments are those of :func:`_loop_core` (documented there), less
    ``scratch``, which is allocated here.
    """
    scratch = np.zeros(scratch_size(work_size, w.shape[0], xsel.shape[0]))
    return _loop_core(pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
                      center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size,
                      tb, tf, x0, w, log, wlog, acc, status, scratch, pm)



@nb.njit(parallel=True, **_JIT)
def closed_loop_batch(pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
                      center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size,
                      tb, tf, x0, w, acc, status):  # pragma: no cover
    """Many closed loops in parallel: every per-run argument has a leading run axis
    (``pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, x0, w, acc, status``);
    the basis and time base are shared.  Logs are not stored (metrics only)."""
    n = pp.shape[0]
    log = np.empty((1, N_SIGNALS))
    wlog = np.empty((1, w.shape[1]))
    tbb = tb.copy()
    tbb[5] = 0
    tbb[6] = 0
    if tbb.shape[0] > 8:
        tbb[7] = 0
        tbb[8] = tbb[0]
    for i in nb.prange(n):
        closed_loop(pp[i], fkind[i], fp[i], rkind[i], rp[i], dkind[i], dp[i], ckind[i], cp[i],
                    lawp[i], gains[i], xsel, center, omega, lo, hi, nh, form, jidx, jkind, jvs,
                    work_size, tbb, tf, x0[i], w[i], log, wlog, acc[i], status[i])
