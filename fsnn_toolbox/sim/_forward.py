"""Compiled forward dynamics of an identified axis driven by a logged force (the one
implementation; :mod:`fsnn_toolbox.sim.forward` wraps it).

Plant: ``M v' = u(t) - F_s(v, q)``, ``q' = v``, with ``u`` held constant over each log
interval (zero-order hold) and the friction, in the direction ``s = sign(v)``,

    ``F_s(v, q) = c0_s + c1_s v + W . phi_s(x)``

where ``c0_+ / c0_-`` and ``c1_+ / c1_-`` are a per-direction level and slope (viscous
damping, Coulomb, offset, or the direction-dependent parametric model) and ``phi_s`` the
FSNN's features of ``x`` (built from ``q`` and ``v``), its jump neurons evaluated with the
direction ``s`` (``sign -> s``, ``sign exp(-(v/v_s)^2) -> s exp(...)``), i.e. their
one-sided limits.

Stick-slip, as in the closed-loop simulator (:func:`fsnn_toolbox.sim._kernels.plant_step`):
at ``v = 0`` the axis stays stuck while ``F_-(0, q) <= u <= F_+(0, q)`` (the static band
between the curve's one-sided limits), and leaves in the direction of the force that
exceeds the band otherwise.  In slip, when the friction is piecewise linear (no FSNN
features), the step is exact (exponentials, the stop time in closed form, the same
``_lin_advance`` / ``_time_to_zero`` as the simulator); with FSNN features, RK4 sub-steps
in a fixed direction, with the stop located by bisection, as the simulator does for
Stribeck friction.

Status codes: 0 ok, 1 a state became non-finite, 2 ``|v|`` exceeded ``v_max``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .._jitcache import guard_cache
from . import _kernels
from ._kernels import _interval, friction_dir

__all__ = ["friction_dir", "forward_run", "forward_windows", "static_band"]


@nb.njit(cache=True, nogil=True)
def forward_run(t, u, q0, v0, m, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
                jkind, jvs, w, nsub, vmax, q_out, v_out):  # pragma: no cover
    """Simulate from ``(q0, v0)`` at ``t[0]`` over the grid ``t`` under the held drive ``u``;
    write ``q_out``, ``v_out`` (same length as ``t``).  Returns ``(status, index)``."""
    n = t.shape[0]
    xin = np.zeros(max(xsel.shape[0], 1))
    work = np.zeros(max(int(np.sum(nh)) * 2 + nh.shape[0], 1))
    phi = np.zeros(w.shape[0])
    tmp = np.zeros(2)
    x = np.zeros(2)
    q = q0
    v = v0
    q_out[0] = q
    v_out[0] = v
    for i in range(n - 1):
        _interval(q, v, u[i], t[i + 1] - t[i], m, c0, c1, use_phi, xsel, center, omega, lo, hi,
                  nh, form, jidx, jkind, jvs, w, nsub, xin, work, phi, tmp, x)
        q = x[0]
        v = x[1]
        q_out[i + 1] = q
        v_out[i + 1] = v
        if not (math.isfinite(q) and math.isfinite(v)):
            for k in range(i + 2, n):
                q_out[k] = math.nan
                v_out[k] = math.nan
            return 1, i + 1
        if abs(v) > vmax:
            for k in range(i + 2, n):
                q_out[k] = math.nan
                v_out[k] = math.nan
            return 2, i + 1
    return 0, -1


@nb.njit(cache=True, nogil=True, parallel=True)
def forward_windows(t, u, starts, stops, q0, v0, m, c0, c1, use_phi, xsel, center, omega, lo,
                    hi, nh, form, jidx, jkind, jvs, w, nsub, vmax, q_out, v_out, status):  # pragma: no cover
    """:func:`forward_run` on each window ``[starts[k], stops[k])`` of the grid, in parallel,
    each from its own initial state ``(q0[k], v0[k])``; ``status[k]`` per window."""
    for k in nb.prange(starts.shape[0]):
        a = starts[k]
        b = stops[k]
        st, _ = forward_run(t[a:b], u[a:b], q0[k], v0[k], m, c0, c1, use_phi, xsel, center,
                            omega, lo, hi, nh, form, jidx, jkind, jvs, w, nsub, vmax,
                            q_out[a:b], v_out[a:b])
        status[k] = st


@nb.njit(cache=True, nogil=True)
def static_band(q, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx, jkind, jvs,
                w):  # pragma: no cover
    """One-sided limits ``(F(0-), F(0+))`` of the friction at rest at position ``q``."""
    xin = np.zeros(max(xsel.shape[0], 1))
    work = np.zeros(max(int(np.sum(nh)) * 2 + nh.shape[0], 1))
    phi = np.zeros(w.shape[0])
    fn = friction_dir(-1.0, 0.0, q, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
                      jkind, jvs, w, xin, work, phi)
    fp = friction_dir(1.0, 0.0, q, c0, c1, use_phi, xsel, center, omega, lo, hi, nh, form, jidx,
                      jkind, jvs, w, xin, work, phi)
    return fn, fp


# the exact stick-slip step (sim/_kernels.py) and through it the basis are compiled in
guard_cache(__name__, [_kernels])
