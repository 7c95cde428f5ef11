"""The loop description the design functions take: plant, gains, weight law and the bounds
on the torque error, validated once.

Every design function (:func:`~fsnn_toolbox.design.ultimate_bounds`,
:func:`~fsnn_toolbox.design.kv_min`, :func:`~fsnn_toolbox.design.error_loop`,
:func:`~fsnn_toolbox.design.sampled_adaptation_bound`,
:func:`~fsnn_toolbox.design.lyapunov_certificate`,
:func:`~fsnn_toolbox.design.check_gains`, :func:`~fsnn_toolbox.design.design_gains`)
accepts a :class:`LoopDescription`; their keyword arguments build one (so the keyword
signatures keep working).  A description is checked when it is built and never again:
the functions it is handed to only ask whether a value they need is there
(:meth:`LoopDescription.need`).  :func:`checked` is the one number validator of the
design stage.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .._repr import short_repr
from ..errors import ConfigError, param_error
from ..sim.laws import LawKind, law_kind

__all__ = ["LoopDescription", "checked", "as_loop", "in_analysable_range", "ANALYSABLE_RANGE",
           "MAX_POLE_RATIO"]

#: nonzero magnitudes the analysis takes (SI units): products and squares of more extreme
#: values underflow or overflow in the bounds, the poles and the certificate
ANALYSABLE_RANGE = (1e-9, 1e9)
#: the error loop's poles ``(K_v + B) / J`` and ``lambda`` at most this ratio apart (the
#: step response, the numerical L1 norms and the certificate need them within a few decades)
MAX_POLE_RATIO = 1e9

#: field -> strictly positive (True) or non-negative (False)
_RULES: dict[str, bool] = {
    "inertia": True, "damping": False, "kv": True, "lam": True, "sigma": True, "kappa": True,
    "w_bound": False, "w_max": True, "dead_zone": True, "eps_bound": False,
    "disturbance_bound": False, "adaptation_gain": True, "sample_time": True,
    "phi_norm_sq": True,
}
_AXES = ("rotational", "translational", None)


def in_analysable_range(name: str, value: float | None, label: str | None = None) -> None:
    """Refuse a nonzero finite value outside :data:`ANALYSABLE_RANGE` (a unit slip).

    Parameters
    ----------
    name : str
        The parameter's name.
    value : float or None
        Its value (None and 0 pass).
    label : str, optional
        The name in the message (default ``name``; the CLI gives its option).

    Raises
    ------
    ConfigError
        ``"--kv = 1e+12 is outside [1e-09, 1e+09] (SI units); a value this extreme is a unit slip"``.
    """
    lo, hi = ANALYSABLE_RANGE
    if value is not None and value != 0 and not lo <= value <= hi:
        raise ConfigError(f"{label or name} = {value!r} is outside [{lo:g}, {hi:g}] "
                          "(SI units); a value this extreme is a unit slip")


def checked(owner: str, name: str, value: Any, *, strict: bool = True,
            allow_none: bool = False) -> Any:
    """A finite float ``> 0`` (``strict``) or ``>= 0``, or the one-line error naming it.

    Parameters
    ----------
    owner : str
        The function or class named in the message.
    name : str
        The parameter's name.
    value : object
        What was given.
    strict : bool
        ``> 0`` rather than ``>= 0``.
    allow_none : bool
        Pass ``None`` through (an optional parameter not given).

    Returns
    -------
    float or None

    Raises
    ------
    ParameterError
        ``"The 'kv' parameter of check_gains must be a finite float > 0. Got 0 instead."``

    Examples
    --------
    >>> checked("f", "kv", "2")
    2.0
    """
    if value is None:
        if allow_none:
            return None
        raise param_error(owner, name, "a float " + ("> 0" if strict else ">= 0"), value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise param_error(owner, name, "a float", value) from None
    if not math.isfinite(v) or (v <= 0 if strict else v < 0):
        raise param_error(owner, name, "a finite float " + ("> 0" if strict else ">= 0"), value)
    return v


@short_repr("law", "inertia", "kv", "lam", "eps_bound")
@dataclass(frozen=True)
class LoopDescription:
    """A PD + FSNN loop as the design stage sees it, validated when built.

    Every number is optional (``None``: not given) except where a default is shown; a
    design function raises the usual one-line :class:`~fsnn_toolbox.errors.ParameterError`
    when a value it needs is missing.

    Parameters
    ----------
    inertia : float, optional
        Plant ``J`` in kg m^2 (kg translational), > 0.
    damping : float
        Plant ``B`` (a lower bound of it), N m s/rad, >= 0; default 0.
    axis : {"rotational", "translational", None}
        The units of every number (None: unknown); default rotational.
    kv : float, optional
        ``K_v`` in N m s/rad, > 0.
    lam : float, optional
        ``lambda`` in 1/s, > 0 (``K_p = K_v lam``).
    law : str
        Weight law, one of :data:`~fsnn_toolbox.sim.laws.LAW_NAMES`; default gradient.
    sigma, kappa, w_bound, w_max, dead_zone : float, optional
        The law's parameters (sigma-mod gain 1/s, e-mod gain s/rad, ``W_B`` N m >= 0,
        projection radius ``M`` N m, dead-zone width rad/s); each checked when given,
        whichever law is chosen.
    eps_bound : float, optional
        ``eps_N``, bound on the reconstruction error, N m, >= 0.
    disturbance_bound : float
        ``b_d`` in N m, >= 0; default 0.
    adaptation_gain : float, optional
        ``F`` in N m, > 0.
    sample_time : float, optional
        Controller period ``T`` in s, > 0 (None: continuous time).
    phi_norm_sq : float, optional
        ``sup ||phi||^2`` of the network's basis, > 0.
    owner : str
        The function named in the messages of a bad value (not part of the description).
    """

    inertia: float | None = None
    damping: float = 0.0
    axis: str | None = "rotational"
    kv: float | None = None
    lam: float | None = None
    law: str = "gradient"
    sigma: float | None = None
    kappa: float | None = None
    w_bound: float | None = None
    w_max: float | None = None
    dead_zone: float | None = None
    eps_bound: float | None = None
    disturbance_bound: float = 0.0
    adaptation_gain: float | None = None
    sample_time: float | None = None
    phi_norm_sq: float | None = None
    owner: str = field(default="LoopDescription", repr=False, compare=False)

    def __post_init__(self) -> None:
        law_kind(self.law, self.owner)
        if self.axis not in _AXES:
            raise param_error(self.owner, "axis", f"one of {_AXES}", self.axis)
        for name, strict in _RULES.items():
            v = checked(self.owner, name, getattr(self, name), strict=strict, allow_none=True)
            object.__setattr__(self, name, v)

    @property
    def kind(self) -> LawKind:
        """The weight law's :class:`~fsnn_toolbox.sim.laws.LawKind`."""
        return law_kind(self.law)

    def check_analysable(self, label: Callable[[str], str] | None = None, *,
                         weight_bound_from_model: bool = False) -> None:
        """The rules the analysis needs beyond each value's own validity: every given value
        within :data:`ANALYSABLE_RANGE`, the error loop's poles ``(K_v + B) / J`` and
        ``lambda`` at most :data:`MAX_POLE_RATIO` apart, a sigma or kappa law with its
        ``sigma`` / ``kappa`` and a weight bound ``W_B``, the projection with its radius.

        Parameters
        ----------
        label : callable, optional
            Field name -> the name in messages (the CLI passes its options).
        weight_bound_from_model : bool
            ``W_B`` will come from a model (not required here).

        Raises
        ------
        ConfigError
            Naming the value or the rule.
        """
        name = label or (lambda n: n)
        for f in _RULES:
            in_analysable_range(f, getattr(self, f), name(f))
        J, kv, lam = self.inertia, self.kv, self.lam
        if J is not None and kv is not None and lam is not None:
            p1 = (kv + self.damping) / J
            ratio = max(p1, lam) / min(p1, lam)
            if ratio > MAX_POLE_RATIO:
                raise ConfigError(
                    f"the error loop's poles (K_v + B)/J = {p1:.3g} 1/s and lambda = {lam:.3g} 1/s "
                    f"are {ratio:.3g} times apart (more than {MAX_POLE_RATIO:g}): too stiff to "
                    f"analyse; check the units of {name('inertia')}, {name('kv')} and {name('lam')}")
        attr = self.kind.parameter
        if attr in ("sigma", "kappa"):   # the laws whose bound needs W_B
            if not (getattr(self, attr) or 0.0) > 0:
                raise ConfigError(f"{name('law')} {self.law} needs {name(attr)} > 0")
            if self.w_bound is None and not weight_bound_from_model:
                raise ConfigError(f"{name('law')} {self.law} needs {name('w_bound')} (the bound W_B "
                                  f"on the ideal weights' norm) or {name('model')}")
        if attr == "w_max" and not (self.w_max or 0.0) > 0:
            raise ConfigError(f"{name('law')} {self.law} needs {name('w_max')} > 0 (the projection "
                              "radius M)")

    @property
    def effective_gain(self) -> float:
        """``a = K_v + B`` in N m s/rad."""
        return self.need("kv") + self.damping

    @property
    def torque_error_bound(self) -> float:
        """``b = eps_N + b_d`` in N m."""
        return self.need("eps_bound") + self.disturbance_bound

    def need(self, name: str, owner: str | None = None) -> float:
        """The value of ``name``, or the one-line error saying it is missing.

        Parameters
        ----------
        name : str
            A numeric field.
        owner : str, optional
            The function named in the message (default: the description's owner).

        Returns
        -------
        float
        """
        v = getattr(self, name)
        if v is None:
            raise param_error(owner or self.owner, name,
                              "a float " + ("> 0" if _RULES[name] else ">= 0"), None)
        return float(v)

    def law_parameters(self) -> dict[str, float]:
        """The law parameters as the :class:`~fsnn_toolbox.sim.laws.LawKind` formulas take
        them (``sigma``, ``kappa``, ``w_bound``; 0 when not given)."""
        return {"sigma": self.sigma or 0.0, "kappa": self.kappa or 0.0,
                "w_bound": self.w_bound or 0.0}

    def replace(self, **changes: Any) -> LoopDescription:
        """A copy with ``changes`` applied; only the changed values are checked.

        Parameters
        ----------
        **changes
            New field values (``owner`` included).

        Returns
        -------
        LoopDescription
        """
        new = copy.copy(self)
        unknown = sorted(set(changes) - set(self.__dataclass_fields__))
        if unknown:
            raise TypeError(f"LoopDescription.replace() got unexpected keyword argument(s) {unknown}")
        owner = changes.pop("owner", self.owner)
        object.__setattr__(new, "owner", owner)
        for name, v in changes.items():
            if name == "law":
                law_kind(v, owner)
            elif name == "axis":
                if v not in _AXES:
                    raise param_error(owner, "axis", f"one of {_AXES}", v)
            else:
                v = checked(owner, name, v, strict=_RULES[name], allow_none=True)
            object.__setattr__(new, name, v)
        return new

    @classmethod
    def from_scenario(cls, scenario: Any, **extra: Any) -> LoopDescription:
        """The loop of a :class:`~fsnn_toolbox.sim.Scenario`: its plant's ``J``, ``B``, its
        controller's ``K_v``, ``lambda``, its weight law (name and parameters) and its sample
        period when sampled.

        Parameters
        ----------
        scenario : Scenario
        **extra
            Values the scenario does not hold (``eps_bound``, ``disturbance_bound``,
            ``w_bound``, ``adaptation_gain``, ``phi_norm_sq``, ``axis``, ``owner``) or
            overrides.

        Returns
        -------
        LoopDescription
        """
        pl, c, law, tb = scenario.plant, scenario.controller, scenario.law, scenario.time
        values: dict[str, Any] = {
            "inertia": pl.inertia, "damping": pl.damping, "kv": c.kv, "lam": c.lam,
            "law": law.bound_law, "sigma": law.sigma or None, "kappa": law.kappa or None,
            "w_max": law.w_max or None, "dead_zone": law.dead_zone or None,
            "sample_time": tb.sample_period if tb.mode == "sampled" else None,
        }
        values.update(extra)
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (``owner`` left out)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "owner"}


def as_loop(owner: str, loop: LoopDescription | None, **values: object) -> LoopDescription:
    """``loop`` itself, or the :class:`LoopDescription` the keyword arguments describe.

    Parameters
    ----------
    owner : str
        The function named in the messages.
    loop : LoopDescription or None
        A description built (and validated) before.
    **values
        Keyword arguments of a design function (None: not given).

    Returns
    -------
    LoopDescription

    Raises
    ------
    TypeError
        When both a description and keyword values are given.
    """
    given = {k: v for k, v in values.items() if v is not None}
    if loop is not None:
        if not isinstance(loop, LoopDescription):
            raise param_error(owner, "loop", "a LoopDescription", loop)
        if given:
            raise TypeError(f"{owner}() got a LoopDescription and keyword argument(s) {sorted(given)}")
        return loop
    return LoopDescription(owner=owner, **given)  # type: ignore[arg-type]
