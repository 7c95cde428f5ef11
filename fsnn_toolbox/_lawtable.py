"""The names of the weight laws and the :class:`~fsnn_toolbox.sim.WeightLaw` parameter that
switches each on: the one list, standard library only, so that the CLI's ``--law`` and
``--online-law`` choices need no import of the sim stage (``fsnn --help`` starts fast).

The laws themselves (their bounds, ``eta_max``, the term each adds to ``L'``) are the
:class:`~fsnn_toolbox.sim.laws.LawKind` registry :data:`fsnn_toolbox.sim.laws.WEIGHT_LAWS`,
which has one entry per name here, in this order.
"""

from __future__ import annotations

__all__ = ["LAW_PARAMETERS", "LAW_NAMES"]

#: weight-law name -> the WeightLaw parameter that switches it on (None: plain eq. 28)
LAW_PARAMETERS: dict[str, str | None] = {
    "gradient": None,
    "sigma": "sigma",
    "emod": "kappa",
    "projection": "w_max",
    "deadzone": "dead_zone",
}
#: the weight-law names, in their documented order
LAW_NAMES: tuple[str, ...] = tuple(LAW_PARAMETERS)
