"""Many closed loops in one compiled call: the sim stage's one batch runner.

:func:`~fsnn_toolbox.sim.simulate_batch` and the sweep (:mod:`fsnn_toolbox.sweep`) both run
their loops here.  Three steps, each a public function:

1. :func:`stack_runs` — packed runs (:func:`~fsnn_toolbox.sim.simulator.pack_scenario`) of
   one *family* (same time base, FSNN basis and inputs, weight count) into stacked
   arrays (:class:`StackedRuns`: a leading run axis, rows zero-padded to the widest);
2. :func:`run_stacked` — **the kernel call**: stacked arrays in, per-run accumulators,
   status and final weights out (:class:`BatchRuns`).  This is the one place a batch
   kernel is called; a batch-major kernel plugs in here, with the same arguments and the
   same outputs bit for bit (:mod:`fsnn_toolbox.sim._batch`, used by default);
3. :func:`run_families` — any sequence of packed runs: grouped into families (by
   :func:`family_key`), one :func:`run_stacked` per family, the outputs put back in the
   runs' order.

The batch keeps no logs: each run's figures are its accumulators, named in
:mod:`fsnn_toolbox.sim.layout` (``ACC_*``: RMS sums, ``max|e|``, control effort, stick
fraction, ``sup|r|`` and the realised torque error after learning, the hunting figures).
A run's outputs depend only on its own packed arrays: not on the thread count, nor on the
other runs of its batch.
"""

from __future__ import annotations

import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..model.kernels import basis_kernel_args
from . import layout as L

__all__ = ["StackedRuns", "BatchRuns", "stack_runs", "run_stacked", "run_families", "family_key"]


@dataclass
class StackedRuns:
    """Packed runs of one family, stacked for a batch kernel.

    Attributes
    ----------
    pp, fp, rp, dp, cp, lawp, gains, fx, x0, w0 : ndarray, shape (n_runs, width)
        Per-run float arrays (layout: :mod:`fsnn_toolbox.sim.layout`), zero-padded.
    fkind, rkind, dkind, ckind : ndarray of int64, shape (n_runs,)
        Per-run kind codes.
    xsel : ndarray of int64
        The shared FSNN input codes.
    basis : tuple
        The shared basis arguments
        (:func:`~fsnn_toolbox.model.kernels.basis_kernel_args`).
    tb, tf : ndarray
        The shared time base (``TB_*``, ``TF_*``).
    """

    pp: np.ndarray
    fkind: np.ndarray
    fp: np.ndarray
    rkind: np.ndarray
    rp: np.ndarray
    dkind: np.ndarray
    dp: np.ndarray
    ckind: np.ndarray
    cp: np.ndarray
    lawp: np.ndarray
    gains: np.ndarray
    xsel: np.ndarray
    basis: tuple[Any, ...]
    tb: np.ndarray
    tf: np.ndarray
    fx: np.ndarray
    x0: np.ndarray
    w0: np.ndarray

    @property
    def n_runs(self) -> int:
        """Number of runs."""
        return int(self.pp.shape[0])


@dataclass
class BatchRuns:
    """Per-run outputs of a batch.

    Attributes
    ----------
    acc : ndarray, shape (n_runs, N_ACC)
        Accumulators (:data:`fsnn_toolbox.sim.layout.ACC_NAMES`).
    status : ndarray, shape (n_runs, 2)
        Status code and stop time (``ST_*``).
    weights : list of ndarray
        Final adaptive weights of each run.
    w_norm : ndarray, shape (n_runs,)
        ``||W||`` of the final weights (0 without weights), per family as
        ``numpy.linalg.norm(W, axis=1)``.
    elapsed_s : float
        Wall time of the kernel calls, s.
    """

    acc: np.ndarray
    status: np.ndarray
    weights: list[np.ndarray]
    w_norm: np.ndarray
    elapsed_s: float

    def column(self, name: str) -> np.ndarray:
        """One accumulator of every run by name (:data:`~fsnn_toolbox.sim.layout.ACC_NAMES`).

        Parameters
        ----------
        name : str

        Returns
        -------
        ndarray
        """
        return self.acc[:, L.ACC_NAMES.index(name)]


def family_key(pack: Any) -> tuple[Any, ...]:
    """What runs must share to go to one batch call: the time base (the weight-log period
    aside: a batch keeps no weight log), the FSNN basis, inputs and weight count.

    Parameters
    ----------
    pack : packed run
        From :func:`~fsnn_toolbox.sim.simulator.pack_scenario`.

    Returns
    -------
    tuple
        Hashable.
    """
    tb = np.delete(pack.tb, L.TB_WLOG_EVERY)
    basis = None if pack.basis is None else tuple(
        np.asarray(a).tobytes() for a in basis_kernel_args(pack.basis))  # what the kernel sees of it
    return (tb.tobytes(), pack.tf.tobytes(), pack.xsel.tobytes(), pack.w0.size, basis)


def stack_runs(packs: Sequence[Any]) -> StackedRuns:
    """Stack packed runs of one family (see :func:`family_key`) for :func:`run_stacked`.

    Parameters
    ----------
    packs : sequence of packed runs
        From :func:`~fsnn_toolbox.sim.simulator.pack_scenario`; no model plants (the batch
        kernel does not run them).

    Returns
    -------
    StackedRuns

    Raises
    ------
    ParameterError
        No runs, a model plant, or runs of different families.
    """
    if not packs:
        raise ParameterError("stack_runs needs at least one packed run")
    keys = [family_key(p) for p in packs]
    return _stack(packs, keys)


def _stack(packs: Sequence[Any], keys: Sequence[tuple[Any, ...]]) -> StackedRuns:
    """:func:`stack_runs` with the runs' family keys already computed."""
    p0 = packs[0]
    k0 = keys[0]
    for p, k in zip(packs, keys):
        if p.pm is not None:
            raise ParameterError("stack_runs: a model plant (plant.model) does not run in a batch")
        if k != k0:
            raise ParameterError("stack_runs: the runs do not share a time base and an FSNN basis")
    n = len(packs)

    def stack(attr: str) -> np.ndarray:
        arrs = [np.atleast_1d(np.asarray(getattr(p, attr), dtype=float)) for p in packs]
        widths = {a.shape[0] for a in arrs}
        if len(widths) == 1 and 0 not in widths:
            return np.stack(arrs)  # one width (the common case): one copy
        width = max(widths)
        out = np.zeros((n, max(width, 1)))
        for i, a in enumerate(arrs):
            out[i, : a.shape[0]] = a
        return out

    def ints(attr: str) -> np.ndarray:
        return np.array([getattr(p, attr) for p in packs], dtype=np.int64)

    nw = p0.w0.size
    return StackedRuns(
        pp=stack("pp"), fkind=ints("fkind"), fp=stack("fp"), rkind=ints("rkind"), rp=stack("rp"),
        dkind=ints("dkind"), dp=stack("dp"), ckind=ints("ckind"), cp=stack("cp"),
        lawp=stack("lawp"), gains=stack("gains") if nw else np.zeros((n, 0)), xsel=p0.xsel,
        basis=basis_kernel_args(p0.basis), tb=p0.tb, tf=p0.tf, fx=stack("fx"), x0=stack("x0"),
        w0=stack("w0") if nw else np.zeros((n, 0)))


#: the most runs side by side in one block of the batch-major kernel, and the weight array
#: one block may hold (lanes x weights x 8 bytes; inside a core's L2 cache)
_MAX_LANES = 128
_BLOCK_BYTES = 256 * 1024


def _block_lanes(n_runs: int, n_weights: int, threads: int) -> int:
    """Runs per block of the batch-major kernel: as many as the threads leave to each (a
    block runs on one thread), at most ``_MAX_LANES`` and a weight array of 256 kB (but
    that cap never below the kernel's 32, :data:`~fsnn_toolbox.sim._batch.LANES`).  Longer blocks spread the shared features and the per-step loop overhead over
    more runs (paper_n5, 128 runs, one thread, CPU ns per run-step, best of 6 alternating,
    load 8-10: 32 lanes 65.7-69.3, 128 lanes 57.5-63.9); the results do not depend on it.

    Parameters
    ----------
    n_runs, n_weights, threads : int

    Returns
    -------
    int
    """
    from ._batch import LANES

    cap = max(LANES, min(_MAX_LANES, _BLOCK_BYTES // max(8 * n_weights, 1)))
    per_thread = -(-max(n_runs, 1) // max(threads, 1))
    return max(1, min(cap, per_thread))


def run_stacked(runs: StackedRuns, *, threads: int | None = None,
                batch_major: bool = True) -> BatchRuns:
    """Run a family of closed loops in one compiled call (parallel over runs).

    Parameters
    ----------
    runs : StackedRuns
        From :func:`stack_runs`.
    threads : int, optional
        numba threads for this call (restored afterwards); default numba's setting.
    batch_major : bool
        The runs the batch-major kernel takes (:mod:`fsnn_toolbox.sim._batch`: PD + FSNN or
        cascade + FSNN, continuous or sampled, no model plant, one adaptation gain per run)
        run through it, lanes over runs (blocks of ``_block_lanes`` runs), with phi
        computed once per step when the FSNN inputs are exogenous; the others (and a run
        that stops early) through the per-run kernel;
        the outputs are the per-run kernel's bit for bit (default).  False: every run through
        the per-run kernel.

    Returns
    -------
    BatchRuns
    """
    import numba

    from . import _batch

    n = runs.n_runs
    w = runs.w0.copy()
    acc = np.zeros((n, L.N_ACC))
    status = np.zeros((n, 2))
    old = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(int(threads))
    try:
        t0 = _time.perf_counter()
        lanes = _block_lanes(n, w.shape[1], numba.get_num_threads())
        _batch.run_batch(runs.pp, runs.fkind, runs.fp, runs.rkind, runs.rp, runs.dkind, runs.dp,
                         runs.ckind, runs.cp, runs.lawp, runs.gains, runs.xsel, *runs.basis,
                         runs.tb, runs.tf, runs.fx, runs.x0, w, acc, status, lanes=lanes,
                         batch_major=batch_major)
        elapsed = _time.perf_counter() - t0
    finally:
        if threads is not None:
            numba.set_num_threads(old)
    w_norm = np.linalg.norm(w, axis=1) if w.shape[1] else np.zeros(n)
    return BatchRuns(acc=acc, status=status, weights=list(w), w_norm=w_norm, elapsed_s=elapsed)


def run_families(packs: Sequence[Any], *, threads: int | None = None,
                 batch_major: bool = True) -> BatchRuns:
    """Run any packed runs: one :func:`run_stacked` call per family, outputs in the runs' order.

    Parameters
    ----------
    packs : sequence of packed runs
        From :func:`~fsnn_toolbox.sim.simulator.pack_scenario` (no model plants).
    threads : int, optional
        numba threads (see :func:`run_stacked`).
    batch_major : bool
        See :func:`run_stacked`.

    Returns
    -------
    BatchRuns
    """
    groups: dict[tuple[Any, ...], list[int]] = {}
    keys = [family_key(p) for p in packs]
    for j, k in enumerate(keys):
        groups.setdefault(k, []).append(j)
    n = len(packs)
    acc = np.zeros((n, L.N_ACC))
    status = np.zeros((n, 2))
    w_norm = np.zeros(n)
    weights: list[np.ndarray] = [np.zeros(0)] * n
    elapsed = 0.0
    for idx in groups.values():
        out = run_stacked(_stack([packs[j] for j in idx], [keys[j] for j in idx]), threads=threads,
                          batch_major=batch_major)
        ii = np.asarray(idx)
        acc[ii] = out.acc
        status[ii] = out.status
        w_norm[ii] = out.w_norm
        for j, wj in zip(idx, out.weights):
            weights[j] = wj
        elapsed += out.elapsed_s
    return BatchRuns(acc=acc, status=status, weights=weights, w_norm=w_norm, elapsed_s=elapsed)
