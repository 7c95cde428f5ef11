"""Report stage: study recipes (TOML) -> :class:`Study` -> figures -> one self-contained HTML
file and its PDF (``fsnn report``).

matplotlib, Jinja2 and WeasyPrint are imported only when a report is built.

Examples
--------
>>> from fsnn_toolbox.report import build_report            # doctest: +SKIP
>>> out = build_report("reports/brake_wheel.toml")          # doctest: +SKIP
>>> out.html, out.pdf, out.study.verdict                    # doctest: +SKIP
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_face

if TYPE_CHECKING:
    from .base import Figure
    from .figures import make_figures
    from .recipe import (
        BASELINE_MODELS,
        ChecksSpec,
        ClosedLoopSpec,
        DataSpec,
        FitSpec,
        Recipe,
        RunSpec,
        load_recipe,
        recipe_from_dict,
    )
    from .render import (
        FORMATS,
        PDF_INSTALL_HINT,
        ReportOutput,
        build_report,
        default_out_dir,
        html_to_pdf,
        render_html,
    )
    from .study import Baseline, FitPart, RunPart, Study, VerdictRow, run_study

__all__ = [
    "Recipe", "DataSpec", "FitSpec", "ChecksSpec", "RunSpec", "ClosedLoopSpec", "BASELINE_MODELS",
    "load_recipe", "recipe_from_dict", "Study", "FitPart", "Baseline", "RunPart", "VerdictRow",
    "run_study", "make_figures", "Figure", "render_html", "html_to_pdf", "build_report",
    "ReportOutput", "default_out_dir", "FORMATS", "PDF_INSTALL_HINT",
]

__getattr__, __dir__ = lazy_face(__name__, __file__)
