"""ident stage (after sim): judge and fit identified models by their simulation error.

``compare`` simulates a model file's forward dynamics on a log (MATLAB's ``compare``);
``identify`` fits a log by the equation or the simulation error (output-error refinement
over truncated windows) beside two parametric friction baselines; ``structures`` holds the
model structures both criteria fit.  The forward dynamics themselves are the sim stage's
(:mod:`fsnn_toolbox.sim.forward`): this stage only drives them.  It sits after ``sim``
because it needs the simulator, and before ``design``/``report``, which may show its
results.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_face

if TYPE_CHECKING:
    from .compare import MODES, CompareResult, compare_log
    from .identify import CRITERIA, IdentResult, ModelScore, identify_log, load_series
    from .oe import OEInfo, SimSeries, refine_simulation, simulation_error, windows
    from .select import SelectResult, parse_select, select_hyperparameters, validate_on_logs
    from .structures import BASELINES, CoulombViscousOffset, DirectionDependent, FSNNStructure, Structure

__all__ = [
    "compare_log", "CompareResult", "MODES", "identify_log", "IdentResult", "ModelScore",
    "CRITERIA", "load_series", "SimSeries", "refine_simulation", "simulation_error", "windows",
    "OEInfo", "Structure", "FSNNStructure", "CoulombViscousOffset", "DirectionDependent",
    "BASELINES", "SelectResult", "select_hyperparameters", "parse_select", "validate_on_logs",
]

__getattr__, __dir__ = lazy_face(__name__, __file__)
