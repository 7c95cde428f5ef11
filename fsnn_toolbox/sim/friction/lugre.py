"""The LuGre dynamic friction model (Canudas de Wit, Olsson, Astrom, Lischinsky 1995)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..._jitcache import guard_cache
from ...errors import param_error
from . import stepping as S
from .base import KERNEL_PARAM_SIZE, FrictionModel
from .stepping import FP_DELTA, FP_FC, FP_FS, FP_FV, FP_SIGMA0, FP_SIGMA1, FP_VS, INLINE

__all__ = ["LuGre", "LUGRE_1995", "level", "state_rate", "curve", "step"]

#: The parameter set of Canudas de Wit et al. (1995), IEEE TAC 40(3), used there with a
#: unit mass (M = 1 kg): sigma0 = 1e5 N/m, sigma1 = sqrt(1e5) N s/m, sigma2 = 0.4 N s/m,
#: Fc = 1 N, Fs = 1.5 N, vs = 0.001 m/s.
LUGRE_1995: dict[str, float] = {
    "sigma0": 1e5, "sigma1": math.sqrt(1e5), "sigma2": 0.4,
    "fc": 1.0, "fs": 1.5, "vs": 0.001, "mass": 1.0,
}


@nb.njit(**INLINE)
def level(fp, v):  # pragma: no cover
    """``g(v) = fc + (fs - fc) exp(-(v / vs)^2)``, N m."""
    return fp[FP_FC] + (fp[FP_FS] - fp[FP_FC]) * math.exp(-(v / fp[FP_VS]) ** 2)


@nb.njit(**INLINE)
def state_rate(fp, v, z):  # pragma: no cover
    """The bristle equation ``z' = v - sigma0 |v| z / g(v)``."""
    g = level(fp, v)
    return v - fp[FP_SIGMA0] * abs(v) * z / g


@nb.njit(**INLINE)
def curve(fp, v, z):  # pragma: no cover
    """``F = sigma0 z + sigma1 z' + sigma2 v``."""
    zd = state_rate(fp, v, z)
    return fp[FP_SIGMA0] * z + fp[FP_SIGMA1] * zd + fp[FP_FV] * v


@nb.njit(**INLINE)
def step(fp, J, c, a, dt, nsub, x, tmp):  # pragma: no cover
    """Linearly implicit (backward) Euler of ``(v, z)`` with the bristle rate
    ``alpha = sigma0 |v| / g(v)`` frozen over each sub-step: L-stable for the stiff ``z``."""
    q = x[0]
    v = x[1]
    z = x[2]
    s0 = fp[FP_SIGMA0]
    s1 = fp[FP_SIGMA1]
    d = c + s1 + fp[FP_FV]
    h = dt / nsub
    for _ in range(nsub):
        g = level(fp, v)
        al = s0 * abs(v) / g
        den = 1.0 + h * al
        e = s0 - s1 * al
        v1 = (J * v + h * a - h * e * z / den) / (J + h * d + h * h * e / den)
        z = (z + h * v1) / den
        v = v1
        q = q + h * v1
    x[0] = q
    x[1] = v
    x[2] = z


class LuGre(FrictionModel):
    """LuGre friction with the bristle state ``z``:

    ``z' = v - sigma0 |v| z / g(v)``, ``g(v) = fc + (fs - fc) exp(-(v / vs)^2)``,
    ``F = sigma0 z + sigma1 z' + sigma2 v``.

    ``model(v)`` is the steady-state curve ``g(v) sign(v) + sigma2 v``; the simulator
    integrates ``z``.  :meth:`fit` adjusts the steady-state parameters only
    (``fc, fs, vs, sigma2``): ``sigma0, sigma1`` need pre-sliding data.

    Parameters
    ----------
    sigma0 : float
        Bristle stiffness, N m/rad, > 0.
    sigma1 : float
        Bristle damping, N m s/rad, >= 0.
    sigma2 : float
        Viscous coefficient, N m s/rad, >= 0.
    fc, fs : float
        Coulomb and static levels, N m, ``0 < fc <= fs``.
    vs : float
        Stribeck velocity, rad/s, > 0.
    """

    name = "lugre"
    n_states = 1
    presets = {"canudas_de_wit_1995": {k: v for k, v in LUGRE_1995.items() if k != "mass"}}
    kernel_curve = curve
    kernel_step = step
    kernel_state_rate = state_rate
    param_names = ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs")
    fit_names = ("fc", "fs", "vs", "sigma2")
    _limits = {
        "sigma0": (0.0, math.inf, "a float in (0, inf) (N m/rad)"),
        "sigma1": (0.0, math.inf, "a float in [0, inf) (N m s/rad)"),
        "sigma2": (0.0, math.inf, "a float in [0, inf) (N m s/rad)"),
        "fc": (0.0, math.inf, "a float in (0, inf) (N m)"),
        "fs": (0.0, math.inf, "a float in (0, inf) (N m) and >= fc"),
        "vs": (0.0, math.inf, "a float in (0, inf) (rad/s)"),
    }

    def __init__(self, sigma0: float = LUGRE_1995["sigma0"], sigma1: float = LUGRE_1995["sigma1"],
                 sigma2: float = LUGRE_1995["sigma2"], fc: float = LUGRE_1995["fc"],
                 fs: float = LUGRE_1995["fs"], vs: float = LUGRE_1995["vs"]) -> None:
        super().__init__(sigma0=sigma0, sigma1=sigma1, sigma2=sigma2, fc=fc, fs=fs, vs=vs)

    @classmethod
    def canudas_de_wit_1995(cls) -> LuGre:
        """The standard parameter set of Canudas de Wit et al. (1995) (:data:`LUGRE_1995`,
        for a unit mass)."""
        p = {k: v for k, v in LUGRE_1995.items() if k != "mass"}
        return cls(**p)

    def _validate(self) -> None:
        if self._params["fs"] < self._params["fc"]:
            raise param_error("LuGre", "fs", f"a float >= fc = {self._params['fc']!r}", self._params["fs"])

    @staticmethod
    def _curve(v: np.ndarray, p: dict[str, float]) -> np.ndarray:
        g = p["fc"] + (p["fs"] - p["fc"]) * np.exp(-((v / p["vs"]) ** 2))
        return g * np.sign(v) + p["sigma2"] * v

    @property
    def breakaway(self) -> float:
        return self._params["fs"]

    def kernel_params(self, scale: float = 1.0) -> np.ndarray:
        p = np.zeros(KERNEL_PARAM_SIZE)
        q = self._params
        p[FP_FC] = scale * q["fc"]
        p[FP_FS] = scale * q["fs"]
        p[FP_VS] = q["vs"]
        p[FP_DELTA] = 2.0
        p[FP_FV] = scale * q["sigma2"]
        p[FP_SIGMA0] = scale * q["sigma0"]
        p[FP_SIGMA1] = scale * q["sigma1"]
        return p

    def auto_substeps(self, step: float, damping: float, inertia: float) -> int:
        """``ceil(h sqrt(sigma0 / J) / 0.05)``: the bristle's natural frequency resolved.

        Parameters
        ----------
        step : float
            ``h``, s.
        damping : float
            Linear damping within the step, N m s/rad (unused).
        inertia : float
            ``J``, kg m^2.

        Returns
        -------
        int
        """
        return math.ceil(step * math.sqrt(self._params["sigma0"] / inertia) / 0.05)

    def scaled(self, scale: float) -> LuGre:
        q = self._params
        return LuGre(scale * q["sigma0"], scale * q["sigma1"], scale * q["sigma2"],
                     scale * q["fc"], scale * q["fs"], q["vs"])


guard_cache(__name__, [S])
