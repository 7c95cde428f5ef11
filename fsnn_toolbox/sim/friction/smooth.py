"""Smooth (tanh) variants of the Coulomb and Stribeck models: no jump at v = 0."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..._jitcache import guard_cache
from ...errors import param_error
from . import stepping as S
from . import stribeck as _stribeck
from .base import KERNEL_PARAM_SIZE, FrictionModel
from .stepping import FP_DELTA, FP_FC, FP_FS, FP_FV, FP_VS, FP_VT, INLINE, sign
from .stribeck import stribeck_level

__all__ = ["TanhCoulomb", "TanhStribeck", "tanh_slip", "tanh_curve", "tanh_step",
           "tanh_stribeck_slip", "tanh_stribeck_curve", "tanh_stribeck_step"]


@nb.njit(**INLINE)
def tanh_slip(fp, s, v):  # pragma: no cover
    """``fc tanh(v / vt) + fv v`` (``s`` unused: the curve is smooth)."""
    return fp[FP_FC] * math.tanh(v / fp[FP_VT]) + fp[FP_FV] * v


@nb.njit(**INLINE)
def tanh_curve(fp, v, z):  # pragma: no cover
    """The curve of :class:`TanhCoulomb`."""
    return tanh_slip(fp, sign(v), v)


@nb.njit(**INLINE)
def tanh_step(fp, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """RK4 sub-steps (no static band)."""
    S.rk4_smooth_step(tanh_slip, fp, J, c, a, dt, nsub, x, tmp)


@nb.njit(**INLINE)
def tanh_stribeck_slip(fp, s, v):  # pragma: no cover
    """``g(v) tanh(v / vt) + fv v`` with the Stribeck level ``g``."""
    g = stribeck_level(fp, v)
    return g * math.tanh(v / fp[FP_VT]) + fp[FP_FV] * v


@nb.njit(**INLINE)
def tanh_stribeck_curve(fp, v, z):  # pragma: no cover
    """The curve of :class:`TanhStribeck`."""
    return tanh_stribeck_slip(fp, sign(v), v)


@nb.njit(**INLINE)
def tanh_stribeck_step(fp, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """RK4 sub-steps (no static band)."""
    S.rk4_smooth_step(tanh_stribeck_slip, fp, J, c, a, dt, nsub, x, tmp)


class TanhCoulomb(FrictionModel):
    """``F(v) = fc tanh(v / vt) + fv v`` N m.

    Parameters
    ----------
    fc : float
        Coulomb level, N m, >= 0.
    vt : float
        Smoothing velocity, rad/s, > 0 (the slope at 0 is ``fc / vt``).
    fv : float
        Viscous coefficient, N m s/rad, >= 0.
    """

    name = "tanh"
    param_names = ("fc", "vt", "fv")
    fit_names = ("fc", "vt", "fv")
    smooth = True
    explicit_slip = True
    slope_formula = "Fc / v_t + fv"
    kernel_curve = tanh_curve
    kernel_step = tanh_step
    baseline_guess = {"fc": ("fc0", 1.0), "vt": ("vmax", 0.01), "fv": ("", 0.0)}
    _limits = {
        "fc": (0.0, math.inf, "a float in [0, inf) (N m)"),
        "vt": (0.0, math.inf, "a float in (0, inf) (rad/s)"),
        "fv": (0.0, math.inf, "a float in [0, inf) (N m s/rad)"),
    }

    def __init__(self, fc: float = 1.0, vt: float = 0.01, fv: float = 0.0) -> None:
        super().__init__(fc=fc, vt=vt, fv=fv)

    @staticmethod
    def _curve(v: np.ndarray, p: dict[str, float]) -> np.ndarray:
        return p["fc"] * np.tanh(v / p["vt"]) + p["fv"] * v

    def kernel_params(self, scale: float = 1.0) -> np.ndarray:
        p = np.zeros(KERNEL_PARAM_SIZE)
        p[FP_FC] = scale * self._params["fc"]
        p[FP_FS] = scale * self._params["fc"]
        p[FP_VS] = 1.0
        p[FP_DELTA] = 2.0
        p[FP_FV] = scale * self._params["fv"]
        p[FP_VT] = self._params["vt"]
        return p

    def scaled(self, scale: float) -> TanhCoulomb:
        p = self._params
        return TanhCoulomb(scale * p["fc"], p["vt"], scale * p["fv"])

    def max_slope(self) -> float:
        p = self._params
        return float(p["fc"] / p["vt"] + p["fv"])


class TanhStribeck(FrictionModel):
    """``F(v) = (fc + (fs - fc) exp(-|v / vs|^delta)) tanh(v / vt) + fv v`` N m.

    Parameters
    ----------
    fc : float
        Coulomb level, N m, >= 0.
    fs : float
        Static level, N m, >= ``fc``.
    vs : float
        Stribeck velocity, rad/s, > 0.
    vt : float
        Smoothing velocity, rad/s, > 0.
    fv : float
        Viscous coefficient, N m s/rad, >= 0.
    delta : float
        Stribeck exponent, in (0, 10].
    """

    name = "tanh_stribeck"
    param_names = ("fc", "fs", "vs", "vt", "fv", "delta")
    fit_names = ("fc", "fs", "vs", "fv")
    smooth = True
    explicit_slip = True
    slope_formula = "Fs / v_t + |Fs - Fc| delta / v_s + fv"
    kernel_curve = tanh_stribeck_curve
    kernel_step = tanh_stribeck_step
    baseline_guess = {"fc": ("fc0", 1.0), "fs": ("fc0", 1.3), "vs": ("vmax", 0.05),
                      "vt": ("vmax", 0.005), "fv": ("", 0.0), "delta": ("", 2.0)}
    _limits = {
        "fc": (0.0, math.inf, "a float in [0, inf) (N m)"),
        "fs": (0.0, math.inf, "a float in [0, inf) (N m) and >= fc"),
        "vs": (0.0, math.inf, "a float in (0, inf) (rad/s)"),
        "vt": (0.0, math.inf, "a float in (0, inf) (rad/s)"),
        "fv": (0.0, math.inf, "a float in [0, inf) (N m s/rad)"),
        "delta": (0.0, 10.0, "a float in (0, 10]"),
    }

    def __init__(self, fc: float = 1.0, fs: float = 1.5, vs: float = 0.01, vt: float = 0.001,
                 fv: float = 0.0, delta: float = 2.0) -> None:
        super().__init__(fc=fc, fs=fs, vs=vs, vt=vt, fv=fv, delta=delta)

    def _validate(self) -> None:
        if self._params["fs"] < self._params["fc"]:
            raise param_error("TanhStribeck", "fs", f"a float >= fc = {self._params['fc']!r}",
                              self._params["fs"])

    @staticmethod
    def _curve(v: np.ndarray, p: dict[str, float]) -> np.ndarray:
        g = p["fc"] + (p["fs"] - p["fc"]) * np.exp(-np.abs(v / p["vs"]) ** p["delta"])
        return g * np.tanh(v / p["vt"]) + p["fv"] * v

    def kernel_params(self, scale: float = 1.0) -> np.ndarray:
        p = np.zeros(KERNEL_PARAM_SIZE)
        q = self._params
        p[FP_FC] = scale * q["fc"]
        p[FP_FS] = scale * q["fs"]
        p[FP_VS] = q["vs"]
        p[FP_DELTA] = q["delta"]
        p[FP_FV] = scale * q["fv"]
        p[FP_VT] = q["vt"]
        return p

    def max_slope(self) -> float:
        p = self._params
        return float(p["fs"] / p["vt"] + abs(p["fs"] - p["fc"]) * p["delta"] / p["vs"] + p["fv"])

    def scaled(self, scale: float) -> TanhStribeck:
        q = self._params
        return TanhStribeck(scale * q["fc"], scale * q["fs"], q["vs"], q["vt"], scale * q["fv"], q["delta"])


guard_cache(__name__, [S, _stribeck])
