"""Viscous friction ``F = fv v``."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..._jitcache import guard_cache
from . import coulomb as _coulomb
from . import stepping as S
from .base import KERNEL_PARAM_SIZE, FrictionModel
from .coulomb import curve
from .stepping import FP_DELTA, FP_FV, FP_VS, INLINE

__all__ = ["Viscous", "curve", "step"]


@nb.njit(**INLINE)
def step(fp, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """Exact step of the linear ``J v' = a - (c + fv) v``."""
    S.lin_advance(x[0], x[1], a, c + fp[FP_FV], J, dt, tmp)
    x[0] = tmp[0]
    x[1] = tmp[1]


class Viscous(FrictionModel):
    """Viscous friction: ``F(v) = fv v`` N m.

    Parameters
    ----------
    fv : float
        Viscous coefficient, N m s/rad, >= 0.
    """

    name = "viscous"
    param_names = ("fv",)
    fit_names = ("fv",)
    smooth = True
    slope_formula = "fv"
    kernel_curve = curve
    kernel_step = step
    baseline_guess = {"fv": ("fc0/vmax", 1.0)}
    _limits = {"fv": (0.0, math.inf, "a float in [0, inf) (N m s/rad)")}

    def __init__(self, fv: float = 0.1) -> None:
        super().__init__(fv=fv)

    @staticmethod
    def _curve(v: np.ndarray, p: dict[str, float]) -> np.ndarray:
        return p["fv"] * v

    def kernel_params(self, scale: float = 1.0) -> np.ndarray:
        p = np.zeros(KERNEL_PARAM_SIZE)
        p[FP_VS] = 1.0
        p[FP_DELTA] = 2.0
        p[FP_FV] = scale * self._params["fv"]
        return p

    def scaled(self, scale: float) -> Viscous:
        return Viscous(scale * self._params["fv"])

    def max_slope(self) -> float:
        return float(self._params["fv"])


guard_cache(__name__, [S, _coulomb])
