"""Size limits of a sweep, checked before the first run (as ``fsnn simulate`` checks one run).

Per run: the step limit, the neuron-step limit of the closed-loop FSNN and the logged
values of one chunk held in memory together (:func:`fsnn_toolbox.sim.check_run_size` on the
first chunk's runs).  In total: the steps of every run together, estimated from the first
chunk, at most :data:`MAX_SWEEP_STEPS` (``FSNN_MAX_SWEEP_STEPS``).
"""

from __future__ import annotations

from typing import Any

__all__ = ["MAX_SWEEP_STEPS", "check_sweep_size"]

#: plant steps of all runs of one sweep together (1000 runs of simulate's per-run limit)
MAX_SWEEP_STEPS = 50_000_000_000


def check_sweep_size(spec: Any, *, allow_long: bool = False) -> None:
    """Refuse a sweep whose runs, or whose total, exceed the limits.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    allow_long : bool
        Skip the checks (``fsnn sweep --allow-long``).

    Raises
    ------
    ResourceLimitError
        Naming the run or the total and the limit.
    """
    if allow_long or spec.n_runs == 0:
        return
    from ..errors import ResourceLimitError
    from ..sim.simulator import check_run_size

    n = min(spec.n_runs, spec.chunk_size)
    vals = spec.run_values(0, n)
    runs = [spec.scenario_for(vals, j) for j in range(n)]
    try:
        check_run_size(runs)
    except ResourceLimitError as exc:
        raise ResourceLimitError(f"{spec.source}: {exc} (or pass --allow-long to fsnn sweep)") from None
    mean_steps = sum(sc.time.n_steps for sc in runs) / n
    total = mean_steps * spec.n_runs
    from .._inputs import _limit

    limit = _limit("FSNN_MAX_SWEEP_STEPS", MAX_SWEEP_STEPS)
    if total > limit:
        raise ResourceLimitError(
            f"{spec.source}: {spec.n_runs} runs of about {mean_steps:.0f} steps are {total:.3g} steps "
            f"in total, over the limit of {limit:.3g} (FSNN_MAX_SWEEP_STEPS); fewer runs, a coarser "
            "time.step or --allow-long")
