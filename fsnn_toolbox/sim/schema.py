"""The scenario file's schema: its tables as pydantic models (keys, types, the text of each
key's message), used by :func:`~fsnn_toolbox.sim.scenario.scenario_from_dict` and exported
as JSON Schema (``fsnn schema scenario``).  Values that need another key, a file or the
physics are checked where the scenario is built.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, field_validator

from .._config import OneOf, OpenTable, Table
from .controllers import CONTROLLER_KINDS

__all__ = ["ScenarioFile", "PlantTable", "ControllerTable", "LawTable", "TimeTable", "InitialTable",
           "MetricsTable", "TIME_MODES", "WINDOW_KEYS"]

TIME_MODES = ("continuous", "sampled", "rk4")
WINDOW_KEYS = ("first_window", "last_window")


Num = Annotated[float | None, Field(description="a number")]
Names = Annotated[list[str] | None, Field(description="a list of names")]
Text = Annotated[str | None, Field(description="a string")]
Flag = Annotated[bool | None, Field(description="true or false")]
Numbers = Annotated[float | list[float] | None, Field(description="a number or a list of numbers")]


def _listed(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _floats(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else (v,)


class PlantTable(Table):
    """``[plant]``: the axis (SI units, rotational unless the model file says otherwise)."""

    inertia: Num = None
    damping: Num = None
    normal_force: Num = None
    torque_limit: Num = None
    model: str | None = Field(None, description="a path string")


class ControllerTable(Table):
    """``[controller]``: the controller and its FSNN (see :class:`Controller`)."""

    kind: Annotated[str, OneOf(CONTROLLER_KINDS)] | None = Field(
        None, description=f"one of {list(CONTROLLER_KINDS)}")
    kv: Num = None
    lam: Num = None
    inertia_estimate: Num = None
    damping_estimate: Num = None
    kp: Num = None
    kd: Num = None
    inputs: Names = None
    n_harmonics: int | list[int] | None = Field(None, description="an int or a list of ints")
    form: Text = None
    domains: list[Annotated[list[float], Field(min_length=2, max_length=2)]] | None = Field(
        None, description="a list of [lo, hi] pairs")
    base_frequency: Numbers = None
    jump: Names = None
    jump_kind: Text = None
    stribeck_velocity: Numbers = None
    theta0: Numbers = None
    gain: Num = None
    initial_model: Text = None
    initial_weights: list[float] | None = Field(None, description="a list of numbers")
    frozen: Flag = None
    ki: Num = None
    integral_limit: Num = None
    conditional_integration: Flag = None

    @field_validator("inputs", "jump", "initial_weights", "n_harmonics")
    @classmethod
    def _tuple(cls, v: Any) -> Any:
        return _listed(v)

    @field_validator("base_frequency", "stribeck_velocity", "theta0")
    @classmethod
    def _tuple_of_floats(cls, v: Any) -> Any:
        return _floats(v)

    @field_validator("domains")
    @classmethod
    def _pairs(cls, v: Any) -> Any:
        return tuple((a, b) for a, b in v)


class LawTable(Table):
    """``[law]``: the weight law (see :class:`WeightLaw`)."""

    adaptation_gain: Num = None
    learning_rate_fraction: Num = None
    learning_period: Num = None
    learning_map: Any = None
    sigma: Num = None
    kappa: Num = None
    w_max: Num = None
    dead_zone: Num = None
    regressor_gains: Annotated[list[float], Field(min_length=3, max_length=3)] | None = Field(
        None, description="a list of 3 numbers")

    @field_validator("regressor_gains")
    @classmethod
    def _tuple(cls, v: Any) -> Any:
        return _listed(v)


class TimeTable(Table):
    """``[time]``: the time grid (see :class:`TimeBase`)."""

    duration: Num = None
    step: Num = None
    mode: Annotated[str, OneOf(TIME_MODES)] | None = Field(None, description=f"one of {list(TIME_MODES)}")
    sample_period: Num = None
    log_interval: Num = None
    substeps: int | None = Field(None, description="an int")


class InitialTable(Table):
    """``[initial]``: the initial state."""

    q: Num = None
    q_dot: Num = None
    z: Num = None


class MetricsTable(Table):
    """``[metrics]``: the RMS windows and the weights-convergence criterion."""

    first_window: Num = None
    last_window: Num = None
    reference_period: Num = None
    weights_tol: Num = None
    error_tol: Num = None
    min_periods: Num = None


class ScenarioFile(Table):
    """A scenario file."""

    name: Any = Field(None, json_schema_extra={"type": "string"})
    description: Text = None
    plant: PlantTable
    friction: OpenTable | None = None
    reference: OpenTable | None = None
    disturbance: OpenTable | None = None
    controller: ControllerTable | None = None
    law: LawTable | None = None
    time: TimeTable | None = None
    initial: InitialTable | None = None
    metrics: MetricsTable | None = None
    replay: OpenTable | None = None
