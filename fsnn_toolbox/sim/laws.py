"""Weight laws of the adaptive controllers: eq. 28 and its robust modifications, and the
learning gain given absolutely or as a fraction of the maximum permissible one.

``W' = F (phi(x) r - sigma W - kappa |r| W)``, with no adaptation while ``|r| < d0``
(dead zone) and ``W`` projected onto ``||W|| <= w_max``.

The weight-law concept
----------------------
:data:`WEIGHT_LAWS` is the one list of the named laws (``gradient``, ``sigma``, ``emod``,
``projection``, ``deadzone``): each :class:`LawKind` knows its name, the
:class:`WeightLaw` parameter that switches it on, the design parameters its bound needs,
its Lyapunov ultimate bound (the radii on ``|r|`` and ``||W~||``, the ``K_v`` a radius
needs, the term the modification adds to ``L'``) and its ``eta_max``.  The design stage,
the C exporter, the sweep, the CLI's ``--law`` choices and the recipes take the names and
the formulas from here.  The derivations are in ``docs/notes_design.md``.

The maximum permissible learning gain
-------------------------------------
The per-sample delta-rule bound is ``eta_max = 2 / sup ||phi||^2`` (structural for a
Fourier basis).  An adaptation gain ``F`` is compared with it through a learning period
``T_learn`` (the data interval, or the controller's sample period): either

``learning_map = "per_sample"`` (default)
    ``eta = F T_learn`` — one sample of the law is one delta-rule step with rate ``eta``;
``learning_map = "closed_loop"``
    ``eta = F T_learn / (K_v + B)`` — in the sampled loop with ``J / (K_v + B) << T``
    the filtered error settles within a sample to ``r = (W~ phi + eps) / (K_v + B)``, so
    ``dW = T F phi r`` is exactly the delta rule on the friction error with that rate.
    Caution: the linearised sampled loop (and the simulator) diverge at half of
    ``2 / ||phi||^2`` under this map (``eta_max ~ 1 / ||phi||^2``), so a fraction of 0.25
    here is 50 % of the true limit; :func:`fsnn_toolbox.design.sampled_adaptation_bound`
    gives the exact stability limit of the sampled law.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .._lawtable import LAW_NAMES, LAW_PARAMETERS
from .._repr import short_repr
from ..errors import ConfigError, param_error
from ..model.lr import delta_rule_bound

__all__ = ["WeightLaw", "LearningGain", "LEARNING_MAPS", "LawKind", "WEIGHT_LAWS", "LAW_NAMES",
           "law_kind"]

LEARNING_MAPS = ("per_sample", "closed_loop")


class LawKind:
    """One named weight law: its parameters, its Lyapunov ultimate bound and its ``eta_max``.

    ``a = K_v + B`` is the effective gain and ``b = eps_N + b_d`` the torque-error bound of
    ``J r' = -a r + W~^T phi + eps + d``; the law parameters are ``sigma`` (1/s), ``kappa``
    (s/rad), ``w_bound`` (``W_B``, N m), ``w_max`` (``M``, N m) and ``dead_zone`` (rad/s),
    already validated by the caller.  The base class is the gradient law (paper eq. 28).

    Attributes
    ----------
    name : str
        The law's name (CLI ``--law``, recipe ``law``, C export ``--online-law``).
    parameter : str or None
        The :class:`WeightLaw` field that switches the law on (None: plain eq. 28).
    radius_parameters : tuple of str
        Design parameters the radius on ``|r|`` needs (and the ``K_v`` for a radius).
    parameters : tuple of str
        Design parameters the whole bound needs (projection: ``w_max``, whose ``w_bound``
        defaults to it).
    uses_weight_bound : bool
        Whether ``W_B = ||W||`` enters the bound or the certificate.
    bounds_weights : bool
        Whether ``L' < 0`` for large ``||W~||`` (sigma, e-mod): a second piece to certify.
    projects : bool
        Whether the law projects ``W^`` onto ``||W^|| <= M`` (an active-set term in ``L'``).
    has_dead_zone : bool
        Whether the law stops adapting inside a dead zone (its width is checked).
    guarantee, source : str
        What the bound guarantees and where the formula comes from.
    """

    name = "gradient"
    radius_parameters: tuple[str, ...] = ()
    parameters: tuple[str, ...] = ()
    uses_weight_bound = False
    bounds_weights = False
    projects = False
    has_dead_zone = False
    guarantee = "mean-square"
    source = "paper eq. 39; Ioannou & Sun 1996 ch. 8 (mean-square bound, parameter drift)"

    def __repr__(self) -> str:
        return f"LawKind({self.name!r})"

    @property
    def parameter(self) -> str | None:
        """The :class:`WeightLaw` field that switches the law on (None: plain eq. 28)."""
        return LAW_PARAMETERS[self.name]

    def peak(self, a: float, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
             w_bound: float = 0.0) -> float:
        """``max L'`` over the set where it can be positive (W)."""
        return b * b / (4 * a)

    def r_radius(self, a: Any, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
                 w_bound: float = 0.0, sqrt: Callable[[Any], Any] = math.sqrt) -> Any:
        """The radius on ``|r|`` (rad/s) outside which ``L' < 0`` (the needed dead zone for
        the dead-zone law); ``a`` may be a CasADi expression with ``sqrt=casadi.sqrt``."""
        return b / a

    def w_radius(self, a: float, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
                 w_bound: float = 0.0, w_max: float = 0.0) -> float:
        """The radius on ``||W~||`` (N m); ``inf`` when the law gives no a-priori bound."""
        return math.inf

    def dead_zone_used(self, width_needed: float, dead_zone: float | None) -> float:
        """The dead-zone width the law runs with (rad/s); NaN for a law without one."""
        return math.nan

    def claimed_r_radius(self, a: float, b: float, *, dead_zone: float | None = None,
                         sigma: float = 0.0, kappa: float = 0.0, w_bound: float = 0.0) -> float:
        """The ultimate bound on ``|r|`` (rad/s): :meth:`r_radius`, or the dead zone when
        that is wider."""
        return float(self.r_radius(a, b, sigma=sigma, kappa=kappa, w_bound=w_bound))

    def gain_for_radius(self, b: float, R: float, *, sigma: float = 0.0, kappa: float = 0.0,
                        w_bound: float = 0.0) -> float:
        """The ``a = K_v + B`` whose ``r_radius`` equals ``R`` (N m s/rad)."""
        return b / R

    def lyapunov_term(self, r_abs: Any, wt_dot_wh: Any, *, sigma: float = 0.0,
                      kappa: float = 0.0) -> Any:
        """What the modification adds to ``L'`` at ``|r|`` and ``W~^T W^`` (None: nothing;
        the projection's active-set term is the certificate's)."""
        return None

    def eta_max(self, sup_phi_norm_sq: float) -> float:
        """The maximum permissible per-sample learning rate ``2 / sup ||phi||^2``.

        Parameters
        ----------
        sup_phi_norm_sq : float
            ``sup ||phi||^2`` of the basis.

        Returns
        -------
        float
        """
        return delta_rule_bound(sup_phi_norm_sq)


class _Sigma(LawKind):
    name = "sigma"
    radius_parameters = parameters = ("sigma", "w_bound")
    uses_weight_bound = True
    bounds_weights = True
    guarantee = "uniformly ultimately bounded"
    source = "Ioannou & Kokotovic 1984 (sigma-modification); Ioannou & Sun 1996 ch. 8"

    def peak(self, a: float, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
             w_bound: float = 0.0) -> float:
        return b * b / (4 * a) + sigma * w_bound * w_bound / 4

    def r_radius(self, a: Any, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
                 w_bound: float = 0.0, sqrt: Callable[[Any], Any] = math.sqrt) -> Any:
        return b / (2 * a) + sqrt(self.peak(a, b, sigma=sigma, w_bound=w_bound) / a)

    def w_radius(self, a: float, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
                 w_bound: float = 0.0, w_max: float = 0.0) -> float:
        return w_bound / 2 + math.sqrt(self.peak(a, b, sigma=sigma, w_bound=w_bound) / sigma)

    def gain_for_radius(self, b: float, R: float, *, sigma: float = 0.0, kappa: float = 0.0,
                        w_bound: float = 0.0) -> float:
        return b / R + sigma * w_bound * w_bound / (4 * R * R)

    def lyapunov_term(self, r_abs: Any, wt_dot_wh: Any, *, sigma: float = 0.0,
                      kappa: float = 0.0) -> Any:
        return sigma * wt_dot_wh


class _Emod(LawKind):
    name = "emod"
    radius_parameters = parameters = ("kappa", "w_bound")
    uses_weight_bound = True
    bounds_weights = True
    guarantee = "uniformly ultimately bounded"
    source = "Narendra & Annaswamy 1987 (e-mod); Lewis, Yesildirek & Liu 1996; Lewis et al. 1999"

    def peak(self, a: float, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
             w_bound: float = 0.0) -> float:
        # max over the set of |r| (c - a|r| - kappa (w - W_B/2)^2), at w = W_B/2, |r| = c/(2a)
        c = b + kappa * w_bound * w_bound / 4
        return c * c / (4 * a)

    def r_radius(self, a: Any, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
                 w_bound: float = 0.0, sqrt: Callable[[Any], Any] = math.sqrt) -> Any:
        return (b + kappa * w_bound * w_bound / 4) / a

    def w_radius(self, a: float, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
                 w_bound: float = 0.0, w_max: float = 0.0) -> float:
        return w_bound / 2 + math.sqrt(w_bound * w_bound / 4 + b / kappa)

    def gain_for_radius(self, b: float, R: float, *, sigma: float = 0.0, kappa: float = 0.0,
                        w_bound: float = 0.0) -> float:
        return (b + kappa * w_bound * w_bound / 4) / R

    def lyapunov_term(self, r_abs: Any, wt_dot_wh: Any, *, sigma: float = 0.0,
                      kappa: float = 0.0) -> Any:
        return kappa * r_abs * wt_dot_wh


class _Projection(LawKind):
    name = "projection"
    parameters = ("w_max",)
    uses_weight_bound = True
    projects = True
    guarantee = "uniformly ultimately bounded"
    source = "Ioannou & Sun 1996 ch. 8 (parameter projection onto ||W^|| <= M)"

    def w_radius(self, a: float, b: float, *, sigma: float = 0.0, kappa: float = 0.0,
                 w_bound: float = 0.0, w_max: float = 0.0) -> float:
        return w_max + w_bound


class _DeadZone(LawKind):
    name = "deadzone"
    has_dead_zone = True
    guarantee = "bounded, r ultimately in the dead zone"
    source = "Ioannou & Sun 1996 ch. 8 (dead zone); Lewis et al. 1999"

    def dead_zone_used(self, width_needed: float, dead_zone: float | None) -> float:
        return width_needed if dead_zone is None else dead_zone

    def claimed_r_radius(self, a: float, b: float, *, dead_zone: float | None = None,
                         sigma: float = 0.0, kappa: float = 0.0, w_bound: float = 0.0) -> float:
        base = b / a
        return max(self.dead_zone_used(base, dead_zone), base)


def _registry(*kinds: LawKind) -> dict[str, LawKind]:
    by_name = {k.name: k for k in kinds}
    if sorted(by_name) != sorted(LAW_NAMES) or len(by_name) != len(kinds):
        raise ImportError(f"weight laws {sorted(by_name)} do not match the names {LAW_NAMES}")
    return {name: by_name[name] for name in LAW_NAMES}


#: the named weight laws, in the order of :data:`LAW_NAMES` (CLI ``--law`` and
#: ``--online-law`` choices, recipe ``law``): name -> :class:`LawKind`
WEIGHT_LAWS: dict[str, LawKind] = _registry(LawKind(), _Sigma(), _Emod(), _Projection(), _DeadZone())


def law_kind(name: str, owner: str = "law_kind") -> LawKind:
    """The :class:`LawKind` of a law name.

    Parameters
    ----------
    name : str
        One of :data:`LAW_NAMES`.
    owner : str
        The function named in the error message.

    Returns
    -------
    LawKind

    Raises
    ------
    ParameterError
        For an unknown name.
    """
    if not isinstance(name, str) or name not in WEIGHT_LAWS:
        raise param_error(owner, "law", f"one of {LAW_NAMES}", name)
    return WEIGHT_LAWS[name]


@short_repr("adaptation_gain", "eta", "eta_max", "fraction")
@dataclass(frozen=True)
class LearningGain:
    """The adaptation gain a run used and the bound it was measured against.

    Attributes
    ----------
    adaptation_gain : float
        ``F`` (N m / rad for the FSNN law), the gain of ``W' = F phi r``.
    eta : float
        The equivalent delta-rule rate ``eta`` (see :mod:`~fsnn_toolbox.sim.laws`).
    eta_max : float
        ``2 / sup ||phi||^2``.
    fraction : float
        ``eta / eta_max``.
    learning_period : float
        ``T_learn``, s.
    bound_used : str
        A sentence naming the bound and the mapping.
    mapping : str
        How the continuous-time gain ``F`` was obtained, in words (printed by every run):
        from a delta-rule rate through ``T_learn`` (``F = eta / T_learn``, or
        ``F = eta (K_v + B) / T_learn``), or given directly.
    """

    adaptation_gain: float
    eta: float
    eta_max: float
    fraction: float
    learning_period: float
    bound_used: str
    mapping: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class WeightLaw:
    """Adaptation law parameters.

    Parameters
    ----------
    adaptation_gain : float, optional
        ``F`` given absolutely (exclusive with ``learning_rate_fraction``), in
        N m / rad per unit feature for the FSNN law (``W`` in N m, ``r`` in rad/s).
    learning_rate_fraction : float, optional
        ``F`` as this fraction of the maximum permissible gain (the paper: 0.25).
    learning_period : float, optional
        ``T_learn`` in s (default: the sample period when sampled, else the log interval).
    learning_map : {"per_sample", "closed_loop"}
        How ``F`` maps to a delta-rule rate (module docstring).
    sigma : float
        sigma-modification ``-sigma F W`` (units of ``phi r / W``: rad/s), >= 0.
    kappa : float
        e-modification ``-kappa F |r| W`` (dimensionless), >= 0.
    w_max : float
        Projection radius on ``||W||`` (0: none).
    dead_zone : float
        ``d0`` in rad/s: no adaptation while ``|r| < d0`` (0: none).
    regressor_gains : tuple of 3 floats
        ``Gamma = diag(gamma_J, gamma_B, gamma_F)`` of the regressor controller.
    """

    adaptation_gain: float | None = None
    learning_rate_fraction: float | None = None
    learning_period: float | None = None
    learning_map: str = "per_sample"
    sigma: float = 0.0
    kappa: float = 0.0
    w_max: float = 0.0
    dead_zone: float = 0.0
    regressor_gains: tuple[float, float, float] = field(default=(0.01, 0.1, 50.0))

    def __post_init__(self) -> None:
        o = "WeightLaw"
        if self.adaptation_gain is not None and self.learning_rate_fraction is not None:
            raise ConfigError("law: give adaptation_gain or learning_rate_fraction, not both")
        if self.adaptation_gain is not None and not (math.isfinite(self.adaptation_gain)
                                                     and self.adaptation_gain >= 0):
            raise param_error(o, "adaptation_gain", "a float in [0, inf)", self.adaptation_gain)
        if self.learning_rate_fraction is not None and not (0 <= self.learning_rate_fraction < 1e6):
            raise param_error(o, "learning_rate_fraction", "a float in [0, inf)", self.learning_rate_fraction)
        if self.learning_period is not None and not (self.learning_period > 0 and math.isfinite(self.learning_period)):
            raise param_error(o, "learning_period", "a float in (0, inf) (s)", self.learning_period)
        if self.learning_map not in LEARNING_MAPS:
            raise param_error(o, "learning_map", f"one of {list(LEARNING_MAPS)}", self.learning_map)
        for name in ("sigma", "kappa", "w_max", "dead_zone"):
            val = getattr(self, name)
            if not (math.isfinite(val) and val >= 0):
                raise param_error(o, name, "a float in [0, inf)", val)
        g = tuple(float(x) for x in self.regressor_gains)
        if len(g) != 3 or not all(math.isfinite(x) and x >= 0 for x in g):
            raise param_error(o, "regressor_gains", "3 floats in [0, inf)", self.regressor_gains)
        object.__setattr__(self, "regressor_gains", g)

    @property
    def kinds(self) -> list[str]:
        """Names of the robust modifications switched on, in :data:`LAW_NAMES` order
        (``["gradient"]`` when none is)."""
        kinds = [k for k, law in WEIGHT_LAWS.items()
                 if law.parameter is not None and getattr(self, law.parameter) > 0]
        return kinds or ["gradient"]

    @property
    def bound_law(self) -> str:
        """The law whose ultimate bound applies to this parameter set: projection, else
        sigma, else e-mod, else dead zone, else gradient (the first modification switched
        on in that order)."""
        for name in ("projection", "sigma", "emod", "deadzone"):
            par = WEIGHT_LAWS[name].parameter
            if par is not None and getattr(self, par) > 0:
                return name
        return "gradient"

    def resolve(self, sup_phi_norm_sq: float, learning_period: float, kv_plus_b: float) -> LearningGain:
        """The gain ``F`` and the bound statement.

        Parameters
        ----------
        sup_phi_norm_sq : float
            ``sup ||phi||^2`` of the basis.
        learning_period : float
            ``T_learn``, s.
        kv_plus_b : float
            ``K_v + B`` (N m s/rad), for ``learning_map = "closed_loop"``.

        Returns
        -------
        LearningGain
        """
        eta_max = delta_rule_bound(sup_phi_norm_sq)
        scale = learning_period if self.learning_map == "per_sample" else learning_period / kv_plus_b
        if self.learning_rate_fraction is not None:
            eta = self.learning_rate_fraction * eta_max
            f = eta / scale
        else:
            f = 1.0 if self.adaptation_gain is None else self.adaptation_gain
            eta = f * scale
        mapping = (f"eta = F T_learn, T_learn = {learning_period:g} s" if self.learning_map == "per_sample"
                   else f"eta = F T_learn / (K_v + B), T_learn = {learning_period:g} s, "
                        f"K_v + B = {kv_plus_b:g}")
        how = ("given as " + f"{self.learning_rate_fraction:g} of the maximum"
               if self.learning_rate_fraction is not None else "given absolutely")
        text = (f"eta_max_sample = 2 / sup||phi||^2 = 2 / {sup_phi_norm_sq:g} = {eta_max:.6g} "
                f"(structural, per sample); {mapping}; F {how}")
        if self.learning_rate_fraction is None:
            words = (f"F = {f:.6g} given directly (the continuous law W' = F phi r; the per-sample "
                     f"rate eta = {eta:.4g} at T_learn = {learning_period:g} s is for comparison only)")
        elif self.learning_map == "per_sample":
            words = (f"F = eta / T_learn = {eta:.4g} / {learning_period:g} s = {f:.6g}: the sampled "
                     f"delta rule W += eta phi r every T_learn (the paper's eq. 7 at its data interval), "
                     f"written as the continuous law W' = F phi r; in continuous time any F > 0 is "
                     f"Lyapunov-stable, so T_learn sets the learning speed, not a stability limit")
        else:
            words = (f"F = eta (K_v + B) / T_learn = {eta:.4g} x {kv_plus_b:g} / {learning_period:g} s = "
                     f"{f:.6g}: the delta rule on the friction error r (K_v + B) every T_learn")
        return LearningGain(float(f), float(eta), float(eta_max), float(eta / eta_max),
                            float(learning_period), text, words)

    def to_dict(self) -> dict[str, Any]:
        """Scenario-table form (unset options omitted)."""
        d: dict[str, Any] = {}
        for k, v in self.__dict__.items():
            if v is None:
                continue
            d[k] = list(v) if isinstance(v, tuple) else v
        return d
