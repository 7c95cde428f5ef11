"""Compiled building blocks of the friction kinds' plant steps (the one implementation).

Every friction kind (one module of :mod:`fsnn_toolbox.sim.friction`) writes its compiled
curve, static band and plant step with these; the closed-loop kernel
(:mod:`fsnn_toolbox.sim._kernels`), the batch-major kernel, the forward simulation of a
fitted model and the python-control blocks all reach them through the kinds' functions
and the dispatch generated from the registry (:mod:`fsnn_toolbox.sim.friction.dispatch`).

* :func:`lin_advance` -- the exact solution of ``J v' = b - c v``, ``q' = v``;
* :func:`time_to_zero` -- when that solution reaches ``v = 0``;
* :func:`stick_slip_linear` -- the exact step of ``J v' = a - c v - F`` for piecewise
  constant friction (Coulomb, Karnopp, viscous), the zero-velocity event in closed form and
  sticking while ``|a| <= F_s``;
* :func:`rk4_slip`, :func:`rk4_smooth_step`, :func:`rk4_slip_step` -- RK4 sub-steps of a
  kind's slip force ``F_slip(fp, s, v)`` (passed as a compiled function): a smooth force
  (tanh kinds), or one that jumps at 0 with the zero crossing located by bisection and
  sticking (Stribeck);
* :func:`static_band` -- the friction of a body at rest in a static band ``[-F_s, F_s]``;
* :func:`sign` -- ``sign(v)`` with ``sign(0) = 0``.

The named slots of the friction parameter vector ``fp`` (length :data:`KERNEL_PARAM_SIZE`)
are ``FP_*``; a kind may use any of them (it packs and reads its own).
"""

from __future__ import annotations

import math

import numba as nb

from ..._jitcache import guard_cache

__all__ = ["KERNEL_PARAM_SIZE", "FP_FC", "FP_FS", "FP_VS", "FP_DELTA", "FP_FV", "FP_VT", "FP_DV",
           "FP_SIGMA0", "FP_SIGMA1", "FP_NAMES", "INLINE", "sign", "static_band", "band_at_rest", "lin_advance", "time_to_zero",
           "stick_slip_linear", "rk4_slip", "rk4_smooth_step", "rk4_slip_step"]

#: length of the friction parameter vector ``fp`` the kernels receive
KERNEL_PARAM_SIZE = 10
FP_FC = 0
FP_FS = 1
FP_VS = 2
FP_DELTA = 3
FP_FV = 4
FP_VT = 5
FP_DV = 6
FP_SIGMA0 = 7
FP_SIGMA1 = 8
#: names of the slots of ``fp`` (the last is free)
FP_NAMES = ("fc", "fs", "vs", "delta", "fv", "vt", "dv", "sigma0", "sigma1", "spare")

#: numba options of the per-kind functions: cached, inlined into the loops that call them
INLINE = {"cache": True, "nogil": True, "inline": "always"}


@nb.njit(**INLINE)
def sign(v):  # pragma: no cover
    """``sign(v)``, 0 at 0."""
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


@nb.njit(**INLINE)
def static_band(fs, a):  # pragma: no cover
    """Friction of a body at rest under the net applied torque ``a``: ``a`` itself while
    ``|a| <= fs`` (it sticks), the band's edge ``fs sign(a)`` outside it."""
    if abs(a) <= fs:
        return a
    s = 1.0 if a > 0.0 else -1.0
    return s * fs


@nb.njit(**INLINE)
def band_at_rest(curve, fp, fs, v, z, a):  # pragma: no cover
    """The friction of a kind with a static band ``[-fs, fs]`` at rest (:func:`static_band`),
    its ``curve(fp, v, z)`` in slip."""
    if v == 0.0:
        return static_band(fs, a)
    return curve(fp, v, z)


@nb.njit(**INLINE)
def lin_advance(q, v, b, c, J, t, out):  # pragma: no cover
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


@nb.njit(**INLINE)
def time_to_zero(v, b, c, J):  # pragma: no cover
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


@nb.njit(**INLINE)
def stick_slip_linear(fc, fs, cc, J, a, dt, x, tmp):  # pragma: no cover
    """Exact step of ``J v' = a - cc v - fc sign(v)`` over ``dt`` from ``x = [q, v]`` (in
    place): a body at rest stays at rest while ``|a| <= fs`` and leaves in the direction of
    ``a`` otherwise; a stop inside the step is located in closed form."""
    q = x[0]
    v = x[1]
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
            tz = time_to_zero(v, b, cc, J) if v != 0.0 else math.inf
        if tz >= trem:
            lin_advance(q, v, b, cc, J, trem, tmp)
            q = tmp[0]
            v = tmp[1]
            if v * s < 0.0:  # round-off past the stop
                v = 0.0
            break
        lin_advance(q, v, b, cc, J, tz, tmp)
        q = tmp[0]
        v = 0.0
        trem -= tz
    x[0] = q
    x[1] = v


@nb.njit(**INLINE)
def rk4_slip(slip, fp, s, q, v, a, c, J, dt, out):  # pragma: no cover
    """One RK4 step of ``J v' = a - c v - slip(fp, s, v)``, ``q' = v`` into ``out[0:2]``."""
    k1 = (a - c * v - slip(fp, s, v)) / J
    v2 = v + 0.5 * dt * k1
    k2 = (a - c * v2 - slip(fp, s, v2)) / J
    v3 = v + 0.5 * dt * k2
    k3 = (a - c * v3 - slip(fp, s, v3)) / J
    v4 = v + dt * k3
    k4 = (a - c * v4 - slip(fp, s, v4)) / J
    out[0] = q + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    out[1] = v + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@nb.njit(**INLINE)
def rk4_smooth_step(slip, fp, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """Advance ``x = [q, v]`` by ``dt`` in ``nsub`` RK4 sub-steps of ``J v' = a - c v -
    slip(fp, 0, v)`` (in place): a friction force continuous at ``v = 0``."""
    q = x[0]
    v = x[1]
    h = dt / nsub
    for _ in range(nsub):
        rk4_slip(slip, fp, 0.0, q, v, a, c, J, h, tmp)
        q = tmp[0]
        v = tmp[1]
    x[0] = q
    x[1] = v


@nb.njit(**INLINE)
def rk4_slip_step(slip, fp, fs, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """Advance ``x = [q, v]`` by ``dt`` in ``nsub`` RK4 sub-steps of ``J v' = a - c v -
    slip(fp, s, v)`` (in place) for a slip force that jumps at ``v = 0`` (``slip`` reads the
    direction ``s``): the zero crossing is located by bisection and the body sticks while
    ``|a| <= fs``."""
    q = x[0]
    v = x[1]
    h = dt / nsub
    trem = dt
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
        rk4_slip(slip, fp, s, q, v, a, c, J, hh, tmp)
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
            rk4_slip(slip, fp, s, q, v, a, c, J, mid, tmp)
            if tmp[1] * s > 0.0:
                lo = mid
            else:
                hi = mid
        rk4_slip(slip, fp, s, q, v, a, c, J, hi, tmp)
        q = tmp[0]
        v = 0.0
        trem -= hi
    x[0] = q
    x[1] = v


guard_cache(__name__, [])
