"""Sweep stage: grids and seeded Monte Carlo draws over scenario parameters, run on the
compiled batch kernel locally or on Dask, with a robustness summary.

It imports data, model, sim and design (never report); pandas, numba and dask are imported
inside the functions that use them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_face

if TYPE_CHECKING:
    from .runner import SweepResult, read_runs, result_format, run_chunk, run_sweep
    from .spec import DISTRIBUTIONS, FIGURES, SweepParameter, SweepSpec, load_sweep, sweep_from_dict
    from .summary import RobustnessSummary, read_summary, spearman, summarize

__all__ = [
    "DISTRIBUTIONS", "FIGURES", "SweepParameter", "SweepSpec", "load_sweep", "sweep_from_dict",
    "RobustnessSummary", "summarize", "spearman", "read_summary", "run_sweep", "run_chunk", "SweepResult",
    "read_runs", "result_format",
]

__getattr__, __dir__ = lazy_face(__name__, __file__)
