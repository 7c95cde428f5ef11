"""Karnopp's stick-slip model: a zero-velocity band in which the body sticks."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..._jitcache import guard_cache
from ...errors import param_error
from . import stepping as S
from .base import KERNEL_PARAM_SIZE, FrictionModel
from .stepping import FP_DELTA, FP_DV, FP_FC, FP_FS, FP_FV, FP_VS, INLINE, sign

__all__ = ["Karnopp", "curve", "actual", "step"]


@nb.njit(**INLINE)
def curve(fp, v, z):  # pragma: no cover
    """0 inside the band ``|v| < dv``, ``fc sign(v) + fv v`` outside."""
    s = sign(v)
    if abs(v) < fp[FP_DV]:
        return 0.0
    return s * fp[FP_FC] + fp[FP_FV] * v


@nb.njit(**INLINE)
def actual(fp, v, z, a):  # pragma: no cover
    """The static band ``|a| <= fs`` at rest and inside ``|v| < dv``, else the curve."""
    if v == 0.0:
        return S.static_band(fp[FP_FS], a)
    if abs(v) < fp[FP_DV]:
        if abs(a) <= fp[FP_FS]:
            return a
    return curve(fp, v, z)


@nb.njit(**INLINE)
def step(fp, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """Inside the band under ``|a| <= fs`` the body sticks; then the exact stick-slip step."""
    v = x[1]
    if v != 0.0 and abs(v) < fp[FP_DV] and abs(a) <= fp[FP_FS]:
        x[1] = 0.0
    S.stick_slip_linear(fp[FP_FC], fp[FP_FS], c + fp[FP_FV], J, a, dt, x, tmp)


class Karnopp(FrictionModel):
    """Karnopp (1985): inside ``|v| < dv`` the friction balances the applied torque up to
    ``fs`` (the body sticks); outside it is ``fc sign(v) + fv v``.

    As a function of velocity alone (``model(v)``) the friction is 0 inside the band,
    ``fc sign(v) + fv v`` outside; :meth:`force` gives the torque with the applied torque.

    Parameters
    ----------
    fc : float
        Coulomb level, N m, >= 0.
    fs : float
        Breakaway level, N m, >= ``fc``.
    fv : float
        Viscous coefficient, N m s/rad, >= 0.
    dv : float
        Half-width of the stick band, rad/s, > 0.
    """

    name = "karnopp"
    kernel_curve = curve
    kernel_actual = actual
    kernel_step = step
    param_names = ("fc", "fs", "fv", "dv")
    fit_names = ("fc", "fv")
    _limits = {
        "fc": (0.0, math.inf, "a float in [0, inf) (N m)"),
        "fs": (0.0, math.inf, "a float in [0, inf) (N m) and >= fc"),
        "fv": (0.0, math.inf, "a float in [0, inf) (N m s/rad)"),
        "dv": (0.0, math.inf, "a float in (0, inf) (rad/s)"),
    }

    def __init__(self, fc: float = 1.0, fs: float = 1.5, fv: float = 0.0, dv: float = 1e-3) -> None:
        super().__init__(fc=fc, fs=fs, fv=fv, dv=dv)

    def _validate(self) -> None:
        if self._params["fs"] < self._params["fc"]:
            raise param_error("Karnopp", "fs", f"a float >= fc = {self._params['fc']!r}", self._params["fs"])

    @staticmethod
    def _curve(v: np.ndarray, p: dict[str, float]) -> np.ndarray:
        out = p["fc"] * np.sign(v) + p["fv"] * v
        return np.where(np.abs(v) < p["dv"], 0.0, out)

    def force(self, v: np.ndarray, applied: np.ndarray) -> np.ndarray:
        """Friction torque at a velocity under an applied torque.

        Parameters
        ----------
        v : array_like
            Velocities, rad/s.
        applied : array_like
            Net applied torque, N m (balanced up to ``fs`` inside the band).

        Returns
        -------
        ndarray
            Friction torque, N m.
        """
        v = np.asarray(v, dtype=float)
        a = np.asarray(applied, dtype=float)
        p = self._params
        inside = np.abs(v) < p["dv"]
        stick = np.clip(a, -p["fs"], p["fs"])
        return np.where(inside, stick, p["fc"] * np.sign(v) + p["fv"] * v)

    @property
    def breakaway(self) -> float:
        return self._params["fs"]

    def kernel_params(self, scale: float = 1.0) -> np.ndarray:
        p = np.zeros(KERNEL_PARAM_SIZE)
        p[FP_FC] = scale * self._params["fc"]
        p[FP_FS] = scale * self._params["fs"]
        p[FP_VS] = 1.0
        p[FP_DELTA] = 2.0
        p[FP_FV] = scale * self._params["fv"]
        p[FP_DV] = self._params["dv"]
        return p

    def scaled(self, scale: float) -> Karnopp:
        p = self._params
        return Karnopp(scale * p["fc"], scale * p["fs"], scale * p["fv"], p["dv"])


guard_cache(__name__, [S])
