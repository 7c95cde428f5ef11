"""Stability of the sampled PD + FSNN loop: the largest adaptation gain at sample time T.

The sampled controller measures ``e_k, e'_k`` at ``t_k = k T``, holds
``tau_k = J (q_d'' + lam e'_k) + B (q_d' + lam e_k) + W_k^T phi_k + K_v r_k`` over the
period (zero-order hold) and updates ``W_{k+1} = W_k + eta phi_k r_k`` with the paper's
learning rate ``eta = F T``.  Linearised about ``q_d = 0`` with the regressor frozen over
the slowest mode, the loop acts on ``(e, e', s)`` with ``s = phi^T (W^ - W)`` (the torque
error of the network along ``phi``; directions orthogonal to ``phi`` are neutral)::

    plant between samples:  J e'' + B e' = -v_k
    held torque error:      v_k = (K_v + B) lam e_k + (K_v + J lam) e'_k + s_k
    weights:                s_{k+1} = s_k + eta ||phi||^2 (lam e_k + e'_k)

The plant part is discretised exactly (zero-order hold, matrix exponential).  This is a
3 x 3 linear recursion, a linear check and not a second copy of the closed-loop physics,
which lives in :mod:`fsnn_toolbox.sim`.  Without adaptation the loop needs roughly
``(K_v + J lam) T / J < 2`` (for ``B = 0``); the paper's ``K_v = 2`` at ``T = 0.01`` s gives
6.5, so no adaptation gain makes that sampled loop stable.

``||phi||^2`` is a constant of the Fourier basis (``cos^2 + sin^2 = 1``), so the bound is
known before any data; jump neurons add 1 each (:attr:`FourierBasis.sup_phi_norm_sq`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .._repr import short_repr
from ..model.lr import delta_rule_bound
from .loop import LoopDescription, as_loop, checked

__all__ = ["SampledBound", "sampled_loop_matrix", "sampled_spectral_radius",
           "sampled_adaptation_bound"]


def _phi_norm_sq(owner: str, basis_or_phi_norm_sq: Any) -> float:
    if hasattr(basis_or_phi_norm_sq, "sup_phi_norm_sq"):
        return float(basis_or_phi_norm_sq.sup_phi_norm_sq)
    return checked(owner, "basis_or_phi_norm_sq", basis_or_phi_norm_sq)


def _plant_zoh(inertia: float, damping: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.linalg import expm

    M = np.zeros((3, 3))
    M[0, 1] = 1.0
    M[1, 1] = -damping / inertia
    M[1, 2] = -1.0 / inertia
    E = expm(M * T)
    return E[:2, :2], E[:2, 2:3]


def sampled_loop_matrix(adaptation_gain: float, loop: LoopDescription | None = None, *,
                        inertia: float | None = None, kv: float | None = None,
                        lam: float | None = None, sample_time: float | None = None,
                        phi_norm_sq: float | None = None,
                        damping: float | None = None) -> np.ndarray:
    """The 3 x 3 matrix of the linearised sampled loop on ``(e, e', s)``.

    Parameters
    ----------
    adaptation_gain : float
        ``F`` in N m (per rad); the per-sample learning rate is ``eta = F T`` (N m s).
    loop : LoopDescription, optional
        The loop (its ``J``, ``K_v``, ``lambda``, ``T``, ``B``; ``||phi||^2`` may still be
        given here), instead of the keyword arguments.
    inertia, kv, lam, damping : float
        ``J`` (kg m^2), ``K_v`` (N m s/rad), ``lambda`` (1/s), ``B`` (N m s/rad, default 0).
    sample_time : float
        ``T`` in s.
    phi_norm_sq : float
        ``||phi||^2`` (dimensionless, >= 0).

    Returns
    -------
    ndarray, shape (3, 3)
    """
    owner = "sampled_loop_matrix"
    if loop is not None and phi_norm_sq is None:
        phi_norm_sq = loop.phi_norm_sq
    loop = as_loop(owner, loop, inertia=inertia, kv=kv, lam=lam, sample_time=sample_time,
                   damping=damping)
    J, kv_, lam_ = loop.need("inertia", owner), loop.need("kv", owner), loop.need("lam", owner)
    T, B = loop.need("sample_time", owner), loop.damping
    P = checked(owner, "phi_norm_sq", phi_norm_sq, strict=False)
    F = checked(owner, "adaptation_gain", adaptation_gain, strict=False)
    return _assemble(F * T * P, _plant_zoh(J, B, T), kv=kv_, lam=lam_, inertia=J, damping=B)


def _assemble(eta_p: float, zoh: tuple[np.ndarray, np.ndarray], *, kv: float, lam: float,
              inertia: float, damping: float) -> np.ndarray:
    Ad, Bd = zoh
    K = np.array([[(kv + damping) * lam, kv + inertia * lam]])
    A = np.zeros((3, 3))
    A[:2, :2] = Ad + Bd @ K   # Bd carries the -1/J of the plant input
    A[:2, 2:3] = Bd
    A[2, 0] = eta_p * lam
    A[2, 1] = eta_p
    A[2, 2] = 1.0
    return A


def sampled_spectral_radius(adaptation_gain: float, **kwargs: Any) -> float:
    """Spectral radius of :func:`sampled_loop_matrix`.

    Parameters
    ----------
    adaptation_gain : float
        ``F`` in N m.
    **kwargs
        The other arguments of :func:`sampled_loop_matrix` (``loop`` or ``inertia``,
        ``kv``, ``lam``, ``sample_time``, ``phi_norm_sq``, ``damping``).

    Returns
    -------
    float
    """
    return float(np.max(np.abs(np.linalg.eigvals(sampled_loop_matrix(adaptation_gain, **kwargs)))))


@short_repr("sample_time", "pd_stable", "adaptation_gain_max", "learning_rate_max")
@dataclass(frozen=True)
class SampledBound:
    """The largest stable adaptation gain of the sampled loop.

    Attributes
    ----------
    sample_time : float
        ``T`` in s.
    inertia, kv, lam, damping : float
        ``J`` (kg m^2), ``K_v`` (N m s/rad), ``lambda`` (1/s), ``B`` (N m s/rad).
    phi_norm_sq : float
        ``||phi||^2`` used (sup over x, jump neurons included).
    pd_spectral_radius : float
        Spectral radius of the loop without adaptation (its plant-and-PD part).
    pd_stable : bool
        Whether that is < 1.  If not, no adaptation gain helps (``adaptation_gain_max = 0``).
    pd_condition : float
        ``(K_v + J lam) T / J`` (for ``B = 0`` the PD loop is stable roughly while < 2).
    adaptation_gain_max : float
        Largest ``F`` (N m) with spectral radius < 1 (bisection to 1e-9 relative).
    learning_rate_max : float
        ``eta_max = F_max T`` in N m s: the per-sample step of ``W += eta phi r``.
    delta_rule_bound : float
        ``2 / ||phi||^2``: the offline per-sample delta-rule bound, for comparison (its
        error signal is a torque, the loop's is ``r`` in rad/s, so the two differ by the
        loop's gain from torque to ``r``, roughly ``1 / (K_v + B)``).
    ratio_to_delta_rule : float
        ``learning_rate_max / delta_rule_bound``.
    """

    sample_time: float
    inertia: float
    kv: float
    lam: float
    damping: float
    phi_norm_sq: float
    pd_spectral_radius: float
    pd_stable: bool
    pd_condition: float
    adaptation_gain_max: float
    learning_rate_max: float
    delta_rule_bound: float
    ratio_to_delta_rule: float

    def spectral_radius(self, adaptation_gain: float) -> float:
        """Spectral radius of the linearised loop at another adaptation gain.

        Parameters
        ----------
        adaptation_gain : float
            ``F`` in N m.

        Returns
        -------
        float
        """
        return sampled_spectral_radius(
            adaptation_gain, inertia=self.inertia, kv=self.kv, lam=self.lam,
            sample_time=self.sample_time, phi_norm_sq=self.phi_norm_sq, damping=self.damping)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return asdict(self)


def sampled_adaptation_bound(basis_or_phi_norm_sq: Any, *, inertia: float | None = None,
                             kv: float | None = None, lam: float | None = None,
                             sample_time: float | None = None,
                             damping: float | None = None) -> SampledBound:
    """Largest adaptation gain ``F`` (and ``eta = F T``) for a stable sampled loop.

    Parameters
    ----------
    basis_or_phi_norm_sq : FourierBasis, float or LoopDescription
        The network's basis (its ``sup_phi_norm_sq`` is used), ``||phi||^2`` itself, or the
        whole loop (its ``phi_norm_sq``, ``J``, ``K_v``, ``lambda``, ``T``, ``B``; then no
        other argument).
    inertia : float
        ``J`` in kg m^2.
    kv : float
        ``K_v`` in N m s/rad.
    lam : float
        ``lambda`` in 1/s.
    sample_time : float
        ``T`` in s.
    damping : float, optional
        ``B`` in N m s/rad (default 0).

    Returns
    -------
    SampledBound

    Examples
    --------
    >>> sb = sampled_adaptation_bound(5.0, inertia=0.003164, kv=2, lam=15, sample_time=0.01)
    >>> sb.pd_stable, sb.adaptation_gain_max
    (False, 0.0)
    """
    owner = "sampled_adaptation_bound"
    if isinstance(basis_or_phi_norm_sq, LoopDescription):
        loop = as_loop(owner, basis_or_phi_norm_sq, inertia=inertia, kv=kv, lam=lam,
                       sample_time=sample_time, damping=damping)
        P = loop.need("phi_norm_sq", owner)
    else:
        P = _phi_norm_sq(owner, basis_or_phi_norm_sq)
        loop = as_loop(owner, None, inertia=inertia, kv=kv, lam=lam, sample_time=sample_time,
                       damping=damping)
    return _sampled_bound(loop, P)


def _sampled_bound(loop: LoopDescription, phi_norm_sq: float) -> SampledBound:
    # the bound of a validated loop at ||phi||^2 = phi_norm_sq (> 0, not checked again)
    owner = "sampled_adaptation_bound"
    P = phi_norm_sq
    J, kv, lam = loop.need("inertia", owner), loop.need("kv", owner), loop.need("lam", owner)
    T, B = loop.need("sample_time", owner), loop.damping
    A0 = _assemble(0.0 * T * P, _plant_zoh(J, B, T), kv=kv, lam=lam, inertia=J,
                   damping=B)[:2, :2]
    rho_pd = float(np.max(np.abs(np.linalg.eigvals(A0))))
    pd_stable = rho_pd < 1.0
    f_max = 0.0
    if pd_stable:
        zoh = _plant_zoh(J, B, T)

        def rho(F: float) -> float:
            A = _assemble(F * T * P, zoh, kv=kv, lam=lam, inertia=J, damping=B)
            return float(np.max(np.abs(np.linalg.eigvals(A))))

        scale = (kv + B) / (P * T)   # F at which eta ||phi||^2 equals the loop gain K_v + B
        grid = scale * np.geomspace(1e-6, 1e6, 241)
        lo, hi = 0.0, math.nan
        for F in grid:
            if rho(F) >= 1.0:
                hi = float(F)
                break
            lo = float(F)
        if math.isnan(hi):
            f_max = math.inf
        else:
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if rho(mid) < 1.0:
                    lo = mid
                else:
                    hi = mid
                if hi - lo <= 1e-9 * hi:
                    break
            f_max = lo
    eta_max = f_max * T
    delta = delta_rule_bound(P)
    return SampledBound(
        sample_time=T, inertia=J, kv=kv, lam=lam, damping=B, phi_norm_sq=P,
        pd_spectral_radius=rho_pd, pd_stable=pd_stable, pd_condition=(kv + J * lam) * T / J,
        adaptation_gain_max=f_max, learning_rate_max=eta_max, delta_rule_bound=delta,
        ratio_to_delta_rule=eta_max / delta,
    )
