"""The model stage's compiled kernels, public: what later stages compile into their own.

The sim stage's closed loop, the forward simulation and the design stage's eps estimate
call the one implementation of the Fourier features (:func:`phi_row`) inside their own
numba kernels; they import it from here, not from the private ``_kernels`` module, whose
content (and its compile-time specialisations) may change.

* :func:`phi_row` — the features of one input vector (numba; ``.py_func`` is its
  plain-Python twin);
* :func:`phi_matrix`, :func:`phi_rows` — many rows (parallel and sequential);
* :func:`delta_epoch` — one epoch of the delta rule;
* :func:`basis_kernel_args` — the basis arguments these kernels take, for a basis or for
  none (the loops without an FSNN still get well-formed arrays).

numba's on-disk cache does not notice a change in this stage's kernels from a kernel
compiled elsewhere: see :mod:`fsnn_toolbox._jitcache` for the policy.
"""

from __future__ import annotations

from typing import Any

from .._jitcache import guard_cache
from . import _kernels as _impl
from ._kernels import delta_epoch, phi_matrix, phi_row, phi_rows
from .basis import FourierBasis

__all__ = ["phi_row", "phi_matrix", "phi_rows", "delta_epoch", "basis_kernel_args"]

# a kernel that names this module as a dependency depends on the implementation's source
guard_cache(__name__, [_impl])


def basis_kernel_args(basis: FourierBasis | None, *, specialised: bool = True) -> tuple[Any, ...]:
    """``(center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size)`` of a basis: the
    arrays of :meth:`FourierBasis.kernel_args` and the scratch length of one row.

    Parameters
    ----------
    basis : FourierBasis or None
        The basis; None gives a one-harmonic placeholder on ``[-1, 1]`` (a loop without an
        FSNN never evaluates it, but the compiled signature stays the same).
    specialised : bool
        The basis shape code in the ``form`` slot (a kernel that takes it as a compile-time
        constant is compiled once per shape); False: the plain form code (one compiled kernel
        for every shape of the form, the same features bit for bit).

    Returns
    -------
    tuple
    """
    if basis is None:
        basis = FourierBasis((1,), ((-1.0, 1.0),), (1.0,))
    args = basis.kernel_args(specialised=specialised)
    if not specialised:
        # typed as a compile-time constant too: a plain int would make a kernel that asks
        # for a literal (numba.literally) type itself anew at every call
        args = (*args[:5], _impl.ShapeCode(int(args[5])), *args[6:])
    return (*args, basis.work_size)
