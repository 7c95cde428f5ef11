"""Data stage: CSV logs -> validated :class:`Dataset` with derived velocity and acceleration.

Importing this package imports numpy; pandas and scipy are imported when a log is loaded.
See :mod:`fsnn_toolbox.data.loader` for what is cleaned and what is refused.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_face

if TYPE_CHECKING:
    from .dataset import SPEC_KEYS, Dataset
    from .derive import default_cutoff, default_edge, derive_signals, sampling_frequency
    from .loader import (
        DERIVED_NAMES,
        UNIFORM_TOLERANCE,
        NonUniformSamplingWarning,
        load_log,
        read_header,
    )
    from .rows import TruncatedRowWarning, complete_rows, field_counts
    from .stick import MIN_STUCK_S, StaticBand, StickEvents, static_band_from_events, stick_events
    from .transitions import STICK_FRACTION, Transitions, exclude_transitions, find_transitions
    from .units import UNKNOWN_UNIT, axis_kind, axis_units, infer_units, ratio_unit, show_unit, unit_from_name
    from .writer import write_log

__all__ = [
    "Dataset",
    "load_log",
    "read_header",
    "write_log",
    "derive_signals",
    "default_edge",
    "default_cutoff",
    "sampling_frequency",
    "NonUniformSamplingWarning",
    "TruncatedRowWarning",
    "complete_rows",
    "field_counts",
    "DERIVED_NAMES",
    "UNIFORM_TOLERANCE",
    "SPEC_KEYS",
    "Transitions",
    "find_transitions",
    "exclude_transitions",
    "STICK_FRACTION",
    "StickEvents",
    "StaticBand",
    "stick_events",
    "static_band_from_events",
    "MIN_STUCK_S",
    "UNKNOWN_UNIT",
    "unit_from_name",
    "infer_units",
    "axis_kind",
    "axis_units",
    "ratio_unit",
    "show_unit",
]

__getattr__, __dir__ = lazy_face(__name__, __file__)
