"""sim stage: friction models, the wheel plant, controllers and weight laws, the compiled
closed-loop kernel, scenarios (TOML), the paper's study and python-control blocks.

Lazy (PEP 562, :mod:`fsnn_toolbox._lazy`): importing the stage or one of its modules loads
no other module of it; numba, python-control and pandas are imported when first used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_face

if TYPE_CHECKING:
    from .compensator import compensator_nlsys, fsnn_compensator
    from .controllers import CONTROLLER_KINDS, FSNN_INPUTS, Controller
    from .convergence import Convergence, ConvergenceCriterion, reference_period, weights_convergence
    from .friction import (
        FRICTION_MODELS,
        LUGRE_1995,
        Coulomb,
        FrictionFit,
        FrictionModel,
        Karnopp,
        LuGre,
        Stribeck,
        TanhCoulomb,
        TanhStribeck,
        Viscous,
        friction_from_dict,
    )
    from .laws import LearningGain, WeightLaw
    from .paper import PaperStudy, learning_rate_sweep, run_paper_study
    from .pcontrol import closed_loop_nlsys, controller_nlsys, initial_state, plant_nlsys
    from .plant import Plant
    from .scenario import Scenario, TimeBase, builtin_scenarios, load_scenario, scenario_from_dict
    from .signals import Signal
    from .simulator import BatchResult, SimulationResult, sampled_loop_factor, simulate, simulate_batch
    from .transfer import TransferCase, TransferResult, transfer_test

__all__ = [
    "FrictionModel", "FrictionFit", "Coulomb", "Viscous", "Stribeck", "Karnopp", "LuGre",
    "LUGRE_1995", "TanhCoulomb", "TanhStribeck", "FRICTION_MODELS", "friction_from_dict",
    "Plant", "Signal", "Controller", "CONTROLLER_KINDS", "FSNN_INPUTS", "WeightLaw",
    "LearningGain", "TimeBase", "Scenario", "load_scenario", "scenario_from_dict",
    "builtin_scenarios", "simulate", "simulate_batch", "SimulationResult", "BatchResult",
    "sampled_loop_factor", "run_paper_study", "PaperStudy", "plant_nlsys", "controller_nlsys",
    "closed_loop_nlsys", "initial_state", "Convergence", "ConvergenceCriterion", "weights_convergence",
    "reference_period", "transfer_test", "TransferResult", "TransferCase", "learning_rate_sweep",
    "fsnn_compensator", "compensator_nlsys",
]

__getattr__, __dir__ = lazy_face(__name__, __file__)
