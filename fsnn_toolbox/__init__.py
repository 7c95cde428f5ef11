"""fsnn_toolbox: Fourier Series Neural Networks for friction identification and
PD + FSNN adaptive control design checks.

The public API is imported lazily (PEP 562), so ``import fsnn_toolbox`` and the
``fsnn`` CLI start fast; the stages load numpy, numba, python-control and CasADi
only when used.
"""

from __future__ import annotations

import importlib
from typing import Any

from ._version import __version__

#: public name -> module that defines it
_API: dict[str, str] = {
    # errors
    "FSNNInputError": "errors",
    "DatasetError": "errors",
    "ModelFileError": "errors",
    "ConfigError": "errors",
    "ParameterError": "errors",
    "ResourceLimitError": "errors",
    "OutputError": "errors",
    "NotFittedError": "errors",
    "DivergenceError": "errors",
    "SimulationError": "errors",
    "DesignCheckFailed": "errors",
    "MissingExtraError": "errors",
    "FSNNWarning": "errors",
    "IllConditionedWarning": "errors",
    # data stage
    "Dataset": "data",
    "load_log": "data",
    "write_log": "data",
    "derive_signals": "data",
    "read_header": "data",
    "NonUniformSamplingWarning": "data",
    "find_transitions": "data",
    "exclude_transitions": "data",
    # model stage
    "FourierBasis": "model.basis",
    "n_neurons": "model.basis",
    "structural_phi_norm_sq": "model.basis",
    "FSNNRegressor": "model.fsnn",
    "LearningRateBounds": "model.lr",
    "learning_rate_bounds": "model.lr",
    "FitMetrics": "model.metrics",
    "fit_metrics": "model.metrics",
    "residual_autocorrelation": "model.metrics",
    "SavedModel": "model.modelfile",
    "save_model": "model.modelfile",
    "load_model": "model.modelfile",
    "FitResult": "model.workflow",
    "PredictResult": "model.workflow",
    "fit_log": "model.workflow",
    "fit_dataset": "model.workflow",
    "load_fit_data": "model.workflow",
    "predict_log": "model.workflow",
    # sim stage
    "FrictionModel": "sim",
    "Coulomb": "sim",
    "Viscous": "sim",
    "Stribeck": "sim",
    "Karnopp": "sim",
    "LuGre": "sim",
    "TanhCoulomb": "sim",
    "TanhStribeck": "sim",
    "Plant": "sim",
    "Controller": "sim",
    "WeightLaw": "sim",
    "Scenario": "sim",
    "load_scenario": "sim",
    "simulate": "sim",
    "simulate_batch": "sim",
    "SimulationResult": "sim",
    "BatchResult": "sim",
    "run_paper_study": "sim",
    "PaperStudy": "sim",
    "plant_nlsys": "sim",
    "controller_nlsys": "sim",
    "closed_loop_nlsys": "sim",
    "Signal": "sim",
    "TimeBase": "sim",
    "LearningGain": "sim",
    "FrictionFit": "sim",
    "friction_from_dict": "sim",
    "scenario_from_dict": "sim",
    "builtin_scenarios": "sim",
    "sampled_loop_factor": "sim",
    "initial_state": "sim",
    "transfer_test": "sim",
    "TransferResult": "sim",
    "weights_convergence": "sim",
    "Convergence": "sim",
    "ConvergenceCriterion": "sim",
    "characterise_hunting": "sim.hunting",
    "HuntingResult": "sim.hunting",
    "fsnn_compensator": "sim",
    "compensator_nlsys": "sim",
    # design stage
    "check_gains": "design",
    "LoopDescription": "design",
    "GainCheck": "design",
    "ultimate_bounds": "design",
    "UltimateBounds": "design",
    "kv_min": "design",
    "lyapunov_certificate": "design",
    "Certificate": "design",
    "error_loop": "design",
    "ErrorLoop": "design",
    "design_gains": "design",
    "GainDesign": "design",
    "sampled_adaptation_bound": "design",
    "SampledBound": "design",
    "eps_from_model": "design",
    "eps_sup": "design",
    "EpsBound": "design",
    "eps_from_residuals": "design",
    "weight_bound": "design",
    "crosscheck_simulation": "design",
    "SimulationCheck": "design",
    "lyapunov_derivative": "design",
    "error_loop_system": "design",
    "l1_norms_closed_form": "design",
    "sampled_loop_matrix": "design",
    "sampled_spectral_radius": "design",
    "Check": "design",
    # ident stage (issue 13): simulation error, output-error fitting, baselines
    "compare_log": "ident",
    "CompareResult": "ident",
    "identify_log": "ident",
    "IdentResult": "ident",
    "ForwardModel": "sim.forward",
    "resid": "model.resid",
    # issue 23: shaped fits, cross-validated hyperparameters, other logs
    "ShapeSpec": "model.shape",
    "ShapeConstraints": "model.shape",
    "ShapedInfo": "model.shape",
    "shape_constraints": "model.shape",
    "smoothness_penalty": "model.shape",
    "solve_shaped_lstsq": "model.shape",
    "solve_shaped_normal": "model.shape",
    "project_weights": "model.shape",
    "select_hyperparameters": "ident",
    "SelectResult": "ident",
    "validate_on_logs": "ident",
    "hunting_check": "design.hunting",
    "HuntingCheck": "design.hunting",
    "switch_model_cycle": "design.hunting",
    "SwitchCycle": "design.hunting",
    # report stage
    "build_report": "report",
    "load_recipe": "report",
    "run_study": "report",
    "Study": "report",
    "Recipe": "report",
    "ReportOutput": "report",
    "render_html": "report",
    "html_to_pdf": "report",
    # sweep stage
    "load_sweep": "sweep",
    "sweep_from_dict": "sweep",
    "SweepSpec": "sweep",
    "run_sweep": "sweep",
    "SweepResult": "sweep",
    "summarize": "sweep",
    "RobustnessSummary": "sweep",
    "read_runs": "sweep",
    "read_summary": "sweep",
    # export stage
    "export_c": "export",
    "export_controller_c": "export",
    "ExportResult": "export",
    "weight_law_for": "export",
    "verify_model_export": "export",
    "VerifyResult": "export",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    mod = _API.get(name)
    if mod is None:
        raise AttributeError(f"module 'fsnn_toolbox' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
