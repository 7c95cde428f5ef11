"""Friction models: registered kinds, one module per model.

``Coulomb``, ``Viscous``, ``Stribeck`` (+ Coulomb + viscous), ``Karnopp``, ``LuGre``
(with the Canudas de Wit 1995 preset), and the smooth ``TanhCoulomb`` /
``TanhStribeck``.  Each is vectorised (``model(v)``), validates its parameters,
serialises with ``to_dict`` and fits to data with ``fit(v, f)``; its module also holds its
compiled physics and the facts the simulator asks about it (see
:mod:`fsnn_toolbox.sim.friction.base`).  A new model is one module and one
:func:`register_friction` call (the list below); the kernels' integer dispatch is
generated from this registry (:mod:`fsnn_toolbox.sim.friction.dispatch`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import ConfigError
from .base import KIND_CODES, FrictionFit, FrictionModel
from .coulomb import Coulomb
from .karnopp import Karnopp
from .lugre import LUGRE_1995, LuGre
from .smooth import TanhCoulomb, TanhStribeck
from .stribeck import Stribeck
from .viscous import Viscous

__all__ = [
    "FrictionModel", "FrictionFit", "Coulomb", "Viscous", "Stribeck", "Karnopp", "LuGre",
    "LUGRE_1995", "TanhCoulomb", "TanhStribeck", "FRICTION_MODELS", "friction_from_dict",
    "KIND_CODES", "register_friction", "registered_kinds", "kind_of", "baseline_models",
    "fit_baseline", "baseline_scale", "RESERVED_CODES",
]

#: model name (as in scenario files and ``to_dict``) -> class
FRICTION_MODELS: dict[str, type[FrictionModel]] = {}
#: codes the registry does not give: 0 no friction, 8 a fitted-model plant
#: (:data:`fsnn_toolbox.sim._kernels.FK_MODEL`)
RESERVED_CODES = (0, 8)


def register_friction(cls: type[FrictionModel]) -> type[FrictionModel]:
    """Register a friction kind (usable as a class decorator): its name becomes a scenario
    ``[friction] model`` and it gets the next free kernel code.

    Must run before the simulator's kernel is first imported (the dispatch is generated
    then; see :mod:`fsnn_toolbox.sim.friction.dispatch`).

    Parameters
    ----------
    cls : type
        A :class:`FrictionModel` subclass with ``name``, ``kernel_curve`` and
        ``kernel_step``.

    Returns
    -------
    type
        ``cls``.

    Raises
    ------
    TypeError
        Not a complete kind, or its name is taken.
    RuntimeError
        The kernel's dispatch was already generated.
    """
    from . import dispatch

    if not (isinstance(cls, type) and issubclass(cls, FrictionModel)) or not cls.name:
        raise TypeError(f"register_friction needs a named FrictionModel subclass, got {cls!r}")
    if cls.kernel_curve is None or cls.kernel_step is None:
        raise TypeError(f"friction kind {cls.__name__} needs kernel_curve and kernel_step")
    if cls.name in FRICTION_MODELS or cls.name == "none":
        if FRICTION_MODELS.get(cls.name) is cls:
            return cls
        raise TypeError(f"friction kind name {cls.name!r} is taken")
    if dispatch.loaded():
        raise RuntimeError(f"register_friction({cls.__name__}): the simulator's kernel is already "
                           "compiled for the registered kinds; register before importing it")
    code = 1
    taken = set(KIND_CODES.values()) | set(RESERVED_CODES)
    while code in taken:
        code += 1
    cls.code = code
    FRICTION_MODELS[cls.name] = cls
    KIND_CODES[cls.name] = code
    return cls


for _cls in (Coulomb, Viscous, Stribeck, Karnopp, LuGre, TanhCoulomb, TanhStribeck):
    register_friction(_cls)


def registered_kinds() -> list[type[FrictionModel]]:
    """The registered friction classes, in registration order."""
    return list(FRICTION_MODELS.values())


def kind_of(code: int) -> type[FrictionModel] | None:
    """The class of a kernel code (None for 0, no friction, or an unknown code)."""
    for cls in FRICTION_MODELS.values():
        if cls.code == code:
            return cls
    return None


def baseline_models() -> tuple[str, ...]:
    """Names of the kinds fitted as a report's parametric baselines (those with a
    :meth:`~FrictionModel.baseline_start`)."""
    return tuple(n for n, c in FRICTION_MODELS.items() if c.baseline_start(1.0, 1.0) is not None)


def baseline_scale(v: Any, f: Any) -> tuple[float, float]:
    """The scales the baselines start from: the median ``|f|`` where ``|v| > 5 %`` of its
    largest value (all samples when none; at least 1e-6), and the largest ``|v|`` (1 if 0).

    Parameters
    ----------
    v, f : array_like
        Velocities (rad/s) and friction torques (N m).

    Returns
    -------
    (float, float)
        ``fc0`` (N m) and ``vmax`` (rad/s).
    """
    vv = np.asarray(v, dtype=float)
    ff = np.asarray(f, dtype=float)
    moving = np.abs(vv) > 0.05 * float(np.max(np.abs(vv)) or 1.0)
    fc0 = float(np.median(np.abs(ff[moving]))) if np.any(moving) else float(np.median(np.abs(ff)))
    return max(fc0, 1e-6), float(np.max(np.abs(vv))) or 1.0


def fit_baseline(name: str, v: Any, f: Any, *, scale: tuple[float, float] | None = None) -> FrictionModel:
    """Fit the kind ``name`` to measured ``(v, f)`` from its :meth:`~FrictionModel.baseline_start`.

    Parameters
    ----------
    name : str
        A name of :func:`baseline_models`.
    v, f : array_like
        Velocities (rad/s) and friction torques (N m).
    scale : (float, float), optional
        ``(fc0, vmax)`` to start from (default :func:`baseline_scale` of ``v, f``).

    Returns
    -------
    FrictionModel
        Fitted (``fit_`` holds the outcome).

    Raises
    ------
    ConfigError
        ``name`` is not a baseline kind.
    """
    cls = FRICTION_MODELS.get(name)
    if cls is None or cls.baseline_start(1.0, 1.0) is None:
        raise ConfigError(f"baseline must be one of {list(baseline_models())}, got {name!r}")
    fc0, vmax = baseline_scale(v, f) if scale is None else scale
    start = cls.baseline_start(fc0, vmax)
    assert start is not None
    return cls(**start).fit(v, f)


def friction_from_dict(d: dict[str, Any], where: str = "friction") -> FrictionModel | None:
    """Build a friction model from ``{"model": name, <params>}`` (``model = "none"`` -> None).

    ``{"model": "lugre", "preset": "canudas_de_wit_1995"}`` gives the 1995 parameter set.

    Parameters
    ----------
    d : dict
        The friction table of a scenario.
    where : str
        Its name in messages.

    Returns
    -------
    FrictionModel or None

    Raises
    ------
    ConfigError
        Naming the key (prefixed by ``where``) and the allowed values.
    """
    d = dict(d)
    name = d.pop("model", None)
    if name == "none":
        if d:
            raise ConfigError(f"{where}: model 'none' takes no parameters, got {sorted(d)}")
        return None
    if name not in FRICTION_MODELS:
        raise ConfigError(
            f"{where}.model must be one of {['none', *FRICTION_MODELS]}, got {name!r}"
        )
    cls = FRICTION_MODELS[name]
    preset = d.pop("preset", None)
    if preset is not None:
        if preset not in cls.presets:
            owners = [f"{n}: {k}" for n, c in FRICTION_MODELS.items() for k in c.presets]
            raise ConfigError(f"{where}.preset must be one of {owners}, got {preset!r}")
        base = dict(cls.presets[preset])
        base.update(d)
        d = base
    unknown = set(d) - set(cls.param_names)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {sorted(unknown)} for model {name!r}; allowed: "
            f"{['model', *cls.param_names] + (['preset'] if cls.presets else [])}"
        )
    try:
        return cls(**d)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from None
