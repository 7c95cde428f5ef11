"""The sweep spec's schema: its tables as pydantic models (keys, types, ranges, the text of
each key's message), used by :func:`~fsnn_toolbox.sweep.spec.sweep_from_dict` and exported
as JSON Schema (``fsnn schema sweep``).  The dotted scenario keys of ``[overrides]``,
``[grid]`` and ``[random]`` are checked against the scenario by the loader.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from .._config import OneOf, OpenTable, Table

__all__ = ["SweepFile", "SweepSchema", "SweepTable", "SpecTable", "BoundsTable", "SummaryTable",
           "GridRange", "Uniform", "Normal", "LogUniform", "MAX_RUNS", "NUMERIC_FIGURES", "FIGURES", "GRID_KEYS",
           "RANDOM_KEYS"]

#: most runs in one sweep
MAX_RUNS = 100_000_000

#: per-run figures a sweep keeps (name -> unit and meaning)
FIGURES: dict[str, str] = {
    "rms_e_last": "rad, RMS tracking error after learning (last metrics window)",
    "max_e_last": "rad, max |e| after learning",
    "rms_e": "rad, RMS tracking error over the run",
    "max_abs_e": "rad, max |e| over the run",
    "rms_tau": "N m, RMS control torque (control effort) over the run",
    "max_tau": "N m, max |tau| over the run",
    "fsnn_friction_rmse_last": "N m, RMS of (FSNN output - friction) after learning",
    "w_norm_final": "N m, ||W|| at the end",
    "stick_fraction": "1, fraction of logged instants with q' = 0 (wheel stuck)",
    "q_amplitude_last": "rad, half the peak-to-peak of q in the last metrics window (hunting amplitude)",
    "slips_last": "1, slip onsets in the last window (a stick of >= 3 log samples with |q'| <= 1 % of "
                  "the run's largest, then motion)",
    "slip_interval_last": "s, mean time between those slip onsets (NaN below two)",
    "hunting_last": "bool, at least two slip onsets in the last window: a stick-slip cycle (hunting)",
    "sup_r_last": "rad/s, max |r| after learning",
    "eps_realised": "N m, sup of the torque error the r-loop saw after learning: friction - FSNN "
                    "- disturbance + (J - J_hat)(q_d'' + lam e') + (B - B_hat)(q_d' + lam e)",
    "r_bound": "rad/s, the computed (a-priori) ultimate bound on |r|",
    "e_bound": "rad, the computed ultimate bound on |e| (r_bound / lam)",
    "bound_held": "bool, sup_r_last within r_bound (up to rtol)",
    "realised_ratio": "1, sup_r_last / (eps_realised / (K_v + B)): the comparison lemma gives <= 1 "
                      "in continuous time",
    "realised_bound_held": "bool, realised_ratio <= 1 + bounds.realised_rtol",
    "design_meets_spec": "bool, the computed e_bound meets spec.e_max",
    "meets_spec": "bool, not diverged and the simulated errors meet [spec]",
    "diverged": "bool, the run stopped (non-finite or blow-up)",
    "stopped_at_s": "s, time of the stop (NaN when not stopped)",
}
#: the figures a sensitivity analysis can rank (the numeric ones)
NUMERIC_FIGURES = [k for k, v in FIGURES.items() if not v.startswith("bool")]
_Number = Annotated[float | None, Field(description="a finite number")]


class SweepTable(Table):
    """``[sweep]``: the scenario swept, the seed and the size of the sweep."""

    name: Any = Field(None, json_schema_extra={"type": "string"})
    description: str | None = Field(None, description="a string")
    scenario: Any = Field(None, json_schema_extra={"type": "string"})
    seed: int | None = Field(None, ge=0, le=2**63 - 1, description=f"an int in [0, {2**63 - 1}]")
    samples: int | None = Field(None, ge=1, le=MAX_RUNS, description=f"an int in [1, {MAX_RUNS}]")
    chunk_size: int | None = Field(None, ge=1, le=1_000_000, description="an int in [1, 1000000]")


class SpecTable(Table):
    """``[spec]``: the tracking spec a run must meet after learning (rad)."""

    e_max: _Number = None
    rms_e_max: _Number = None


class BoundsTable(Table):
    """``[bounds]``: the computed (a-priori) bound checked per run."""

    eps_bound: Literal["breakaway"] | float | None = Field(
        None, description="a number >= 0 (N m) or 'breakaway'")
    disturbance_bound: _Number = None
    rtol: _Number = None
    w_bound: _Number = None
    realised_rtol: _Number = None


class SummaryTable(Table):
    """``[summary]``: the sensitivity target and the heat maps."""

    target: Annotated[str, OneOf(NUMERIC_FIGURES)] | None = Field(None, description=f"one of {NUMERIC_FIGURES}")
    heatmap: Any = Field(None, json_schema_extra={"type": "array", "items": {"type": "string"},
                                                  "maxItems": 2})
    bins: int | None = Field(None, ge=2, le=100, description="an int in [2, 100]")
    worst: int | None = Field(None, ge=1, le=1000, description="an int in [1, 1000]")


class GridRange(Table):
    """A ``[grid]`` entry given as a table (``values``, or ``start, stop, num[, scale]``)."""

    start: float | None = None
    stop: float | None = None
    num: int | None = Field(None, ge=1, le=100000)
    scale: Literal["linear", "log"] | None = None
    values: list[float] | None = None
    relative: bool | None = None
    also: list[str] | None = None


class Uniform(Table):
    """``dist = "uniform"`` on ``[low, high]``."""

    dist: Literal["uniform"]
    low: float
    high: float
    relative: bool | None = None
    also: list[str] | None = None


class Normal(Table):
    """``dist = "normal"`` with ``mean`` and ``std``."""

    dist: Literal["normal"]
    mean: float
    std: float = Field(ge=0)
    relative: bool | None = None
    also: list[str] | None = None


class LogUniform(Table):
    """``dist = "log_uniform"`` on ``[low, high]``, ``low > 0``."""

    dist: Literal["log_uniform"]
    low: float = Field(gt=0)
    high: float
    relative: bool | None = None
    also: list[str] | None = None


class SweepFile(Table):
    """A sweep spec.  ``[overrides]``, ``[grid]`` and ``[random]`` are keyed by dotted
    scenario keys, checked against the scenario (:func:`sweep_from_dict`)."""

    sweep: SweepTable | None = None
    overrides: OpenTable | None = None
    grid: OpenTable | None = None
    random: OpenTable | None = None
    spec: SpecTable | None = None
    bounds: BoundsTable | None = None
    summary: SummaryTable | None = None


class SweepSchema(SweepFile):
    """:class:`SweepFile` with the entries of ``[grid]`` and ``[random]`` typed (the JSON
    Schema for editors; the loader checks those entries with their own messages)."""

    grid: dict[str, list[float] | GridRange] | None = None  # type: ignore[assignment]
    random: dict[str, Annotated[Uniform | Normal | LogUniform, Field(discriminator="dist")]] | None = None  # type: ignore[assignment]


GRID_KEYS = tuple(GridRange.model_fields)
RANDOM_KEYS = {m.model_fields["dist"].annotation.__args__[0]: tuple(m.model_fields)  # type: ignore[union-attr]
                for m in (Uniform, Normal, LogUniform)}
