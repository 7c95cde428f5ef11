"""Design stage: eps_N, Lyapunov ultimate bounds, gain design and the certificate (CasADi),
the error loop (python-control) and the sampled adaptation bound.

CasADi and python-control are imported inside the functions that use them, so importing
this package costs only numpy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_face

if TYPE_CHECKING:
    from .bounds import LAWS, UltimateBounds, kv_min, ultimate_bounds
    from .certificate import Certificate, lyapunov_certificate, lyapunov_derivative
    from .check import Check, GainCheck, check_gains
    from .eps import EpsBound, eps_from_model, eps_from_residuals, eps_sup, weight_bound
    from .errorloop import ErrorLoop, error_loop, error_loop_system, l1_norms_closed_form
    from .gains import GainDesign, design_gains
    from .loop import LoopDescription
    from .sampled import (
        SampledBound,
        sampled_adaptation_bound,
        sampled_loop_matrix,
        sampled_spectral_radius,
    )
    from .simcheck import SimulationCheck, crosscheck_simulation

__all__ = [
    "LoopDescription",
    "LAWS",
    "UltimateBounds",
    "ultimate_bounds",
    "kv_min",
    "Certificate",
    "lyapunov_certificate",
    "lyapunov_derivative",
    "Check",
    "GainCheck",
    "check_gains",
    "EpsBound",
    "eps_from_model",
    "eps_from_residuals",
    "eps_sup",
    "weight_bound",
    "ErrorLoop",
    "error_loop",
    "error_loop_system",
    "l1_norms_closed_form",
    "GainDesign",
    "design_gains",
    "SimulationCheck",
    "crosscheck_simulation",
    "SampledBound",
    "sampled_adaptation_bound",
    "sampled_loop_matrix",
    "sampled_spectral_radius",
]

__getattr__, __dir__ = lazy_face(__name__, __file__)
