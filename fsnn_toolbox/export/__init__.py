"""export stage: a fitted FSNN compensator, or a scenario's PD + FSNN control law, as
dependency-free C (header + source), with the tools to compile, measure and verify it.

The stage comes after sim (it reads model files and scenarios); it needs a C compiler
only to compile and verify, not to generate.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_face

if TYPE_CHECKING:
    from .build import (
        STRICT_FLAGS,
        ControllerLibrary,
        VerifyResult,
        compile_object,
        compile_shared,
        find_c_compiler,
        load_controller_library,
        load_model_library,
        object_sizes,
        relative_difference,
        sample_inputs,
        verify_model_export,
    )
    from .ccode import (
        ONLINE_LAWS,
        SUPPORTED_CONTROLLERS,
        ExportResult,
        export_c,
        export_controller_c,
        feature_flops,
        weight_law_for,
    )

__all__ = [
    "ExportResult",
    "export_c",
    "export_controller_c",
    "weight_law_for",
    "feature_flops",
    "ONLINE_LAWS",
    "SUPPORTED_CONTROLLERS",
    "STRICT_FLAGS",
    "VerifyResult",
    "ControllerLibrary",
    "load_controller_library",
    "compile_object",
    "compile_shared",
    "find_c_compiler",
    "load_model_library",
    "object_sizes",
    "relative_difference",
    "sample_inputs",
    "verify_model_export",
]

__getattr__, __dir__ = lazy_face(__name__, __file__)
