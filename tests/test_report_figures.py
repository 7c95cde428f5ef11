"""Report figures: legends off the data, a readable residual distribution, optimiser notes
in words, and no nearly empty PDF pages."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.report import figures as F
from fsnn_toolbox.report.notes import fit_note


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The quick test report (HTML + PDF), with every matplotlib figure kept for inspection."""
    from fsnn_toolbox.report import build_report
    from tests.test_report_build import QUICK

    kept: list = []
    real = F.svg_from_figure

    def keep(fig, fig_id, title):
        fig.canvas.draw() if hasattr(fig.canvas, "draw") else None
        kept.append((fig_id, fig))
        return real(fig, fig_id, title)

    F.svg_from_figure = keep
    try:
        folder = tmp_path_factory.mktemp("figs")
        (folder / "quick.toml").write_text(QUICK, encoding="utf-8")
        formats = ("html", "pdf") if _has_weasyprint() else ("html",)
        out = build_report(folder / "quick.toml", out_dir=folder / "out", formats=formats)
    finally:
        F.svg_from_figure = real
    return out, kept


def _has_weasyprint() -> bool:
    try:
        import weasyprint  # noqa: F401
    except (ImportError, OSError):
        return False
    return True


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.mark.slow
def test_no_legend_covers_any_axes(built):
    _, kept = built
    n_legends = 0
    for fig_id, fig in kept:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
        renderer = fig.canvas.get_renderer()
        axes = fig.get_axes()
        for ax in axes:
            leg = ax.get_legend()
            if leg is None:
                continue
            n_legends += 1
            box = leg.get_window_extent(renderer)
            for other in axes:
                assert not _overlaps(box, other.get_window_extent(renderer)), (fig_id, ax.get_title())
            title = ax.title.get_window_extent(renderer)
            if ax.get_title():
                assert not _overlaps(box, title), (fig_id, "legend on the title")
            assert box.x0 >= -1 and box.y1 <= fig.bbox.y1 + 1, (fig_id, "legend outside the figure")
    assert n_legends >= 8


def test_the_overlap_check_can_fail():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], label="line")
    leg = ax.legend(loc="upper left")  # matplotlib's default place: inside the axes
    r = fig.canvas.get_renderer()
    assert _overlaps(leg.get_window_extent(r), ax.get_window_extent(r))


def test_normal_probability_plot_is_straight_for_gaussian_and_bent_for_heavy_tails():
    rng = np.random.default_rng(0)
    z, v, (zl, yl) = F.normal_probability(rng.normal(2.0, 0.5, 20000))
    assert z.size == v.size <= 600 and np.all(np.diff(v) >= 0)
    slope = (yl[1] - yl[0]) / (zl[1] - zl[0])
    assert slope == pytest.approx(0.5, rel=0.05)
    line = yl[0] + (z - zl[0]) * slope
    assert np.max(np.abs(v - line)[50:-50]) < 0.05  # on the line
    # the brake wheel's kind of residuals: mostly tiny, a few large (what a 60-bin
    # histogram showed as one spike): the plot bends far away from the line at the ends
    heavy = np.r_[rng.normal(0, 0.01, 19000), rng.normal(0, 1.0, 1000)]
    z, v, (zl, yl) = F.normal_probability(heavy)
    line = yl[0] + (z - zl[0]) * (yl[1] - yl[0]) / (zl[1] - zl[0])
    assert np.max(np.abs(v - line)) > 20 * np.std(heavy[:19000])


def test_residual_figure_is_a_probability_plot(built):
    out, kept = built
    fig = dict(kept)["fig-fit-residuals"]
    titles = [ax.get_title() for ax in fig.get_axes()]
    assert "normal probability" in titles
    assert "normal probability plot" in next(f.caption for f in out.figures if f.id == "fig-fit-residuals")


@pytest.mark.parametrize("message, words", [
    ("`ftol` termination condition is satisfied.", "converged: the error stopped decreasing"),
    ("`xtol` termination condition is satisfied.", "converged: the parameters stopped changing"),
    ("`gtol` termination condition is satisfied.", "converged: no direction improves the fit any more"),
    ("Both `ftol` and `xtol` termination conditions are satisfied.",
     "converged: the error and the parameters stopped changing"),
    ("The maximum number of function evaluations is exceeded.",
     "not converged: stopped at the evaluation limit; the parameters may be off"),
    ("fit failed: `x0` is infeasible.", "not fitted: the starting values break the parameter bounds"),
    ("something `new`", "something new"),
    ("", ""),
])
def test_fit_notes_in_words(message, words):
    assert fit_note(message) == words


def test_report_notes_column_has_no_raw_scipy_messages(built):
    out, _ = built
    html = Path(out.html).read_text(encoding="utf-8")
    assert "termination condition" not in html and "`" not in html.split("<main", 1)[-1].split("</main>")[0]
    assert "converged: " in html


def _ink_fraction(png: Path) -> float:
    """Share of the page's printable height (without the footer) that holds anything."""
    from PIL import Image

    with Image.open(png) as im:
        g = np.asarray(im.convert("L"), dtype=int)
    h = g.shape[0]
    body = g[int(0.04 * h): int(0.93 * h)]  # above the running footer
    rows = np.flatnonzero((body < 200).any(axis=1))
    return 0.0 if rows.size == 0 else (rows[-1] - rows[0] + 1) / body.shape[0]


@pytest.mark.browser
def test_no_nearly_empty_pdf_pages(built, tmp_path):
    out, _ = built
    if out.pdf is None:
        pytest.skip("no WeasyPrint")
    exe = shutil.which("pdftoppm")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("pdftoppm is required in CI")
        pytest.skip("pdftoppm not installed")
    subprocess.run([exe, "-r", "30", "-png", str(out.pdf), str(tmp_path / "p")], check=True, timeout=120)
    pages = sorted(tmp_path.glob("p-*.png"))
    assert len(pages) >= 3
    fill = [_ink_fraction(p) for p in pages]
    # every page but the last is at least 45 % used; the first page starts the data section
    assert all(f >= 0.45 for f in fill[:-1]), [round(f, 2) for f in fill]


def test_ink_fraction_says_no_on_an_empty_page(tmp_path):
    from PIL import Image

    im = Image.new("L", (200, 300), 255)
    im.paste(0, (20, 20, 180, 60))  # a heading and nothing else
    im.save(tmp_path / "p.png")
    assert _ink_fraction(tmp_path / "p.png") < 0.2
