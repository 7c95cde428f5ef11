"""Maximum permissible learning rates of the delta rule.

Three bounds, each a different guarantee (print which one a number is):

``eta_max_sample = 2 / sup ||phi||^2``
    per-sample stability: one update ``w += eta e phi`` shrinks that sample's error
    by the factor ``|1 - eta ||phi||^2|``, below 1 iff ``eta`` is below this.  For a
    pure Fourier basis ``||phi||^2`` is the structural constant (``1 + prod N_i`` or
    ``prod(1 + N_i)``), so the bound is known before any data.  This is the bound the
    toolbox means by "maximum permissible learning rate".
``eta_max_mean = 2 / lambda_max(R)``, ``R = E[phi phi^T]``
    stability in the mean (the averaged, batch-gradient dynamics).  Larger, and not a
    per-sample guarantee.
``eta_max_trace = 2 / tr(R)``
    the classical LMS bound; ``tr(R) = E||phi||^2``, so it equals ``eta_max_sample``
    for a pure Fourier basis.

The slowest mode of the mean dynamics decays in about ``1 / (eta lambda_min(R))``
samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._repr import short_repr
from ..errors import ParameterError
from .basis import FourierBasis

__all__ = ["LearningRateBounds", "learning_rate_bounds", "sup_feature_norm_sq",
           "DEFAULT_LEARNING_RATE_FRACTION", "delta_rule_bound"]

#: the paper's learning rate: 25 % of the maximum permissible one (``fsnn lr --fraction``,
#: the delta rule's and the online law's ``learning_rate_fraction``, the gain design's
#: ``adaptation_fraction``)
DEFAULT_LEARNING_RATE_FRACTION = 0.25


def delta_rule_bound(sup_phi_norm_sq: float) -> float:
    """``eta_max_sample = 2 / sup ||phi||^2``, the per-sample stability bound of the delta rule.

    One update ``w += eta e phi`` scales that sample's error by ``1 - eta ||phi||^2``, whose
    magnitude is below 1 for every sample iff ``eta`` is below this.

    Parameters
    ----------
    sup_phi_norm_sq : float
        ``sup ||phi||^2`` over the inputs (structural for a Fourier basis), > 0.

    Returns
    -------
    float

    Examples
    --------
    >>> delta_rule_bound(5.0)
    0.4
    """
    return 2.0 / sup_phi_norm_sq


@short_repr("n_neurons", "sup_phi_norm_sq", "eta_max_sample", "eta_max_mean", "eta_max_trace")
@dataclass(frozen=True)
class LearningRateBounds:
    """Learning-rate bounds of a basis (and, optionally, of data).

    Attributes
    ----------
    n_neurons : int
        Features, linear terms included.
    phi_norm_sq : float
        Structural ``||phi||^2`` of the Fourier part.
    sup_phi_norm_sq : float
        ``sup ||phi||^2`` of all features (over the data when there are linear terms).
    eta_max_sample : float
        ``2 / sup_phi_norm_sq``: the maximum permissible learning rate (per sample).
    eta_max_mean, eta_max_trace : float or None
        ``2 / lambda_max(R)`` and ``2 / tr(R)`` (with data only).
    lambda_min, lambda_max, trace : float or None
        Of ``R = E[phi phi^T]`` (with data only).
    n_samples : int
        Samples behind ``R`` (0 without data).
    """

    n_neurons: int
    phi_norm_sq: float
    sup_phi_norm_sq: float
    eta_max_sample: float
    eta_max_mean: float | None = None
    eta_max_trace: float | None = None
    lambda_min: float | None = None
    lambda_max: float | None = None
    trace: float | None = None
    n_samples: int = 0

    def convergence_samples(self, learning_rate: float) -> float | None:
        """Slowest-mode time constant ``1 / (eta lambda_min)`` in samples (None without data).

        Parameters
        ----------
        learning_rate : float
            The delta rule's ``eta``.

        Returns
        -------
        float or None
        """
        if self.lambda_min is None:
            return None
        return 1.0 / (learning_rate * self.lambda_min) if self.lambda_min > 0 else math.inf

    def to_dict(self, fraction: float = DEFAULT_LEARNING_RATE_FRACTION) -> dict[str, object]:
        """JSON-ready dict, with the learning rate at ``fraction`` of ``eta_max_sample``.

        Parameters
        ----------
        fraction : float
            Fraction of ``eta_max_sample`` reported as the rate to use.

        Returns
        -------
        dict
        """
        eta = fraction * self.eta_max_sample
        d = dict(self.__dict__)
        d.update(
            bound_used="eta_max_sample = 2 / sup ||phi||^2 (per-sample stability)",
            fraction=fraction,
            learning_rate=eta,
            convergence_samples=self.convergence_samples(eta),
        )
        return d


def sup_feature_norm_sq(
    basis: FourierBasis, X: np.ndarray | None = None, L: np.ndarray | None = None
) -> float:
    """``sup ||[phi(x), l]||^2``: structural for the Fourier part, exact over data for the rest."""
    if L is None or L.size == 0:
        if X is None or not basis.jump:
            return basis.sup_phi_norm_sq
    if X is None:
        raise ParameterError("linear terms make sup ||phi||^2 data-dependent: pass the data")
    total = np.full(X.shape[0], basis.phi_norm_sq)
    if basis.jump:
        total += (basis.evaluate(X)[:, basis.n_fourier :] ** 2).sum(axis=1)
    if L is not None and L.size:
        total += (np.asarray(L, dtype=float).reshape(X.shape[0], -1) ** 2).sum(axis=1)
    return float(total.max()) if total.size else basis.sup_phi_norm_sq


def learning_rate_bounds(
    basis: FourierBasis,
    X: np.ndarray | None = None,
    L: np.ndarray | None = None,
    *,
    gram: np.ndarray | None = None,
) -> LearningRateBounds:
    """Learning-rate bounds of the delta rule on ``basis`` (see the module docstring).

    Parameters
    ----------
    basis : FourierBasis
        The network's basis.
    X : ndarray, shape (n, m), optional
        Basis inputs; gives the data-driven bounds.
    L : ndarray, shape (n, p), optional
        Linear regressors beside the basis.
    gram : ndarray, shape (k, k), optional
        ``Phi^T Phi`` of these data when already known (a least-squares fit has it);
        saves a pass over the data.

    Returns
    -------
    LearningRateBounds

    Examples
    --------
    >>> from fsnn_toolbox.model.basis import FourierBasis
    >>> b = FourierBasis((2, 2), ((-1, 1), (-1, 1)), (3.0, 3.0))
    >>> learning_rate_bounds(b).eta_max_sample  # 2 / (1 + 2^2)
    0.4
    """
    n_lin = 0 if L is None else int(np.asarray(L).reshape(len(np.asarray(L)), -1).shape[1])
    sup = sup_feature_norm_sq(basis, X, L)
    common = {
        "n_neurons": basis.n_neurons + n_lin,
        "phi_norm_sq": basis.phi_norm_sq,
        "sup_phi_norm_sq": sup,
        "eta_max_sample": delta_rule_bound(sup),
    }
    if X is None:
        return LearningRateBounds(**common)  # type: ignore[arg-type]
    X = np.asarray(X, dtype=float).reshape(len(X), -1)
    n = X.shape[0]
    if n == 0:
        raise ParameterError("data-driven learning-rate bounds need at least one sample")
    Lm = np.zeros((n, 0)) if L is None else np.asarray(L, dtype=float).reshape(n, -1)
    if gram is None:
        from .lstsq import NormalEquations  # scipy.linalg: not for the bounds without data

        basis.check_memory(min(n, 65536), what="compute R = E[phi phi^T]")
        ne = NormalEquations(basis.n_neurons + n_lin)
        ne.add_stream(lambda a, b, buf: basis.features(X[a:b], Lm[a:b], buf), np.zeros(n))
        gram = ne.full_gram()
    R = gram / n
    ev = np.linalg.eigvalsh(R)
    tr = float(np.trace(R))
    return LearningRateBounds(
        **common,  # type: ignore[arg-type]
        eta_max_mean=2.0 / float(ev[-1]),
        eta_max_trace=2.0 / tr,
        lambda_min=float(max(ev[0], 0.0)),
        lambda_max=float(ev[-1]),
        trace=tr,
        n_samples=n,
    )
