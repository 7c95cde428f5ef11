"""The study recipe's schema: its tables as pydantic models (keys, types, ranges, the text
of each key's message), used by :func:`~fsnn_toolbox.report.recipe.recipe_from_dict` and
exported as JSON Schema (``fsnn schema recipe``).  What needs another key or a file (the
jump inputs among the fit inputs, a scenario that exists) is checked by the recipe loader.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, WithJsonSchema

from .._config import OneOf, Table
from .._lawtable import LAW_NAMES as LAWS

__all__ = ["RecipeFile", "ReportTable", "DataTable", "FitTable", "ChecksTable", "RunTable",
           "ClosedLoopTable", "VerdictTable", "RobustnessTable", "HuntingTable", "MachineTable",
           "BASELINE_MODELS"]

#: parametric friction models a recipe may ask to fit beside the FSNN
BASELINE_MODELS = ("coulomb", "viscous", "stribeck", "tanh", "tanh_stribeck")
FORMS = ("product", "tensor")
METHODS = ("lstsq", "delta")
JUMP_KINDS = ("sign", "stribeck")


def _choices(names: tuple[str, ...]) -> str:
    return "one of " + ", ".join(repr(c) for c in names)


Str = Annotated[str | None, Field(pattern=r"\S", description="a non-empty string")]
Pos = Annotated[float | None, Field(gt=0, allow_inf_nan=False, description="a finite number > 0")]
NonNeg = Annotated[float | None, Field(ge=0, allow_inf_nan=False, description="a finite number >= 0")]
ColumnNames = Annotated[list[Annotated[str, Field(min_length=1)]] | None,
                        Field(description="a list of column names")]
Choice = Annotated[str | None, Field(description="one of the names listed")]


class ReportTable(Table):
    """``[report]``: the name of the output files, the title, the seed."""

    name: Str = None
    title: Str = None
    description: str | None = Field(None, description="a string")
    seed: int | None = Field(None, ge=0, le=2**32 - 1, description=f"an integer in [0, {2**32 - 1}]")


class DataTable(Table):
    """``[data]``: the log (or the scenario simulated instead of one)."""

    path: Str = None
    scenario: Str = None
    duration: Pos = None
    time: Str = None
    position: Str = None
    cutoff: Pos = None
    edge: int | None = Field(None, ge=0, le=10**9, description=f"an integer in [0, {10**9}]")
    decimate: int | None = Field(None, ge=1, le=100000, description="an integer in [1, 100000]")
    units: dict[str, str] | None = Field(None, description='a table of column = "unit" strings')
    velocity: Str = None
    truth: Str = None


class FitTable(Table):
    """``[fit]``: the FSNN fit (:func:`fsnn_toolbox.model.workflow.fit_log`)."""

    target: Annotated[str, Field(pattern=r"\S", description="a non-empty string")]
    inputs: Annotated[list[Annotated[str, Field(min_length=1)]], Field(
        min_length=1, description="a list of column names (at least 1)")]
    linear: ColumnNames = None
    n_harmonics: Annotated[Any, WithJsonSchema({"anyOf": [
        {"type": "integer", "minimum": 1, "maximum": 50},
        {"type": "array", "items": {"type": "integer", "minimum": 1, "maximum": 50}}]})] = None
    form: Annotated[str, OneOf(FORMS)] | None = Field(None, description=_choices(FORMS))
    method: Annotated[str, OneOf(METHODS)] | None = Field(None, description=_choices(METHODS))
    jump: ColumnNames = None
    jump_kind: Annotated[str, OneOf(JUMP_KINDS)] | None = Field(None, description=_choices(JUMP_KINDS))
    ridge: NonNeg = None
    valid_fraction: float | None = Field(None, ge=0, le=0.9, allow_inf_nan=False,
                                         description="a finite number >= 0 and <= 0.9")
    exclude_below: Pos = None
    exclude_transitions: Pos = None
    stick_velocity: Pos = None
    stick_band: Annotated[str, OneOf(("events",))] | None = Field(
        None, description="'events': the two-stage fit, the static band from the breakaway events")
    min_stuck: Pos = None
    curve_input: str | None = Field(None, description="with stick_band: the measured velocity column "
                                    "stage 2 fits the friction curve on")
    learning_rate_fraction: float | None = Field(None, gt=0, le=1, allow_inf_nan=False,
                                                 description="a finite number > 0 and <= 1")
    delta_epochs: int | None = Field(None, ge=1, le=10000, description="an integer in [1, 10000]")
    baselines: ColumnNames = None
    shape: Annotated[str | dict[str, Any] | None, Field(
        description='a shape string ("physical", "dissipative,monotone-from=0.02") or a table of '
                    'ShapeSpec keys')] = None
    smoothness: NonNeg = None
    select: Annotated[dict[str, str] | None, Field(
        description='a table of name = "values" (harmonics = "3..12", ridge = "0,0.1,1")')] = None
    validation_logs: Annotated[list[Annotated[str, Field(min_length=1)]] | None, Field(
        description="a list of other logs (paths relative to the recipe) to score the fit on")] = None


class ChecksTable(Table):
    """``[checks]``: :func:`fsnn_toolbox.design.check_gains` (SI units).  ``inertia``,
    ``damping``, ``kv`` and ``lam`` default to the values of the scenario checked."""

    inertia: Pos = None
    kv: Pos = None
    lam: Pos = None
    eps_bound: Literal["fit"] | Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = Field(
        None, description='a number >= 0 (N m) or "fit"')
    damping: NonNeg = None
    disturbance_bound: NonNeg = None
    e_max: Pos = None
    law: Annotated[str, OneOf(LAWS)] | None = Field(None, description=_choices(LAWS))
    sigma: Pos = None
    kappa: Pos = None
    w_bound: Pos = None
    w_max: Pos = None
    dead_zone: Pos = None
    adaptation_gain: Pos = None
    sample_time: Pos = None
    phi_norm_sq: Pos = None
    torque_limit: Pos = None
    reference_velocity_max: NonNeg = None
    reference_accel_max: NonNeg = None
    friction_max: NonNeg = None
    initial_filtered_error: NonNeg = None
    static_friction: NonNeg = None
    certificate: bool | None = Field(None, description="true or false")
    scenario: Str = None


class RunTable(Table):
    """One ``[[closed_loop.run]]``."""

    scenario: Annotated[str, Field(pattern=r"\S", description="a non-empty string")]
    label: Str = None
    overrides: dict[str, Any] | None = Field(None, description="a table of dotted keys")


class ClosedLoopTable(Table):
    """``[closed_loop]``: the runs and the moments of the FSNN plots."""

    duration: Pos = None
    moments: Annotated[list[Annotated[float, Field(ge=0, allow_inf_nan=False)]], Field(min_length=1)] | None = Field(
        None, description="a non-empty list of times >= 0 (s)")
    window: Pos = None
    run: list[RunTable] | None = Field(None, description="an array of tables [[closed_loop.run]]")


class VerdictTable(Table):
    """``[verdict]``: the limits of the verdict's checks."""

    fit_min_percent: float | None = Field(None, ge=0, le=100, allow_inf_nan=False,
                                          description="a finite number >= 0 and <= 100")
    whiteness_max_fraction: float | None = Field(None, ge=0, le=1, allow_inf_nan=False,
                                                 description="a finite number >= 0 and <= 1")
    whiteness_lags: int | None = Field(None, ge=1, le=10000, description="an integer in [1, 10000]")
    inertia_tolerance: Pos = None
    improvement_factor: Pos = None
    whiteness_decimation: int | None = Field(None, ge=1, le=10000,
                                             description="an integer in [1, 10000]")
    stick_band_tolerance: Pos = None
    low_speed_velocity: Pos = None
    low_speed_max: Pos = None
    simulation_fit_min: float | None = Field(None, le=100, allow_inf_nan=False,
                                             description="a finite number <= 100")
    replay: Str = None


class RobustnessTable(Table):
    """``[robustness]``: a finished sweep whose summary becomes a section."""

    sweep: Annotated[str, Field(pattern=r"\S", description="a non-empty string")]


class HuntingTable(Table):
    """``[hunting]``: a loop with integral action, the fitted model of its band, and what the
    verdict expects of the simulated loop (``expect``, ``max_amplitude``; none: a section only)."""

    scenario: Annotated[str, Field(pattern=r"\S", description="a non-empty string")]
    model: Str = None
    expect: Literal["hunting", "no_hunting"] | None = Field(
        None, description='"hunting" or "no_hunting": the verdict checks the simulated loop does so')
    max_amplitude: Pos = None


_TomlFiles = Annotated[list[Annotated[str, Field(pattern=r"\.toml$")]] | None, Field(
    description="a list of scenario files (.toml), relative to the recipe")]


class MachineTable(Table):
    """``[machine]``: the replay of the logged loop and the compensation study."""

    replay: _TomlFiles = None
    twin: _TomlFiles = None
    labels_replay: list[str] | None = Field(None, description="a list of strings")
    labels_twin: list[str] | None = Field(None, description="a list of strings")


class RecipeFile(Table):
    """A study recipe."""

    report: ReportTable
    data: DataTable
    fit: FitTable
    checks: ChecksTable | None = None
    closed_loop: ClosedLoopTable | None = None
    verdict: VerdictTable | None = None
    robustness: RobustnessTable | None = None
    hunting: HuntingTable | None = None
    machine: MachineTable | None = None
