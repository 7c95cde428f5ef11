"""Model stage: the Fourier basis, FSNN fitting, learning-rate bounds, metrics, model files.

Lazy (PEP 562, :mod:`fsnn_toolbox._lazy`): importing the stage or one of its modules loads
no other module of it (scikit-learn and numba come with the regressor and the kernels).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_face

if TYPE_CHECKING:
    from .basis import FourierBasis, n_neurons, structural_phi_norm_sq
    from .fsnn import FSNNRegressor
    from .lr import (
        DEFAULT_LEARNING_RATE_FRACTION,
        LearningRateBounds,
        delta_rule_bound,
        learning_rate_bounds,
    )
    from .lstsq import LstsqInfo, NormalEquations
    from .metrics import FitMetrics, fit_metrics, residual_autocorrelation
    from .modelfile import SavedModel, load_model, save_model

__all__ = [
    "FourierBasis",
    "n_neurons",
    "structural_phi_norm_sq",
    "FSNNRegressor",
    "LearningRateBounds",
    "learning_rate_bounds",
    "DEFAULT_LEARNING_RATE_FRACTION",
    "delta_rule_bound",
    "LstsqInfo",
    "NormalEquations",
    "FitMetrics",
    "fit_metrics",
    "residual_autocorrelation",
    "SavedModel",
    "load_model",
    "save_model",
]

__getattr__, __dir__ = lazy_face(__name__, __file__)
