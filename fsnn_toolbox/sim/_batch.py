"""The batch-major closed-loop kernel: many runs of one scenario family, lanes over runs.

:func:`fsnn_toolbox.sim._kernels.closed_loop_batch` runs each closed loop on its own
(``prange`` over runs, one loop after the other in a thread).  For many runs of one family
(the same time base and FSNN basis: a sweep over gains, friction levels, inertias, initial
states...) this module runs ``LANES`` runs side by side instead:

* the adaptive weights of a block of runs are held as one ``(neurons x lanes)`` array, so
  the work per neuron (``W . phi`` and the weight update) is a loop over lanes that the
  compiler vectorises;
* the features ``phi`` are computed **once per step for the whole block** when the FSNN
  inputs are exogenous (functions of the reference only: ``q_d``, ``q_d'``, ``q_d''``) and
  every run of the block has the same reference; otherwise (state-dependent inputs such as
  ``q'`` or ``e``, or references that differ) they are computed per run, and the rest is
  still batched;
* ``W . phi`` is fused with the weight update in one pass over ``W``: the dot product only
  reads the old weights and the update ``W += dt F (phi r - sigma W)`` does not depend on
  it, and each lane keeps the single-run kernel's four partial sums in the same order;
  a block whose runs have no leakage (``sigma = kappa = 0``, the paper's law) takes the
  update without the ``sigma W`` term, which gives the same bits (the argument is in
  :func:`_block`) for a third less work per weight;
* the rest of the step is the single-run kernel's own code, called per lane: the
  controller's law without its network term (``control_law`` of the kind without the
  FSNN, 2 for 3 and 7 for 8, with no torque limit; the network's term and the limit are
  added after the fused pass, as ``control_law`` does), the exact plant step
  (``plant_step``), the signals (``signal_eval``), the metrics at the log instants
  (``_friction_actual``, ``accumulate``).  The weight law's dead zone, leakage and
  projection are ``_adapt``'s, written lane-major (``_adapt`` updates one run's weight
  vector; called per lane it would give up the pass over lanes).

So every run's floating-point operations are those of the single-run kernel, in the same
order, and the results (metrics, status, final weights) are bit-identical to it
(``tests/test_sim_batch_major.py`` checks every shipped scenario family and random sweeps).

Which runs it takes (:func:`batch_major_ok`, the documented rule): the continuous-time exact
scheme (``time.mode = "continuous"``) or the sampled controller (``"sampled"``); a PD + FSNN
controller (``pd_fsnn``) or the drive's cascade + FSNN without integral action, with one
adaptation gain for all weights (as every FSNN controller has); any plant friction except a
fitted-model plant.  Everything else (RK4 mode, controllers without an
FSNN, integral action, model plants) runs through the per-run kernel in the same call, and
so does a run that stops early (blow-up): it is run again by the per-run kernel from its
initial state, so its partial result is that kernel's, bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from .._jitcache import guard_cache
from . import _kernels as K
from . import layout as L

__all__ = ["LANES", "batch_major_ok", "run_batch", "closed_loop_lanes"]

#: runs per block when :func:`run_batch` is called without ``lanes``; the sim stage's batch
#: runner picks longer blocks (up to 128 runs: ``fsnn_toolbox.sim.batch._block_lanes``,
#: measured faster although 128 lanes of 101 weights leave the L1 cache for L2)
LANES = 32
#: the held velocity gain and torque of a lane, after the controller output in ``CL``
_K_HELD = L.N_CL
_A_HELD = L.N_CL + 1
#: FSNN input codes that depend on the reference only (``q_d``, ``q_d'``, ``q_d''``)
_EXOGENOUS = (2, 3, 4)


def batch_major_ok(mode: int, ckind: int, cp: np.ndarray, fkind: int, gains: np.ndarray) -> bool:
    """Whether one run goes through the batch-major kernel (the rule in the module docstring).

    Parameters
    ----------
    mode : int
        ``tb[1]``: 0 continuous (exact step), 1 RK4, 2 sampled.
    ckind : int
        Controller kind code (3 PD + FSNN, 8 cascade + FSNN).
    cp : ndarray
        Controller parameters (``cp[6]``: the cascade's integral gain).
    fkind : int
        Friction kind code (:data:`~fsnn_toolbox.sim._kernels.FK_MODEL`: a model plant).
    gains : ndarray
        The run's per-weight adaptation gains (the batch-major kernel takes one gain for all
        weights of a run, as every FSNN controller has).

    Returns
    -------
    bool
    """
    if mode not in (L.MODE_CONTINUOUS, L.MODE_SAMPLED) or gains.size == 0 or fkind == K.FK_MODEL:
        return False
    g = np.ascontiguousarray(gains, dtype=np.float64).view(np.int64)
    if not np.all(g == g[0]):  # bitwise: one gain (and one sign of zero) for every weight
        return False
    if ckind == L.CK_PD_FSNN:
        return True
    return ckind == L.CK_CASCADE_FSNN and not (cp.shape[0] > L.CP_KI and cp[L.CP_KI] != 0.0)


def _ok_mask(mode: int, ckind: np.ndarray, cp: np.ndarray, fkind: np.ndarray,
             gains: np.ndarray) -> np.ndarray:
    """:func:`batch_major_ok` for every run of stacked arrays at once (a leading run axis;
    ``cp`` zero-padded, so a run without the integral-gain entry reads 0 there)."""
    n = ckind.shape[0]
    if mode not in (L.MODE_CONTINUOUS, L.MODE_SAMPLED) or gains.shape[1] == 0:
        return np.zeros(n, dtype=bool)
    g = np.ascontiguousarray(gains, dtype=np.float64).view(np.int64)
    ok = np.all(g == g[:, :1], axis=1) & (fkind != K.FK_MODEL)
    ki = cp[:, L.CP_KI] != 0.0 if cp.shape[1] > L.CP_KI else np.zeros(n, dtype=bool)
    return ok & ((ckind == L.CK_PD_FSNN) | ((ckind == L.CK_CASCADE_FSNN) & ~ki))


@nb.njit(_nrt=False, cache=True, nogil=True, inline="always")
def _lanes_shared(wi, hg, sp, r, sg, p):  # pragma: no cover
    """One neuron ``i`` for every lane, ``phi_i = p`` shared: ``sp += W_i p`` (the dot
    product's partial sum of this neuron) and ``W_i += dt F (p r - sigma W_i)``."""
    for l in range(wi.shape[0]):
        wo = wi[l]
        sp[l] += wo * p
        wi[l] = wo + hg[l] * (p * r[l] - sg[l] * wo)


@nb.njit(_nrt=False, cache=True, nogil=True, inline="always")
def _lanes_own(wi, hg, sp, r, sg, pi):  # pragma: no cover
    """As :func:`_lanes_shared` with each lane's own ``phi_i`` (``pi``)."""
    for l in range(wi.shape[0]):
        wo = wi[l]
        p = pi[l]
        sp[l] += wo * p
        wi[l] = wo + hg[l] * (p * r[l] - sg[l] * wo)


@nb.njit(_nrt=False, cache=True, nogil=True, inline="always")
def _lanes_shared0(wi, hg, sp, r, p):  # pragma: no cover
    """:func:`_lanes_shared` for lanes without leakage (``sigma = kappa = 0``): the same
    bits without the ``sigma W`` term (see :func:`_block`), a third less work per weight."""
    for l in range(wi.shape[0]):
        wo = wi[l]
        sp[l] += wo * p
        wi[l] = wo + hg[l] * (p * r[l])


@nb.njit(_nrt=False, cache=True, nogil=True, inline="always")
def _lanes_own0(wi, hg, sp, r, pi):  # pragma: no cover
    """:func:`_lanes_own` for lanes without leakage (as :func:`_lanes_shared0`)."""
    for l in range(wi.shape[0]):
        wo = wi[l]
        p = pi[l]
        sp[l] += wo * p
        wi[l] = wo + hg[l] * (p * r[l])


@nb.njit(_nrt=False, cache=True, nogil=True)
def _block(idx, pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
           center, omega, lo, hi, nh, form, jidx, jkind, jvs, tb, tf, fx, x0, w, acc, status, VTR, jb,
           shared, W, WK, PHI, S, HG, R, SG, U, ACT, X, CL, PPI, RS, DS, TMP, work, phi1, xin,
           leak_free_ok):  # pragma: no cover
    """Run the lanes ``idx`` (run indices) of one block to the end.

    Work arrays (allocated by the caller): ``W, WK, PHI`` (nw, nl) (``WK``: the weights of
    the lanes that do not adapt at a step); ``S`` (4, nl): the four
    partial sums; ``HG, R, SG, U, ACT`` (nl,): ``dt F`` (the runs' gains are uniform over
    the weights), ``r``, ``sigma``, adapting this step, still running; ``X`` (nl, 3); ``CL``
    (nl, 9): the controller output of :func:`~fsnn_toolbox.sim._kernels.control_law` then
    ``k_held, a_held``; ``VTR`` (nl, n_log - jb): each lane's ``q'`` at the log rows from
    ``jb`` on (the hunting figures); ``RS, DS`` (nl, 3); ``TMP`` (nl, 5) (the plant step's output and its memo of the
    full step's exponentials); ``work, phi1, xin``: one basis
    row.
    """
    nl = idx.shape[0]
    nw = W.shape[0]
    n_steps = tb[L.TB_N_STEPS]
    mode = tb[L.TB_MODE]
    sps = tb[L.TB_STEPS_PER_SAMPLE]
    log_every = tb[L.TB_LOG_EVERY]
    nsub = tb[L.TB_N_SUB]
    h = tf[L.TF_H]
    dt_w = h if mode == L.MODE_CONTINUOUS else h * sps
    n4 = nw - nw % 4
    nin = xsel.shape[0]
    any_proj = False
    # no leakage in any lane (sigma = kappa = 0) and no weight -0.0 at the start: then
    # sigma W is +-0 and p r - (+-0) differs from p r only in the sign of a zero, which
    # changes W only where W is -0.0, and a weight becomes -0.0 only from -0.0 (x + y is
    # -0.0 only when both are); so the update without the term gives the same bits
    # (a run that goes non-finite stops and is run again by the per-run kernel)
    leak_free = leak_free_ok
    for l in range(nl):
        j = idx[l]
        X[l, L.X_Q] = x0[j, L.X_Q]
        X[l, L.X_V] = x0[j, L.X_V]
        X[l, L.X_Z] = x0[j, L.X_Z]
        for i in range(nw):
            W[i, l] = w[j, i]
            if w[j, i] == 0.0 and math.copysign(1.0, w[j, i]) < 0.0:
                leak_free = False
        if lawp[j, L.LAW_SIGMA] != 0.0 or lawp[j, L.LAW_KAPPA] != 0.0:
            leak_free = False
        HG[l] = dt_w * gains[j, 0]
        for i in range(acc.shape[1]):
            acc[j, i] = 0.0
        acc[j, L.ACC_Q_MIN_LAST] = math.inf
        acc[j, L.ACC_Q_MAX_LAST] = -math.inf
        status[j, L.ST_CODE] = 0.0
        status[j, L.ST_TIME] = 0.0
        ACT[l] = 1.0
        for i in range(pp.shape[1]):
            PPI[l, i] = pp[j, i]
        PPI[l, L.PP_TAU_MAX] = math.inf
        if lawp[j, L.LAW_W_MAX] > 0.0:
            any_proj = True
    j0 = idx[0]
    for step in range(n_steps + 1):
        t = step * h
        is_sample = mode != L.MODE_SAMPLED or step % sps == 0
        if shared:
            K.signal_eval(rkind[j0], rp[j0], t, RS[0])
            for l in range(1, nl):
                RS[l, 0] = RS[0, 0]
                RS[l, 1] = RS[0, 1]
                RS[l, 2] = RS[0, 2]
        else:
            for l in range(nl):
                K.signal_eval(rkind[idx[l]], rp[idx[l]], t, RS[l])
        for l in range(nl):
            K.signal_eval(dkind[idx[l]], dp[idx[l]], t, DS[l])
        if is_sample:
            # the controller without its FSNN term: the single-run kernel's control_law for
            # the kind without the network (2 for 3, 7 for 8) and no torque limit (PPI: the
            # run's pp with tau_max = inf); the network's term and the limit follow below
            for l in range(nl):
                j = idx[l]
                K.control_law(L.CK_CASCADE if ckind[j] == L.CK_CASCADE_FSNN else L.CK_INVERSE_DYNAMICS,
                              cp[j], PPI[l], fkind[j], fp[j], X[l, L.X_Q], X[l, L.X_V], X[l, L.X_Z], 0.0,
                              RS[l], xsel, xin, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work,
                              W[:, 0], phi1, CL[l])
                r = CL[l, L.CL_R]
                # adapt this step: running, not the last instant, outside the dead zone
                ad = ACT[l] != 0.0 and step != n_steps and not abs(r) < lawp[j, L.LAW_DEAD_ZONE]
                U[l] = 1.0 if ad else 0.0
                R[l] = r
                SG[l] = lawp[j, L.LAW_SIGMA] + lawp[j, L.LAW_KAPPA] * abs(r)
                S[0, l] = 0.0
                S[1, l] = 0.0
                S[2, l] = 0.0
                S[3, l] = 0.0
            # the features: once for the block, or per lane
            if shared:
                for i in range(nin):
                    xin[i] = RS[0, xsel[i] - 2]
                K.phi_row(xin, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, phi1)
            else:
                for l in range(nl):
                    for i in range(nin):
                        code = xsel[i]
                        if code == 0:
                            xin[i] = X[l, L.X_Q]
                        elif code == 1:
                            xin[i] = X[l, L.X_V]
                        elif code == 2:
                            xin[i] = RS[l, 0]
                        elif code == 3:
                            xin[i] = RS[l, 1]
                        elif code == 4:
                            xin[i] = RS[l, 2]
                        elif code == 5:
                            xin[i] = CL[l, L.CL_E]
                        elif code == 6:
                            xin[i] = CL[l, L.CL_E_DOT]
                        else:
                            xin[i] = CL[l, L.CL_R]
                    K.phi_row(xin, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work, phi1)
                    for i in range(nw):
                        PHI[i, l] = phi1[i]
            # W . phi fused with W += dt F (phi r - sigma W): the dot product reads the old
            # weights; each lane keeps control_law's four partial sums in its order.  A lane
            # that does not adapt at this step (dead zone, last instant) gets its weights
            # back from a copy afterwards (exact; no select in the hot loop)
            n_keep = 0
            for l in range(nl):
                if U[l] == 0.0 and ACT[l] != 0.0:
                    for i in range(nw):
                        WK[i, n_keep] = W[i, l]
                    n_keep += 1
            if shared and leak_free:
                for i in range(0, n4, 4):
                    _lanes_shared0(W[i], HG, S[0], R, phi1[i])
                    _lanes_shared0(W[i + 1], HG, S[1], R, phi1[i + 1])
                    _lanes_shared0(W[i + 2], HG, S[2], R, phi1[i + 2])
                    _lanes_shared0(W[i + 3], HG, S[3], R, phi1[i + 3])
                for i in range(n4, nw):
                    _lanes_shared0(W[i], HG, S[0], R, phi1[i])
            elif leak_free:
                for i in range(0, n4, 4):
                    _lanes_own0(W[i], HG, S[0], R, PHI[i])
                    _lanes_own0(W[i + 1], HG, S[1], R, PHI[i + 1])
                    _lanes_own0(W[i + 2], HG, S[2], R, PHI[i + 2])
                    _lanes_own0(W[i + 3], HG, S[3], R, PHI[i + 3])
                for i in range(n4, nw):
                    _lanes_own0(W[i], HG, S[0], R, PHI[i])
            elif shared:
                for i in range(0, n4, 4):
                    _lanes_shared(W[i], HG, S[0], R, SG, phi1[i])
                    _lanes_shared(W[i + 1], HG, S[1], R, SG, phi1[i + 1])
                    _lanes_shared(W[i + 2], HG, S[2], R, SG, phi1[i + 2])
                    _lanes_shared(W[i + 3], HG, S[3], R, SG, phi1[i + 3])
                for i in range(n4, nw):
                    _lanes_shared(W[i], HG, S[0], R, SG, phi1[i])
            else:
                for i in range(0, n4, 4):
                    _lanes_own(W[i], HG, S[0], R, SG, PHI[i])
                    _lanes_own(W[i + 1], HG, S[1], R, SG, PHI[i + 1])
                    _lanes_own(W[i + 2], HG, S[2], R, SG, PHI[i + 2])
                    _lanes_own(W[i + 3], HG, S[3], R, SG, PHI[i + 3])
                for i in range(n4, nw):
                    _lanes_own(W[i], HG, S[0], R, SG, PHI[i])
            for l in range(nl):
                j = idx[l]
                tau_ad = (S[0, l] + S[1, l]) + (S[2, l] + S[3, l])
                tau = CL[l, L.CL_TAU] + tau_ad
                k = CL[l, L.CL_K]
                tmax = pp[j, L.PP_TAU_MAX]
                if tau > tmax:
                    tau = tmax
                    k = 0.0
                elif tau < -tmax:
                    tau = -tmax
                    k = 0.0
                CL[l, L.CL_TAU] = tau
                CL[l, L.CL_TAU_AD] = tau_ad
                CL[l, L.CL_K] = k
                if ACT[l] != 0.0 and not (abs(tau) <= K._TAU_BLOWUP):
                    ACT[l] = 0.0
                    status[j, L.ST_CODE] = 3.0
                    status[j, L.ST_TIME] = t
            if n_keep:
                n_keep = 0
                for l in range(nl):
                    if U[l] == 0.0 and ACT[l] != 0.0:
                        for i in range(nw):
                            W[i, l] = WK[i, n_keep]
                        n_keep += 1
            if any_proj:
                # the projection onto ||W|| <= w_max, after the update (as _adapt)
                for l in range(nl):
                    wmax = lawp[idx[l], L.LAW_W_MAX]
                    if U[l] != 0.0 and wmax > 0.0:
                        n2 = 0.0
                        for i in range(nw):
                            n2 += W[i, l] * W[i, l]
                        if n2 > wmax * wmax:
                            f = wmax / math.sqrt(n2)
                            for i in range(nw):
                                W[i, l] *= f
        else:
            for l in range(nl):
                j = idx[l]
                e = RS[l, 0] - X[l, L.X_Q]
                ed = RS[l, 1] - X[l, L.X_V]
                CL[l, L.CL_R] = ed + cp[j, L.CP_LAM] * e
                CL[l, L.CL_E] = e
                CL[l, L.CL_E_DOT] = ed
        for l in range(nl):
            if ACT[l] == 0.0:
                continue
            j = idx[l]
            q = X[l, L.X_Q]
            v = X[l, L.X_V]
            if step % log_every == 0:
                # the accumulators at a log instant: the single-run kernel's own accumulate
                lam = cp[j, L.CP_LAM]
                e = CL[l, L.CL_E]
                dist = DS[l, 0]
                tau = CL[l, L.CL_TAU]
                fr = K._friction_actual(fkind[j], fp[j], v, X[l, L.X_Z], tau + dist - pp[j, L.PP_B] * v)
                ilog = step // log_every
                if ilog >= jb and ilog - jb < VTR.shape[1]:
                    VTR[l, ilog - jb] = v
                K.accumulate(acc[j], tf, fx[j], t, q, v, e, CL[l, L.CL_E_DOT], CL[l, L.CL_R], tau,
                             CL[l, L.CL_TAU_AD], fr, dist, RS[l, 1], RS[l, 2], lam)
            if step == n_steps:
                continue
            if is_sample:
                if mode == L.MODE_CONTINUOUS:
                    CL[l, _K_HELD] = CL[l, L.CL_K]
                    CL[l, _A_HELD] = CL[l, L.CL_TAU] + CL[l, _K_HELD] * v
                else:
                    CL[l, _K_HELD] = 0.0
                    CL[l, _A_HELD] = CL[l, L.CL_TAU]
            # the disturbance is exogenous: its midpoint value over the step
            K.signal_eval(dkind[j], dp[j], t + 0.5 * h, DS[l])
            K.plant_step(fkind[j], fp[j], pp[j, L.PP_J], pp[j, L.PP_B] + CL[l, _K_HELD], CL[l, _A_HELD] + DS[l, 0], h, nsub,
                         X[l], TMP[l])
            if not (math.isfinite(X[l, L.X_Q]) and math.isfinite(X[l, L.X_V])):
                ACT[l] = 0.0
                status[j, L.ST_CODE] = 1.0
                status[j, L.ST_TIME] = t + h
            elif not abs(X[l, L.X_V]) <= pp[j, L.PP_V_BLOWUP]:
                ACT[l] = 0.0
                status[j, L.ST_CODE] = 2.0
                status[j, L.ST_TIME] = t + h
            elif not math.isfinite(W[0, l]):
                ACT[l] = 0.0
                status[j, L.ST_CODE] = 4.0
                status[j, L.ST_TIME] = t + h
    for l in range(nl):
        j = idx[l]
        for i in range(nw):
            w[j, i] = W[i, l]


@nb.njit(parallel=True, cache=True, nogil=True)
def closed_loop_lanes(blocks, nblk, shared, pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp,
                      gains, xsel, center, omega, lo, hi, nh, form, jidx, jkind, jvs, work_size,
                      tb, tf, fx, x0, w, acc, status, leak_free_ok=True):  # pragma: no cover
    """Run blocks of lanes in parallel (``prange`` over blocks).

    ``blocks`` (n_blocks, LANES) int64 holds the run indices of each block (the first
    ``nblk[b]`` entries); ``shared[b]``: the block computes ``phi`` once per step.  The other
    arguments are those of :func:`~fsnn_toolbox.sim._kernels.closed_loop_batch` (per-run
    arrays with a leading run axis; ``acc``, ``status`` and ``w`` of the block's runs are
    written); ``leak_free_ok``: False keeps the ``sigma W`` term in every block (the
    reference for the leak-free update)."""
    nw = w.shape[1]
    ws = max(work_size, 1)
    log_every = tb[L.TB_LOG_EVERY]
    n_log = tb[L.TB_N_STEPS] // log_every + 1
    jb = K.trace_start(log_every, tf[L.TF_H], tf[L.TF_LAST_START], n_log)
    for b in nb.prange(blocks.shape[0]):
        nl = nblk[b]
        idx = blocks[b, :nl]
        W = np.empty((nw, nl))
        WK = np.empty((nw, nl))
        PHI = np.empty((nw, nl)) if shared[b] == 0 else np.empty((1, 1))
        S = np.zeros((4, nl))
        V = np.zeros((5, nl))
        X = np.zeros((nl, 3))
        CL = np.zeros((nl, L.N_CL + 2))
        PPI = np.empty((nl, pp.shape[1]))
        RS = np.zeros((nl, 3))
        DS = np.zeros((nl, 3))
        TMP = np.zeros((nl, 5))
        work = np.zeros(ws)
        phi1 = np.zeros(max(nw, 1))
        xin = np.zeros(max(xsel.shape[0], 1))
        VTR = np.empty((nl, n_log - jb))
        _block(idx, pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel,
               center, omega, lo, hi, nh, form, jidx, jkind, jvs, tb, tf, fx, x0, w, acc, status, VTR, jb,
               shared[b] != 0, W, WK, PHI, S, V[0], V[1], V[2], V[3], V[4], X, CL, PPI, RS, DS, TMP, work,
               phi1, xin, leak_free_ok)
        for l in range(nl):
            K.hunting_figures(acc[idx[l]], VTR[l], jb, log_every, tf[L.TF_H], tf[L.TF_LAST_START])


def _plan(ok: np.ndarray, rkind: np.ndarray, rp: np.ndarray, exogenous: bool,
          lanes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Blocks of at most ``lanes`` runs (in run order, runs with one reference kept together
    when the features can be shared), with their sizes and shared-phi flags."""
    runs = np.flatnonzero(ok)
    if exogenous and runs.size:
        # group the runs by reference, stably, so that a block shares phi whenever it can
        keys: dict[tuple[int, bytes], list[int]] = {}
        for j in runs:
            keys.setdefault((int(rkind[j]), rp[j].tobytes()), []).append(int(j))
        groups = list(keys.values())
    else:
        groups = [list(map(int, runs))] if runs.size else []
    blocks: list[list[int]] = []
    flags: list[int] = []
    for g in groups:
        for s in range(0, len(g), lanes):
            blocks.append(g[s:s + lanes])
            flags.append(1 if exogenous else 0)
    nb_ = len(blocks)
    arr = np.zeros((max(nb_, 1), lanes), dtype=np.int64)
    sizes = np.zeros(max(nb_, 1), dtype=np.int64)
    for b, blk in enumerate(blocks):
        arr[b, :len(blk)] = blk
        sizes[b] = len(blk)
    return arr[:nb_], sizes[:nb_], np.array(flags, dtype=np.int64)


#: the leak-free update where it applies (False: the general update everywhere; the
#: benchmark's and the tests' reference, same bits)
LEAK_FREE = True


def run_batch(*args: Any, lanes: int = LANES, batch_major: bool = True,
              leak_free: bool | None = None) -> np.ndarray:
    """Many closed loops, metrics only: the batch-major kernel for the runs it takes, the
    per-run kernel for the others; same arguments and outputs as
    :func:`~fsnn_toolbox.sim._kernels.closed_loop_batch` (``w``, ``acc``, ``status`` are
    written in place), bit-identical to it.

    Parameters
    ----------
    *args
        ``pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel, center, omega,
        lo, hi, nh, form, jidx, jkind, jvs, work_size, tb, tf, fx, x0, w, acc, status``: the
        per-run arrays (leading run axis) and the shared FSNN inputs, basis (``form``: the
        shape code) and time base.
    lanes : int
        Runs per block.
    batch_major : bool
        False: every run through the per-run kernel (the reference).
    leak_free : bool, optional
        The update without the ``sigma W`` term in blocks without leakage (same bits);
        default :data:`LEAK_FREE`.

    Returns
    -------
    ndarray of bool
        Which runs the batch-major kernel ran to the end.
    """
    (pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp, lawp, gains, xsel, center, omega, lo, hi,
     nh, form, jidx, jkind, jvs, work_size, tb, tf, fx, x0, w, acc, status) = args
    n = pp.shape[0]
    nw = w.shape[1]
    mode = int(tb[L.TB_MODE])
    ok = _ok_mask(mode, ckind, cp, fkind, gains) if batch_major and nw > 0 else np.zeros(n, dtype=bool)
    w0 = w.copy()
    if ok.any():
        exo = bool(xsel.size) and all(int(c) in _EXOGENOUS for c in xsel)
        blocks, sizes, shared = _plan(ok, rkind, rp, exo, max(1, int(lanes)))
        # the shape code as a run-time value here: one compiled batch-major kernel for every
        # basis shape (the shared phi is computed once per block step, its loop bounds cost
        # little; a compile per shape costs about a minute on a loaded machine)
        closed_loop_lanes(blocks, sizes, shared, pp, fkind, fp, rkind, rp, dkind, dp, ckind, cp,
                          lawp, gains, xsel, center, omega, lo, hi, nh, int(form), jidx, jkind, jvs,
                          work_size, tb, tf, fx, x0, w, acc, status,
                          LEAK_FREE if leak_free is None else bool(leak_free))
        # a run that stopped early: its partial result is the per-run kernel's
        ok &= status[:, L.ST_CODE] == 0.0
    rest = np.flatnonzero(~ok)
    if rest.size:
        w_r = w0[rest].copy()
        acc_r = np.zeros((rest.size, acc.shape[1]))
        st_r = np.zeros((rest.size, 2))
        K.closed_loop_batch(pp[rest], fkind[rest], fp[rest], rkind[rest], rp[rest], dkind[rest],
                            dp[rest], ckind[rest], cp[rest], lawp[rest], gains[rest], xsel, center,
                            omega, lo, hi, nh, form, jidx, jkind, jvs, work_size, tb, tf, fx[rest],
                            x0[rest], w_r, acc_r, st_r)
        w[rest] = w_r
        acc[rest] = acc_r
        status[rest] = st_r
    return ok


guard_cache(__name__, [K, L])
