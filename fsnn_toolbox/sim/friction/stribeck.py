"""Stribeck + Coulomb + viscous friction."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..._jitcache import guard_cache
from ...errors import param_error
from . import stepping as S
from .base import KERNEL_PARAM_SIZE, FrictionModel
from .stepping import FP_DELTA, FP_FC, FP_FS, FP_FV, FP_VS, INLINE, sign

__all__ = ["Stribeck", "stribeck_level", "slip", "curve", "actual", "step"]


@nb.njit(**INLINE)
def stribeck_level(fp, v):  # pragma: no cover
    """``g(v) = fc + (fs - fc) exp(-(|v| / vs)^delta)``, N m."""
    return fp[FP_FC] + (fp[FP_FS] - fp[FP_FC]) * math.exp(-(abs(v) / fp[FP_VS]) ** fp[FP_DELTA])


@nb.njit(**INLINE)
def slip(fp, s, v):  # pragma: no cover
    """Kinetic friction in slip with direction ``s``: ``s g(v) + fv v``."""
    g = stribeck_level(fp, v)
    return s * g + fp[FP_FV] * v


@nb.njit(**INLINE)
def curve(fp, v, z):  # pragma: no cover
    """``g(v) sign(v) + fv v``, 0 at rest."""
    s = sign(v)
    if s == 0.0:
        return 0.0
    return slip(fp, s, v)


@nb.njit(**INLINE)
def actual(fp, v, z, a):  # pragma: no cover
    """The static band ``|a| <= fs`` at rest, else the curve."""
    return S.band_at_rest(curve, fp, fp[FP_FS], v, z, a)


@nb.njit(**INLINE)
def step(fp, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """RK4 sub-steps of the slip, the stop located by bisection, sticking while ``|a| <= fs``."""
    S.rk4_slip_step(slip, fp, fp[FP_FS], J, c, a, dt, nsub, x, tmp)


class Stribeck(FrictionModel):
    """``F(v) = (fc + (fs - fc) exp(-|v / vs|^delta)) sign(v) + fv v`` N m.

    Parameters
    ----------
    fc : float
        Coulomb level, N m, >= 0.
    fs : float
        Static (breakaway) level, N m, >= ``fc``.
    vs : float
        Stribeck velocity, rad/s, > 0.
    fv : float
        Viscous coefficient, N m s/rad, >= 0.
    delta : float
        Stribeck exponent, in (0, 10] (2 is Gaussian, 1 exponential).
    """

    name = "stribeck"
    explicit_slip = True
    slope_formula = "|Fs - Fc| delta / v_s + fv"
    kernel_curve = curve
    kernel_actual = actual
    kernel_step = step
    baseline_guess = {"fc": ("fc0", 1.0), "fs": ("fc0", 1.3), "vs": ("vmax", 0.05),
                      "fv": ("", 0.0), "delta": ("", 2.0)}
    param_names = ("fc", "fs", "vs", "fv", "delta")
    fit_names = ("fc", "fs", "vs", "fv")
    _limits = {
        "fc": (0.0, math.inf, "a float in [0, inf) (N m)"),
        "fs": (0.0, math.inf, "a float in [0, inf) (N m) and >= fc"),
        "vs": (0.0, math.inf, "a float in (0, inf) (rad/s)"),
        "fv": (0.0, math.inf, "a float in [0, inf) (N m s/rad)"),
        "delta": (0.0, 10.0, "a float in (0, 10]"),
    }

    def __init__(self, fc: float = 1.0, fs: float = 1.5, vs: float = 0.01,
                 fv: float = 0.0, delta: float = 2.0) -> None:
        super().__init__(fc=fc, fs=fs, vs=vs, fv=fv, delta=delta)

    def _validate(self) -> None:
        if self._params["fs"] < self._params["fc"]:
            raise param_error("Stribeck", "fs", f"a float >= fc = {self._params['fc']!r}", self._params["fs"])

    @staticmethod
    def _curve(v: np.ndarray, p: dict[str, float]) -> np.ndarray:
        g = p["fc"] + (p["fs"] - p["fc"]) * np.exp(-np.abs(v / p["vs"]) ** p["delta"])
        return g * np.sign(v) + p["fv"] * v

    @property
    def breakaway(self) -> float:
        return self._params["fs"]

    def kernel_params(self, scale: float = 1.0) -> np.ndarray:
        p = np.zeros(KERNEL_PARAM_SIZE)
        p[FP_FC] = scale * self._params["fc"]
        p[FP_FS] = scale * self._params["fs"]
        p[FP_VS] = self._params["vs"]
        p[FP_DELTA] = self._params["delta"]
        p[FP_FV] = scale * self._params["fv"]
        return p

    def scaled(self, scale: float) -> Stribeck:
        p = self._params
        return Stribeck(scale * p["fc"], scale * p["fs"], p["vs"], scale * p["fv"], p["delta"])

    def max_slope(self) -> float:
        p = self._params
        return abs(p["fs"] - p["fc"]) * p["delta"] / p["vs"] + p["fv"]


guard_cache(__name__, [S])
