"""Base class of the friction models: validated parameters, vectorised curve, fit, JSON.

Every model is a value object: its parameters are validated when it is built, it maps
velocities to friction torques with ``model(v)`` (vectorised, ``sign(0) = 0``), it
serialises with :meth:`FrictionModel.to_dict`, and it can be fitted to measured
``(v, F)`` pairs with :meth:`FrictionModel.fit` (``scipy.optimize.least_squares``):
these parametric fits are the baselines that reports compare the FSNN against.

A friction model is a *registered kind* (like the weight laws of :mod:`fsnn_toolbox.sim.laws`):
its module owns, beside the class, the compiled functions of its physics and the facts the
rest of the toolbox asks about it, so a new model is that module and one registry line
(:func:`fsnn_toolbox.sim.friction.register_friction`):

* ``kernel_curve(fp, v, z)`` -- the friction torque as a function of the velocity (and of
  the internal state ``z``), ``sign(0) = 0``;
* ``kernel_actual(fp, v, z, a)`` (optional) -- the friction acting under the net applied
  torque ``a`` (a static band balances ``a`` at rest); default: the curve;
* ``kernel_step(fp, J, c, a, dt, nsub, x, tmp)`` -- advance ``x = [q, v, z]`` of
  ``J v' = a - c v - F`` over ``dt`` in place (built from
  :mod:`fsnn_toolbox.sim.friction.stepping`);
* ``kernel_state_rate(fp, v, z)`` (kinds with ``n_states = 1``) -- ``z'``;
* facts: :attr:`smooth`, :attr:`explicit_slip`, :meth:`max_slope`, :attr:`slope_formula`,
  :meth:`auto_substeps`, :meth:`baseline_start`, :attr:`presets`, :attr:`batch_major`.

Each model packs its parameters with :meth:`FrictionModel.kernel_params` into the named
slots ``FP_*`` of :mod:`fsnn_toolbox.sim.friction.stepping`; the kernels call the kinds'
functions through the integer dispatch generated from the registry
(:mod:`fsnn_toolbox.sim.friction.dispatch`), one compiled loop for every kind.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ...errors import ParameterError, param_error
from .stepping import KERNEL_PARAM_SIZE

__all__ = ["FrictionModel", "FrictionFit", "KERNEL_PARAM_SIZE", "KIND_CODES"]

#: model name -> kernel code (``none`` is 0; the registry adds every registered kind)
KIND_CODES: dict[str, int] = {"none": 0}


@dataclass(frozen=True)
class FrictionFit:
    """Outcome of :meth:`FrictionModel.fit`.

    Attributes
    ----------
    params : dict
        Fitted parameters (SI units).
    rmse : float
        Root-mean-square residual, N m.
    n_samples : int
        Samples used.
    success : bool
        ``least_squares`` converged.
    message : str
        ``least_squares``'s message.
    """

    params: dict[str, float]
    rmse: float
    n_samples: int
    success: bool
    message: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return dict(self.__dict__)


class FrictionModel:
    """Base class: a friction torque ``F(v)`` in N m of a velocity ``v`` in rad/s.

    Subclasses set :attr:`name`, :attr:`param_names`, :attr:`fit_names` (the
    parameters :meth:`fit` adjusts), :attr:`_limits` and implement :meth:`_curve` and
    :meth:`kernel_params`.

    Parameters
    ----------
    **params : float
        The model's parameters (:attr:`param_names`), SI units; all are required.
    """

    name: ClassVar[str] = ""
    param_names: ClassVar[tuple[str, ...]] = ()
    fit_names: ClassVar[tuple[str, ...]] = ()
    #: name -> (lower, upper, "text for errors"), closed lower bound unless text says otherwise
    _limits: ClassVar[dict[str, tuple[float, float, str]]] = {}
    #: True when F(v) is continuous (no jump at v = 0): the ``rk4`` mode takes it
    smooth: ClassVar[bool] = False
    #: kernel code, set by :func:`~fsnn_toolbox.sim.friction.register_friction`
    code: ClassVar[int] = -1
    #: the compiled functions of the kind (see the module docstring)
    kernel_curve: ClassVar[Any] = None
    kernel_actual: ClassVar[Any] = None
    kernel_step: ClassVar[Any] = None
    kernel_state_rate: ClassVar[Any] = None
    #: internal friction states integrated by the plant (LuGre's bristle deflection ``z``)
    n_states: ClassVar[int] = 0
    #: the plant step integrates the slip by explicit RK4 sub-steps (their count follows
    #: :meth:`max_slope`; an explicit ``time.substeps`` is checked against it)
    explicit_slip: ClassVar[bool] = False
    #: the formula of :meth:`max_slope` in words (messages)
    slope_formula: ClassVar[str] = ""
    #: named parameter sets (``{"model": name, "preset": key}`` in a scenario)
    presets: ClassVar[dict[str, dict[str, float]]] = {}
    #: the batch-major kernel (:mod:`fsnn_toolbox.sim._batch`) takes the kind
    batch_major: ClassVar[bool] = True
    #: a baseline fit's start: parameter -> (``"fc0"``, ``"vmax"``, ``"fc0/vmax"`` or ``""``,
    #: factor): the factor times the data's friction level, its largest speed, their ratio
    #: or 1 (empty: not a baseline)
    baseline_guess: ClassVar[dict[str, tuple[str, float]]] = {}

    def __init__(self, **params: float) -> None:
        unknown = set(params) - set(self.param_names)
        if unknown:
            raise TypeError(
                f"{type(self).__name__} got unknown parameter(s) {sorted(unknown)}; "
                f"allowed: {list(self.param_names)}"
            )
        values: dict[str, float] = {}
        for key in self.param_names:
            if key not in params:
                raise TypeError(f"{type(self).__name__} is missing the parameter {key!r}")
            values[key] = self._check(key, params[key])
        self._params = values
        self._validate()
        self.fit_: FrictionFit | None = None

    # ------------------------------------------------------------------ parameters
    def _check(self, key: str, value: Any) -> float:
        lo, hi, text = self._limits.get(key, (-math.inf, math.inf, "a finite float"))
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise param_error(type(self).__name__, key, text, value) from None
        if isinstance(value, bool) or not math.isfinite(v) or v < lo or v > hi:
            raise param_error(type(self).__name__, key, text, value)
        if "(0" in text and v <= lo:
            raise param_error(type(self).__name__, key, text, value)
        return v

    def _validate(self) -> None:
        """Cross-parameter checks (overridden where needed)."""

    @property
    def params(self) -> dict[str, float]:
        """Parameters (a copy), SI units."""
        return dict(self._params)

    def __getattr__(self, key: str) -> float:
        params = self.__dict__.get("_params")
        if params is not None and key in params:
            return params[key]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {key!r}")

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self._params.items())
        return f"{type(self).__name__}({inner})"

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other._params == self._params

    def __hash__(self) -> int:
        return hash((type(self).__name__, tuple(self._params.items())))

    @property
    def breakaway(self) -> float:
        """Static (breakaway) friction level ``F_s`` in N m: a body at rest stays at rest
        while the net applied torque is within it."""
        return 0.0

    # ------------------------------------------------------------------ evaluation
    def __call__(self, v: Any) -> np.ndarray:
        """Friction torque (N m) at the velocities ``v`` (rad/s); ``sign(0) = 0``.

        For the dynamic LuGre model this is its steady-state (constant velocity) curve.
        """
        arr = np.asarray(v, dtype=float)
        return self._curve(arr, self._params)

    @staticmethod
    def _curve(v: np.ndarray, p: dict[str, float]) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def kernel_params(self, scale: float = 1.0) -> np.ndarray:
        """Parameter vector of the compiled kernel, forces scaled by ``scale``.

        Layout: ``[fc, fs, vs, delta, fv, vt, dv, sigma0, sigma1, 0]``.

        Parameters
        ----------
        scale : float
            Factor on every force parameter (the pad normal force).

        Returns
        -------
        ndarray, shape (10,)
        """
        raise NotImplementedError

    @property
    def kind_code(self) -> int:
        """Kernel code of the model."""
        return type(self).code

    def max_slope(self) -> float:
        """A bound on ``max |dF/dv|`` in slip, N m s/rad (0 for a kind that does not
        state one); :attr:`slope_formula` says which."""
        return 0.0

    def auto_substeps(self, step: float, damping: float, inertia: float) -> int:
        """Sub-steps of the plant step within one step ``h`` (before the cap of 10 000).

        Explicit RK4 slip: ``ceil(h (c + max|F'|) / J / 0.2)`` (``h_sub |lambda| <= 0.2``);
        exact steps: 1.

        Parameters
        ----------
        step : float
            ``h``, s.
        damping : float
            Linear damping within the step ``c`` (plant damping plus the controller's
            velocity gain in continuous time), N m s/rad.
        inertia : float
            ``J``, kg m^2.

        Returns
        -------
        int
        """
        if not self.explicit_slip:
            return 1
        return math.ceil(step * (damping + self.max_slope()) / inertia / 0.2)

    @classmethod
    def baseline_start(cls, fc0: float, vmax: float) -> dict[str, float] | None:
        """Starting parameters of a baseline fit, from :attr:`baseline_guess`, or None when
        the kind is not fitted as a report's baseline.

        Parameters
        ----------
        fc0 : float
            A typical friction level of the data, N m.
        vmax : float
            The data's largest speed, rad/s.

        Returns
        -------
        dict or None
        """
        if not cls.baseline_guess:
            return None
        scale = {"fc0": fc0, "vmax": vmax, "fc0/vmax": fc0 / vmax, "": 1.0}
        return {k: f * scale[by] for k, (by, f) in cls.baseline_guess.items()}

    def scaled(self, scale: float) -> FrictionModel:
        """A copy with every force parameter multiplied by ``scale`` (brake pad normal force).

        Parameters
        ----------
        scale : float
            Factor on every force parameter (``fc, fs, fv, sigma0, sigma1, sigma2``).

        Returns
        -------
        FrictionModel
        """
        raise NotImplementedError

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description: ``{"model": name, <params>}``."""
        return {"model": self.name, **self._params}

    # ------------------------------------------------------------------ fitting
    def fit(self, v: Any, f: Any, *, fit_params: Sequence[str] | None = None,
            loss: str = "linear") -> FrictionModel:
        """Fit the parameters to measured friction ``f`` (N m) at velocities ``v`` (rad/s).

        Uses ``scipy.optimize.least_squares`` from the current parameters, within the
        parameters' valid ranges.  Updates the model in place and returns it; the
        outcome is in ``fit_`` (a :class:`FrictionFit`).

        Parameters
        ----------
        v, f : array_like, shape (n,)
            Velocities (rad/s) and friction torques (N m).
        fit_params : sequence of str, optional
            Parameters to adjust (default :attr:`fit_names`); the others stay fixed.
        loss : str
            ``least_squares`` loss (``"linear"``, ``"soft_l1"``, ``"huber"``, ...).

        Returns
        -------
        FrictionModel
            ``self``.
        """
        from scipy.optimize import least_squares

        owner = f"{type(self).__name__}.fit"
        vv = np.asarray(v, dtype=float).ravel()
        ff = np.asarray(f, dtype=float).ravel()
        if vv.shape != ff.shape:
            raise ParameterError(f"{owner}: v and f must have the same length, got {vv.size} and {ff.size}")
        if vv.size < 2 or not (np.all(np.isfinite(vv)) and np.all(np.isfinite(ff))):
            raise ParameterError(f"{owner}: needs at least 2 finite (v, f) samples")
        names = tuple(fit_params) if fit_params is not None else self.fit_names
        for n in names:
            if n not in self.param_names:
                raise param_error(owner, "fit_params", f"names from {list(self.param_names)}", n)
        if not names:
            raise param_error(owner, "fit_params", "a non-empty sequence", list(names))
        base = dict(self._params)
        lo = []
        hi = []
        x0 = []
        for n in names:
            a, b, text = self._limits.get(n, (-math.inf, math.inf, ""))
            if "(0" in text:
                a = max(a, 1e-12)
            x = min(max(base[n], a), b)
            lo.append(a)
            hi.append(b)
            x0.append(x)
        # keep x0 strictly inside finite bounds (least_squares requires it)
        x0a = np.array(x0)
        loa = np.array(lo)
        hia = np.array(hi)
        for i in range(len(x0a)):
            if x0a[i] <= loa[i]:
                x0a[i] = loa[i] + 1e-9 * (1 + abs(loa[i]))
            if x0a[i] >= hia[i]:
                x0a[i] = hia[i] - 1e-9 * (1 + abs(hia[i]))
        curve = self._curve

        def resid(x: np.ndarray) -> np.ndarray:
            p = dict(base)
            p.update(zip(names, (float(t) for t in x)))
            return curve(vv, p) - ff

        sol = least_squares(resid, x0a, bounds=(loa, hia), loss=loss, x_scale="jac")
        new = dict(base)
        new.update(zip(names, (float(t) for t in sol.x)))
        for k in names:
            self._params[k] = self._check(k, new[k])
        if "fs" in self._params and self._params["fs"] < self._params["fc"]:
            self._params["fs"] = self._params["fc"]  # box bounds cannot hold fs >= fc
        rmse = float(np.sqrt(np.mean(resid(sol.x) ** 2)))
        self.fit_ = FrictionFit(dict(new), rmse, int(vv.size), bool(sol.success), str(sol.message))
        return self
