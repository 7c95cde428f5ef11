"""Units from a log: column-name suffixes, the axis kind, and the units of coefficients.

A column's unit is read from the end of its name (``t_s`` -> ``s``, ``qm_m`` -> ``m``,
``omega_rad_s`` -> ``rad/s``, ``tau_Nm`` -> ``N m``); an explicit unit (``--unit COL=UNIT``,
a recipe's ``units`` table, ``load_log(units=...)``) always wins.  The axis is
*translational* when the position is in a length unit or the force in N, *rotational* when
the position is an angle or the torque in N m; when the log says nothing (or contradicts
itself) the axis is unknown and every unit printed from it is ``"unknown unit"``, never a
guessed one.

Recognised suffixes (case-sensitive, the longest match wins): ``_s``, ``_ms``, ``_m``,
``_mm``, ``_um``, ``_rad``, ``_deg``, ``_N``, ``_Nm``, ``_kN``, ``_V``, ``_A``, ``_W``,
``_kg``, ``_Hz``, and the compounds ``_m_s`` / ``_mps`` (m/s), ``_mm_s``, ``_rad_s``,
``_deg_s``, ``_rpm``, ``_m_s2`` (m/s^2), ``_mm_s2``, ``_rad_s2``, ``_deg_s2``.
"""

from __future__ import annotations

from collections.abc import Mapping

__all__ = [
    "UNKNOWN_UNIT",
    "AXIS_KINDS",
    "unit_from_name",
    "infer_units",
    "axis_kind",
    "axis_units",
    "ratio_unit",
    "show_unit",
    "translate_units",
    "TIME_UNITS",
    "time_scale",
]

#: what is printed when a unit is not known
UNKNOWN_UNIT = "unknown unit"
#: the two kinds of axis
AXIS_KINDS = ("translational", "rotational")

# suffix (without the leading underscore) -> unit; longest first when matching
_SUFFIXES: dict[str, str] = {
    "m_s2": "m/s^2", "mm_s2": "mm/s^2", "rad_s2": "rad/s^2", "deg_s2": "deg/s^2",
    "m_s": "m/s", "mps": "m/s", "mm_s": "mm/s", "rad_s": "rad/s", "deg_s": "deg/s", "rpm": "rpm",
    "Nm": "N m", "kN": "kN", "N": "N", "s": "s", "ms": "ms", "m": "m", "mm": "mm", "um": "um",
    "rad": "rad", "deg": "deg", "V": "V", "A": "A", "W": "W", "kg": "kg", "Hz": "Hz",
}
_ORDER = sorted(_SUFFIXES, key=len, reverse=True)

_LENGTH = {"m", "mm", "um"}
_ANGLE = {"rad", "deg"}
_FORCE = {"N", "kN"}
_TORQUE = {"N m", "Nm", "kN m"}

# known ratios: (numerator, denominator) -> unit
_RATIOS: dict[tuple[str, str], str] = {
    ("N", "m/s^2"): "kg", ("N m", "rad/s^2"): "kg m^2",
    ("N", "m/s"): "N s/m", ("N m", "rad/s"): "N m s/rad",
    ("N", "m"): "N/m", ("N m", "rad"): "N m/rad",
}


#: seconds per unit of a time column
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9,
                                "min": 60.0, "h": 3600.0}


def time_scale(unit: str) -> float:
    """Seconds per unit of a time column: ``'ms'`` gives 1e-3; ``''`` or a unit that is not
    a time unit gives 1 (the column is taken as seconds).

    Parameters
    ----------
    unit : str
        The column's unit (from its name's suffix or given explicitly).

    Returns
    -------
    float

    Examples
    --------
    >>> time_scale("ms"), time_scale("s"), time_scale("")
    (0.001, 1.0, 1.0)
    """
    return TIME_UNITS.get(unit, 1.0)


def unit_from_name(name: str) -> str:
    """The unit a column name's suffix gives, ``''`` when it gives none.

    Parameters
    ----------
    name : str
        Column name, e.g. ``"qm_m"`` or ``"omega_rad_s"``.

    Returns
    -------
    str
        ``"m"``, ``"rad/s"``, ... or ``''``.

    Examples
    --------
    >>> unit_from_name("omega_rad_s"), unit_from_name("tau_Nm"), unit_from_name("velocity")
    ('rad/s', 'N m', '')
    """
    for suf in _ORDER:
        tail = "_" + suf
        if name.endswith(tail) and len(name) > len(tail):
            return _SUFFIXES[suf]
    return ""


def infer_units(columns: list[str] | tuple[str, ...], explicit: Mapping[str, str] | None = None) -> dict[str, str]:
    """Unit of every column: the explicit one when given, else the name's suffix.

    Parameters
    ----------
    columns : sequence of str
        Column names.
    explicit : mapping, optional
        Column -> unit given by the user (wins over the suffix).

    Returns
    -------
    dict
        Column -> unit (``''`` when unknown).
    """
    given = dict(explicit or {})
    return {c: given[c] if c in given else unit_from_name(c) for c in columns}


def _kind_of(unit: str) -> str | None:
    u = unit.strip()
    if u in _LENGTH or u.split("/")[0] in _LENGTH:
        return "translational"
    if u in _ANGLE or u.split("/")[0] in _ANGLE or u == "rpm":
        return "rotational"
    if u in _FORCE:
        return "translational"
    if u in _TORQUE:
        return "rotational"
    return None


def axis_kind(units: Mapping[str, str], *columns: str | None) -> str | None:
    """The axis kind the units of ``columns`` agree on (position, velocity, force...).

    Parameters
    ----------
    units : mapping
        Column -> unit.
    *columns : str or None
        The columns to look at (``None`` entries are skipped).

    Returns
    -------
    str or None
        ``"translational"``, ``"rotational"``, or None when none of them says or they
        contradict each other.

    Examples
    --------
    >>> axis_kind({"qm_m": "m", "force_N": "N"}, "qm_m", "force_N")
    'translational'
    >>> axis_kind({"q": "rad", "f": "N"}, "q", "f") is None
    True
    """
    kinds = {k for c in columns if c is not None for k in [_kind_of(units.get(c, ""))] if k}
    return kinds.pop() if len(kinds) == 1 else None


def axis_units(axis: str | None) -> dict[str, str]:
    """SI units of an axis's quantities (``''`` for each when the axis is unknown).

    Parameters
    ----------
    axis : {"translational", "rotational"} or None
        The axis kind.

    Returns
    -------
    dict
        Keys ``position``, ``velocity``, ``acceleration``, ``force``, ``inertia``,
        ``damping``, ``stiffness``, ``adaptation_gain``.
    """
    if axis == "translational":
        return {"position": "m", "velocity": "m/s", "acceleration": "m/s^2", "force": "N",
                "inertia": "kg", "damping": "N s/m", "stiffness": "N/m", "adaptation_gain": "N"}
    if axis == "rotational":
        return {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s^2", "force": "N m",
                "inertia": "kg m^2", "damping": "N m s/rad", "stiffness": "N m/rad",
                "adaptation_gain": "N m"}
    if axis is not None:
        raise ValueError(f"axis must be one of {AXIS_KINDS} or None, got {axis!r}")
    return dict.fromkeys(("position", "velocity", "acceleration", "force", "inertia", "damping",
                          "stiffness", "adaptation_gain"), "")


def ratio_unit(numerator: str, denominator: str) -> str:
    """Unit of a coefficient ``numerator / denominator`` (``''`` when either is unknown).

    Parameters
    ----------
    numerator, denominator : str
        Units, e.g. the target's ``"N"`` and the regressor's ``"m/s^2"``.

    Returns
    -------
    str
        ``"kg"``, ``"N s/m"``, ``"kg m^2"``, ..., or the literal ratio ``"V/(m/s^2)"``.
    """
    if not numerator or not denominator:
        return ""
    n = "N m" if numerator == "Nm" else numerator
    if (n, denominator) in _RATIOS:
        return _RATIOS[(n, denominator)]
    d = f"({denominator})" if any(ch in denominator for ch in "/ ") else denominator
    return f"{n}/{d}"


def show_unit(unit: str | None) -> str:
    """A unit for printing: the unit itself, or ``"unknown unit"``.

    Parameters
    ----------
    unit : str or None
        The unit (``''`` or None when unknown).

    Returns
    -------
    str
    """
    return unit if unit else UNKNOWN_UNIT


# rotational SI units as the design stage writes them -> translational (longest first)
_ROT_TO_TRANS = (("kg m^2", "kg"), ("N m s/rad", "N s/m"), ("N m/rad", "N/m"), ("rad/s^2", "m/s^2"),
                 ("rad/s", "m/s"), ("s/rad", "s/m"), ("N m", "N"), ("mrad", "mm"), ("rad", "m"))


def translate_units(text: str, axis: str | None) -> str:
    """Rewrite the rotational units in ``text`` (what the design stage prints) for ``axis``.

    ``rotational``: unchanged; ``translational``: ``kg m^2 -> kg``, ``N m s/rad -> N s/m``,
    ``N m -> N``, ``rad -> m`` ...; None: every such unit becomes ``"unknown unit"``.

    Parameters
    ----------
    text : str
        Text with rotational SI units.
    axis : {"translational", "rotational"} or None
        The axis kind.

    Returns
    -------
    str

    Examples
    --------
    >>> translate_units("J = 2 kg m^2, K_v = 50 N m s/rad, |e| <= 0.1 rad", "translational")
    'J = 2 kg, K_v = 50 N s/m, |e| <= 0.1 m'
    """
    import re

    if axis == "rotational":
        return text
    if axis not in (None, "translational"):
        raise ValueError(f"axis must be one of {AXIS_KINDS} or None, got {axis!r}")
    pattern = re.compile(r"(?<![A-Za-z])(" + "|".join(re.escape(r) for r, _ in _ROT_TO_TRANS) + r")(?![A-Za-z^/])")
    table = dict(_ROT_TO_TRANS)

    def sub(m: re.Match[str]) -> str:
        return table[m.group(1)] if axis == "translational" else UNKNOWN_UNIT

    return pattern.sub(sub, text)
