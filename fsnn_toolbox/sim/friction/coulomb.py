"""Coulomb friction ``F = Fc sign(v)`` with an optional higher breakaway level ``Fs``."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..._jitcache import guard_cache
from ...errors import param_error
from . import stepping as S
from .base import KERNEL_PARAM_SIZE, FrictionModel
from .stepping import FP_DELTA, FP_FC, FP_FS, FP_FV, FP_VS, INLINE, sign

__all__ = ["Coulomb", "curve", "actual", "step"]


@nb.njit(**INLINE)
def curve(fp, v, z):  # pragma: no cover
    """``fc sign(v) + fv v`` (``fv`` is 0 for Coulomb; the viscous kind shares the form)."""
    s = sign(v)
    return s * fp[FP_FC] + fp[FP_FV] * v


@nb.njit(**INLINE)
def actual(fp, v, z, a):  # pragma: no cover
    """Friction under the net applied torque ``a``: the static band at rest, else the curve."""
    return S.band_at_rest(curve, fp, fp[FP_FS], v, z, a)


@nb.njit(**INLINE)
def step(fp, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """Exact stick-slip step (:func:`~fsnn_toolbox.sim.friction.stepping.stick_slip_linear`)."""
    S.stick_slip_linear(fp[FP_FC], fp[FP_FS], c + fp[FP_FV], J, a, dt, x, tmp)


class Coulomb(FrictionModel):
    """Coulomb friction: ``F(v) = fc sign(v)`` N m.

    Parameters
    ----------
    fc : float
        Coulomb (kinetic) level, N m, >= 0.  The paper's wheel has ``fc = 10``.
    fs : float, optional
        Breakaway (static) level, N m, >= ``fc``; default ``fc``.  A wheel at rest
        stays at rest while ``|net applied torque| <= fs``.
    """

    name = "coulomb"
    kernel_curve = curve
    kernel_actual = actual
    kernel_step = step
    baseline_guess = {"fc": ("fc0", 1.0)}
    param_names = ("fc", "fs")
    fit_names = ("fc",)
    _limits = {"fc": (0.0, math.inf, "a float in [0, inf) (N m)"),
               "fs": (0.0, math.inf, "a float in [0, inf) (N m) and >= fc")}

    def __init__(self, fc: float = 1.0, fs: float | None = None) -> None:
        super().__init__(fc=fc, fs=fc if fs is None else fs)

    def _validate(self) -> None:
        if self._params["fs"] < self._params["fc"]:
            raise param_error("Coulomb", "fs", f"a float >= fc = {self._params['fc']!r}", self._params["fs"])

    @staticmethod
    def _curve(v: np.ndarray, p: dict[str, float]) -> np.ndarray:
        return p["fc"] * np.sign(v)

    def fit(self, v, f, **kw):
        """Fit ``fc`` (``fs`` follows when it equalled ``fc``).

        Parameters
        ----------
        v, f : array_like
            Velocities (rad/s) and friction torques (N m).
        **kw
            Passed to :meth:`FrictionModel.fit` (``fit_params``, ``loss``).

        Returns
        -------
        Coulomb
            ``self``.
        """
        tied = self._params["fs"] == self._params["fc"]
        if tied:
            self._params["fs"] = math.inf
        try:
            super().fit(v, f, **kw)
        finally:
            if tied:
                self._params["fs"] = self._params["fc"]
        return self

    @property
    def breakaway(self) -> float:
        return self._params["fs"]

    def kernel_params(self, scale: float = 1.0) -> np.ndarray:
        p = np.zeros(KERNEL_PARAM_SIZE)
        p[FP_FC] = scale * self._params["fc"]
        p[FP_FS] = scale * self._params["fs"]
        p[FP_VS] = 1.0
        p[FP_DELTA] = 2.0
        return p

    def scaled(self, scale: float) -> Coulomb:
        return Coulomb(scale * self._params["fc"], scale * self._params["fs"])


guard_cache(__name__, [S])
