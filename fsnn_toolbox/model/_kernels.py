"""The compiled kernels of the model stage: one basis row and one delta-rule epoch.

These are the only implementation of the Fourier features and of the delta-rule
update.  Everything else (vectorised evaluation, the closed-loop simulator's
kernels in :mod:`fsnn_toolbox.sim`) calls them.  Each jitted function keeps its
plain-Python twin as ``.py_func``, which the tests use as an oracle.

Basis layout (see :class:`fsnn_toolbox.model.basis.FourierBasis`):

* ``form == 0`` (product): ``out[0] = 1`` (bias), then ``kron(F_1, ..., F_m)`` with
  ``F_i = [cos t_i, sin t_i, cos 2t_i, sin 2t_i, ..., sin N_i t_i]``;
* ``form == 1`` (tensor): ``kron(F_1, ..., F_m)`` with ``F_i = [1, cos t_i, sin t_i, ...]``;
* then one jump neuron per entry of ``jidx``: ``sign(x)`` (kind 0) or
  ``sign(x) exp(-(x / v_s)^2)`` (kind 1), on the raw (unclipped) input.

with ``t_i = omega_i (clip(x_i, lo_i, hi_i) - center_i)``.  Harmonics come from the
angle-addition recurrence: one ``cos`` and one ``sin`` call per input.

The basis shape at compile time
-------------------------------
``form`` is either the plain form code (0 product, 1 tensor; the harmonics are read from
``nh`` at run time) or a *shape code* (:func:`shape_code`, >= 2) that packs the form, the
number of inputs and every ``N_i``.  A kernel that receives the shape code as a compile-time
constant (``numba.literally``: the closed-loop kernels of the sim stage) is compiled once per
basis shape (and cached), so that the loops over inputs and harmonics have constant trip
counts and unroll.  The floating-point operations and their order are the same either way, so
the features are bit-identical.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba.core import types as nbtypes
from numba.extending import typeof_impl

__all__ = ["phi_row", "phi_matrix", "phi_rows", "delta_epoch", "shape_code", "ShapeCode", "SHAPE_MAX_INPUTS",
           "SHAPE_MAX_HARMONICS"]

#: the largest number of inputs and of harmonics per input a shape code holds (larger bases
#: keep the plain form code: run-time loop bounds)
SHAPE_MAX_INPUTS = 6
SHAPE_MAX_HARMONICS = 255


class ShapeCode(int):
    """An ``int`` that numba types as a compile-time constant (``Literal[int]``).

    A kernel that calls ``numba.literally`` on an argument recompiles, and re-runs type
    inference on every call from Python, when it is given a plain ``int`` there; given a
    ``ShapeCode`` its dispatcher finds the compiled variant directly (a few microseconds).
    """

    __slots__ = ()


@typeof_impl.register(ShapeCode)
def _typeof_shape_code(val, c):  # pragma: no cover - numba typing hook
    return nbtypes.literal(int(val))  # type: ignore[attr-defined]


def shape_code(nh, form: int) -> ShapeCode:
    """The shape code of a basis: ``2 | form | m << 2 | N_1 << 8 | N_2 << 16 | ...``.

    Parameters
    ----------
    nh : sequence of int
        Harmonics per input (``N_i``).
    form : int
        0 product, 1 tensor.

    Returns
    -------
    ShapeCode
        The code (>= 2) for :func:`phi_row`'s ``form`` argument, or ``form`` itself when the
        shape does not fit (more than :data:`SHAPE_MAX_INPUTS` inputs or more than
        :data:`SHAPE_MAX_HARMONICS` harmonics).

    Examples
    --------
    >>> shape_code([5, 5], 0) == 2 | 0 | 2 << 2 | 5 << 8 | 5 << 16
    True
    >>> shape_code([1] * 7, 0)
    0
    """
    nh = [int(n) for n in nh]
    if not nh or len(nh) > SHAPE_MAX_INPUTS or not all(1 <= n <= SHAPE_MAX_HARMONICS for n in nh):
        return ShapeCode(int(form))
    code = 2 | int(form) | (len(nh) << 2)
    for i, n in enumerate(nh):
        code |= n << (8 + 8 * i)
    return ShapeCode(code)


@nb.njit(cache=True, nogil=True)
def phi_row(x, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, out):  # pragma: no cover
    """Write the features of one input vector ``x`` into ``out``.

    ``work`` needs ``sum(K_i)`` entries (``K_i = 2 N_i`` or ``2 N_i + 1``).  ``form`` is the
    form code or a shape code (:func:`shape_code`; then ``nh`` is not read).
    """
    coded = form >= 2
    fm = form & 1 if coded else form
    m = (form >> 2) & 63 if coded else x.shape[0]
    off = 1 if fm == 0 else 0
    out[0] = 1.0
    out[off] = 1.0
    length = 1
    pos = 0
    for i in range(m):
        z = x[i]
        if z < lo[i]:
            z = lo[i]
        elif z > hi[i]:
            z = hi[i]
        th = omega[i] * (z - center[i])
        c1 = math.cos(th)
        s1 = math.sin(th)
        n = (form >> (8 + 8 * i)) & 255 if coded else nh[i]
        if fm == 0:
            k_i = 2 * n
            base = pos
        else:
            k_i = 2 * n + 1
            work[pos] = 1.0
            base = pos + 1
        c = c1
        s = s1
        for h in range(n):
            work[base + 2 * h] = c
            work[base + 2 * h + 1] = s
            c_next = c * c1 - s * s1
            s = s * c1 + c * s1
            c = c_next
        # in-place Kronecker product, from the back so nothing is read after it is overwritten
        for a in range(length - 1, -1, -1):
            v = out[off + a]
            for k in range(k_i - 1, -1, -1):
                out[off + a * k_i + k] = v * work[pos + k]
        length *= k_i
        pos += k_i
    base = off + length
    for j in range(jidx.shape[0]):
        xv = x[jidx[j]]
        sg = 1.0 if xv > 0.0 else (-1.0 if xv < 0.0 else 0.0)
        if jkind[j] == 0:
            out[base + j] = sg
        else:
            q = xv / jvs[j]
            out[base + j] = sg * math.exp(-q * q)


@nb.njit(cache=True, nogil=True, parallel=True)
def phi_matrix(X, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size, out):  # pragma: no cover
    """Features of every row of ``X`` into the first columns of ``out`` (rows in parallel blocks)."""
    n = X.shape[0]
    block = 4096
    nblocks = (n + block - 1) // block
    for b in nb.prange(nblocks):
        work = np.empty(work_size)
        stop = min(n, (b + 1) * block)
        for r in range(b * block, stop):
            phi_row(X[r], center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, out[r])


@nb.njit(cache=True, nogil=True)
def phi_rows(X, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size, out):  # pragma: no cover
    """Serial twin of :func:`phi_matrix` for a few rows (no thread-pool start-up)."""
    work = np.empty(work_size)
    for r in range(X.shape[0]):
        phi_row(X[r], center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, out[r])


@nb.njit(cache=True, nogil=True)
def delta_epoch(
    X, L, y, order, w, eta, blowup, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, phi
):  # pragma: no cover
    """One pass of the delta rule (eq. 7 of the paper) over ``order``, updating ``w`` in place.

    Per sample ``e = y - w . phi``, ``w += eta e phi`` (the gradient step on
    ``V = e^2 / 2``).  ``L`` holds linear regressors appended after the basis.

    Returns ``(sum of squared a-priori errors, index in order where |e| > blowup or
    was not finite, or -1)``.
    """
    nbasis = phi.shape[0] - L.shape[1]
    sse = 0.0
    for t in range(order.shape[0]):
        r = order[t]
        phi_row(X[r], center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, phi)
        for j in range(L.shape[1]):
            phi[nbasis + j] = L[r, j]
        yh = 0.0
        for k in range(phi.shape[0]):
            yh += w[k] * phi[k]
        e = y[r] - yh
        if not (abs(e) <= blowup):
            return sse, t
        sse += e * e
        g = eta * e
        for k in range(phi.shape[0]):
            w[k] += g * phi[k]
    return sse, -1
