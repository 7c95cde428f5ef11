"""The paper's delta rule (eq. 7): per-sample gradient descent on ``e^2 / 2``."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .._repr import short_repr
from ..errors import DivergenceError
from .basis import FourierBasis

__all__ = ["DeltaRuleResult", "run_delta_rule"]


@short_repr("weights", "n_epochs", "stopped_early")
@dataclass
class DeltaRuleResult:
    """Outcome of :func:`run_delta_rule`.

    Attributes
    ----------
    weights : ndarray
        Final weights (basis neurons, then linear terms).
    loss_history : list of float
        Mean of ``e^2 / 2`` over each epoch, with ``e`` the a-priori error of each
        sample just before its update (the usual LMS learning curve).
    n_epochs : int
        Epochs run.
    stopped_early : bool
        True when the relative improvement stayed below ``tol`` for ``patience`` epochs.
    """

    weights: np.ndarray
    loss_history: list[float] = field(default_factory=list)
    n_epochs: int = 0
    stopped_early: bool = False


def run_delta_rule(
    basis: FourierBasis,
    X: np.ndarray,
    L: np.ndarray,
    y: np.ndarray,
    weights: np.ndarray,
    learning_rate: float,
    *,
    epochs: int = 1,
    shuffle: bool = True,
    rng: np.random.Generator | None = None,
    tol: float = 0.0,
    patience: int = 3,
    project: Callable[[np.ndarray], None] | None = None,
) -> DeltaRuleResult:
    """Run the delta rule from ``weights`` (updated in place) for up to ``epochs`` epochs.

    Parameters
    ----------
    basis : FourierBasis
        The network's basis.
    X : ndarray, shape (n, m)
        Basis inputs.
    L : ndarray, shape (n, p)
        Linear regressors (``p`` may be 0).
    y : ndarray, shape (n,)
        Targets.
    weights : ndarray, shape (n_neurons + p,)
        Initial weights; updated in place.
    learning_rate : float
        ``eta`` of ``dW = eta e phi``.
    epochs : int
        Maximum number of passes.
    shuffle : bool
        Visit the samples in a new seeded random order each epoch.
    rng : numpy.random.Generator, optional
        Source of the shuffles.
    tol, patience : float, int
        Early stop when ``(loss_prev - loss) / loss_prev < tol`` for ``patience``
        consecutive epochs (``tol = 0`` disables it).
    project : callable, optional
        Called with the weights (to change in place) after every epoch: the projection onto
        a constraint set (the projected delta rule of a shaped fit).

    Returns
    -------
    DeltaRuleResult

    Raises
    ------
    DivergenceError
        When an a-priori error exceeds ``1e6 (1 + max|y|)`` or is not finite; the
        message names the epoch and sample.  The weights are then not usable.
    """
    from ._kernels import delta_epoch

    n = y.shape[0]
    X = np.ascontiguousarray(X, dtype=np.float64)
    L = np.ascontiguousarray(L, dtype=np.float64).reshape(n, -1)
    y = np.ascontiguousarray(y, dtype=np.float64)
    blowup = 1e6 * (1.0 + float(np.max(np.abs(y)))) if n else math.inf
    work = np.empty(basis.work_size)
    phi = np.empty(basis.n_neurons + L.shape[1])
    rng = rng if rng is not None else np.random.default_rng(0)
    out = DeltaRuleResult(weights)
    stall = 0
    order = np.arange(n, dtype=np.int64)
    for epoch in range(1, epochs + 1):
        if shuffle:
            order = rng.permutation(n).astype(np.int64)
        sse, bad = delta_epoch(
            X, L, y, order, weights, float(learning_rate), blowup, *basis.kernel_args(), work, phi
        )
        if bad >= 0:
            raise DivergenceError(
                f"delta rule diverged in epoch {epoch} at sample {int(order[bad])}: "
                f"|error| exceeded {blowup:.3g} with learning_rate {learning_rate:.6g}; "
                "use a learning rate below the maximum permissible one "
                "(learning_rate_fraction < 1)"
            )
        if project is not None:
            project(weights)
        loss = 0.5 * sse / max(n, 1)
        if out.loss_history and tol > 0:
            prev = out.loss_history[-1]
            stall = stall + 1 if prev <= 0 or (prev - loss) / prev < tol else 0
        out.loss_history.append(loss)
        out.n_epochs = epoch
        if tol > 0 and stall >= patience:
            out.stopped_early = True
            break
    return out
