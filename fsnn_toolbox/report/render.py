"""HTML (Jinja2, autoescaped) and PDF (WeasyPrint) output of a :class:`~.study.Study`, and
:func:`build_report`, which does recipe -> study -> figures -> files.

The HTML is one self-contained file: inline CSS and SVG, no script, no external reference.
The PDF is WeasyPrint's rendering of the same HTML (its ``@page`` rules).  Files are
written atomically (:mod:`fsnn_toolbox._files`).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._files import write_bytes_atomic, write_text_atomic
from ..errors import MissingExtraError, ParameterError
from .base import env

__all__ = ["render_html", "html_to_pdf", "build_report", "ReportOutput", "FORMATS",
           "default_out_dir", "PDF_INSTALL_HINT"]

FORMATS = ("html", "pdf")
PDF_INSTALL_HINT = "PDF output needs WeasyPrint: pip install 'fsnn_toolbox[pdf]'"


def render_html(study: Any, figures: Sequence[Any], *, inline_svg: bool = True) -> str:
    """The report as one self-contained HTML document.

    Parameters
    ----------
    study : Study
    figures : sequence of Figure
        From :func:`~fsnn_toolbox.report.figures.make_figures`.
    inline_svg : bool
        ``True``: figures as inline ``<svg>`` elements (the HTML file); ``False``: as
        ``<img>`` elements with ``data:image/svg+xml`` URIs, the same pictures, which
        WeasyPrint renders several times faster (no CSS cascade over every SVG node).

    Returns
    -------
    str
        The HTML.  Every string from the recipe or the data (titles, column names) is
        escaped; only the figures' SVG is inserted as markup.
    """
    from markupsafe import Markup

    from .base import figure_cells

    figs = figure_cells(figures, inline_svg=inline_svg)
    by_section: dict[str, list[Any]] = {}
    for f in figures:
        by_section.setdefault(f.section, []).append(figs[f.id])
    run_figs: dict[int, list[Any]] = {}
    for f in figures:
        if f.id.startswith("fig-run"):
            k = int(f.id[len("fig-run"):].split("-")[0]) - 1
            run_figs.setdefault(k, []).append(figs[f.id])
    # the sections' content was computed by the study and their figures drawn by
    # make_figures: here they are only rendered
    robustness = hunting = machine = None
    if study.robustness is not None:
        from .robustness import robustness_html

        summ = study.robustness[0]
        robustness = {"title": f"Robustness: sweep {summ.name}",  # escaped by its builder
                      "html": Markup(robustness_html(summ, by_section.get("robustness", [])))}
    if study.hunting is not None:
        from .hunting import hunting_html

        hunting = {"title": f"Hunting: {study.hunting.scenario.name}", "html": Markup(hunting_html(study.hunting, figs))}
    if study.machine is not None:
        from .machine import machine_html

        machine = {"title": study.machine.section["title"], "html": Markup(machine_html(study.machine, figs))}
    tmpl = env().get_template("report.html.j2")
    return str(tmpl.render(s=study, r=study.recipe, fig=figs, sections=by_section,
                           run_figs=run_figs, math=math, robustness=robustness, hunting=hunting,
                           machine=machine))


def html_to_pdf(html: str, *, base_url: str | None = None) -> bytes:
    """Render the report's HTML to PDF with WeasyPrint.

    Parameters
    ----------
    html : str
        The report's HTML (from :func:`render_html`).
    base_url : str, optional
        Base for relative URLs (the report has none; kept for custom templates).

    Returns
    -------
    bytes
        The PDF.

    Raises
    ------
    MissingExtraError
        WeasyPrint is not installed (the message gives the pip command).
    """
    weasyprint = _weasyprint()
    import logging

    # WeasyPrint logs CSS it ignores (screen-only rules) at warning level; keep stderr clean
    logging.getLogger("weasyprint").setLevel(logging.ERROR)
    logging.getLogger("fontTools").setLevel(logging.ERROR)
    return bytes(weasyprint.HTML(string=html, base_url=base_url).write_pdf())


def _weasyprint() -> Any:
    try:
        import weasyprint
    except (ImportError, OSError) as exc:  # OSError: Pango libraries missing
        raise MissingExtraError(f"{PDF_INSTALL_HINT} ({type(exc).__name__}: {exc})"
                                if not isinstance(exc, ModuleNotFoundError) else PDF_INSTALL_HINT) from None
    return weasyprint


def _prewarm(pdf: bool) -> None:
    """Import matplotlib's SVG machinery (and WeasyPrint) in a background thread while the
    study runs: the imports overlap the numba kernels, which release the GIL."""
    import threading

    def work() -> None:
        try:
            import matplotlib.backends.backend_svg  # noqa: F401
            import matplotlib.figure  # noqa: F401

            if pdf:
                import weasyprint  # noqa: F401
        except Exception:  # noqa: BLE001 - a missing extra is reported where it is used
            pass

    threading.Thread(target=work, name="fsnn-report-imports", daemon=True).start()


def default_out_dir(recipe_path: str | os.PathLike[str]) -> Path:
    """Where reports go without ``--out``: the ``out/`` folder next to the recipe
    (``reports/out/`` for the shipped recipes, whatever the working directory)."""
    return Path(recipe_path).resolve().parent / "out"


@dataclass
class ReportOutput:
    """What :func:`build_report` wrote.

    Attributes
    ----------
    html, pdf : Path or None
        The files written (None when not requested).
    study : Study
    figures : list of Figure
    seconds : dict
        Wall time per stage (``study``, ``figures``, ``html``, ``pdf``, ``total``), s.
    """

    html: Path | None
    pdf: Path | None
    study: Any
    figures: list[Any] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """What ``fsnn report --json`` prints."""
        return {
            "html": str(self.html) if self.html else None,
            "pdf": str(self.pdf) if self.pdf else None,
            "verdict": self.study.verdict,
            "checks": [r.to_dict() for r in self.study.verdict_rows],
            "seconds": self.seconds.get("total"),
            "timings": dict(self.seconds),
            "warnings": list(self.study.warnings),
        }


def build_report(
    recipe: str | os.PathLike[str],
    *,
    out_dir: str | os.PathLike[str] | None = None,
    formats: Sequence[str] = FORMATS,
    progress: Callable[[str], None] | None = None,
    command: str | None = None,
    sweep: str | os.PathLike[str] | None = None,
) -> ReportOutput:
    """Build a report from a recipe file: run the study, draw the figures, write the files.

    Parameters
    ----------
    recipe : path-like
        The recipe (TOML).
    out_dir : path-like, optional
        Output folder (created if missing); default :func:`default_out_dir`.
    formats : sequence of {"html", "pdf"}
        What to write: ``NAME.html`` and/or ``NAME.pdf``.
    progress : callable, optional
        Called with one line per finished section.
    command : str, optional
        The command line recorded in the report.
    sweep : path-like, optional
        A finished ``fsnn sweep`` folder whose robustness summary is added as a section
        (overrides the recipe's ``[robustness] sweep``).

    Returns
    -------
    ReportOutput

    Raises
    ------
    ConfigError
        A bad recipe (names the key).
    MissingExtraError
        ``pdf`` asked for without WeasyPrint (raised *after* the HTML was written).
    """
    from .figures import make_figures
    from .recipe import load_recipe
    from .study import run_study

    fm = [f.strip().lower() for f in formats]
    bad = [f for f in fm if f not in FORMATS]
    if bad or not fm:
        raise ParameterError(f"--format must be a comma-separated subset of {', '.join(FORMATS)}; "
                             f"got {','.join(formats)!r}")
    say = progress or (lambda _m: None)
    t0 = time.perf_counter()
    rec = load_recipe(recipe)
    if sweep is not None:
        import dataclasses

        folder = Path(sweep)
        if not (folder / "summary.json").is_file():
            raise ParameterError(f"--sweep {folder}: not a finished sweep folder (no summary.json); "
                                 "run fsnn sweep first")
        rec = dataclasses.replace(rec, robustness_sweep=folder)
    _prewarm("pdf" in fm)
    out = Path(out_dir) if out_dir is not None else default_out_dir(recipe)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {out}: exists and is not a folder")
    seconds: dict[str, float] = {}
    early: list[Any] = []
    drawn = [0.0]

    def fit_figures(partial: Any) -> None:
        # drawn while the closed loops run in the study's other threads
        t = time.perf_counter()
        early.extend(make_figures(partial, progress=say, parts=("data", "fit", "gains")))
        drawn[0] = time.perf_counter() - t

    study = run_study(rec, progress=say, command=command, on_fit=fit_figures)
    seconds["study"] = time.perf_counter() - t0 - drawn[0]
    t1 = time.perf_counter()
    figures = early + make_figures(study, progress=say, parts=("closed loop", "sections"))
    seconds["figures"] = time.perf_counter() - t1 + drawn[0]
    t1 = time.perf_counter()
    html = render_html(study, figures)
    seconds["html"] = time.perf_counter() - t1
    html_path = pdf_path = None
    pdf_bytes = None
    missing: MissingExtraError | None = None
    if "pdf" in fm:
        t1 = time.perf_counter()
        try:
            pdf_bytes = html_to_pdf(render_html(study, figures, inline_svg=False))
        except MissingExtraError as exc:
            missing = exc
        seconds["pdf"] = time.perf_counter() - t1
    # write only once everything rendered: a failing build leaves no new file behind
    if "html" in fm or missing is not None:
        html_path = out / f"{rec.name}.html"
        write_text_atomic(html_path, html)
        say(f"wrote {html_path} ({len(html.encode()) / 1e6:.2f} MB)")
    if pdf_bytes is not None:
        pdf_path = out / f"{rec.name}.pdf"
        write_bytes_atomic(pdf_path, pdf_bytes)
        say(f"wrote {pdf_path} ({len(pdf_bytes) / 1e6:.2f} MB)")
    seconds["total"] = time.perf_counter() - t0
    if missing is not None:
        raise missing
    return ReportOutput(html=html_path, pdf=pdf_path, study=study, figures=figures, seconds=seconds)
