"""Model stage: the Fourier basis, FSNN fitting, learning-rate bounds, metrics, model files."""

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
