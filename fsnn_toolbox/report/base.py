"""What every report section shares: the figure record and its SVG rendering, the
matplotlib style, envelope decimation for plotting, the Jinja2 environment and the number
formats of the tables.

Every module of the report that draws or renders imports its helpers from here, and this
module imports no other module of the report but :mod:`.notes` (a leaf): the report's
modules form no import circle (``tests/test_report_layers.py`` fails on one, and on a
private name imported from another report module).

Figures are matplotlib ``Figure`` objects (no pyplot) rendered to SVG strings.  Text stays
text (``svg.fonttype = 'none'``, DejaVu Sans), so it is sharp, searchable and small; dense
point clouds are rasterised inside the SVG.  Every element id is prefixed with the figure's
id, so several SVGs can live in one HTML page.  Strings from user files (column names) are
passed through :func:`plain` so matplotlib never reads them as mathtext; matplotlib's SVG
writer escapes them as XML text.
"""

from __future__ import annotations

import functools
import io
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Figure", "MAX_POINTS", "COLORS", "rc", "plain", "svg_from_figure", "decimate", "thin",
           "env", "render_fragment", "figure_cells", "fmt", "fmt_text"]

#: longest line drawn (points); longer signals are decimated by an envelope (min/max)
MAX_POINTS = 2400
_RC = {
    "svg.fonttype": "none",
    "svg.hashsalt": "fsnn-report",
    "font.family": "DejaVu Sans",
    "font.size": 8.5,
    "axes.titlesize": 9,
    "axes.labelsize": 8.5,
    "legend.fontsize": 7.5,
    "xtick.labelsize": 7.5,
    "ytick.labelsize": 7.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.0,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "path.simplify": True,
    "path.simplify_threshold": 0.5,
    "axes.prop_cycle": None,  # set in rc()
}
#: the report's line colours, in order
COLORS = ["#1f5fa8", "#d1495b", "#2a9d8f", "#e9a03b", "#6a4c93", "#555555", "#8ab17d"]


@dataclass(frozen=True)
class Figure:
    """One rendered figure.

    Attributes
    ----------
    id : str
        HTML id (``fig-...``), unique in the report.
    section : str
        Section it belongs to (``data``, ``fit``, ``gains``, ``closed_loop``, ``hunting``,
        ``machine``, ``robustness``).
    caption : str
        Plain text (escaped by the template).
    svg : str
        The ``<svg>`` element.
    """

    id: str
    section: str
    caption: str
    svg: str


def rc() -> dict[str, Any]:
    """The report's matplotlib style (``matplotlib.rc_context(rc())``)."""
    from cycler import cycler

    out = dict(_RC)
    out["axes.prop_cycle"] = cycler(color=COLORS)
    return out


def plain(text: str) -> str:
    """A user string safe from mathtext (``$`` escaped).

    Parameters
    ----------
    text : str

    Returns
    -------
    str
    """
    return str(text).replace("$", r"\$")


_ID_RE = re.compile(r'\bid="([^"]+)"')


def svg_from_figure(fig: Any, fig_id: str, title: str) -> str:
    """Render a matplotlib Figure to an ``<svg>`` element string with ids prefixed by
    ``fig_id``, an accessible title, and the XML prologue removed.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    fig_id : str
        The figure's HTML id (prefix of every id inside).
    title : str
        The accessible label (escaped here).

    Returns
    -------
    str
    """
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None}, dpi=110)
    s = buf.getvalue()
    s = s[s.index("<svg"):]
    ids = set(_ID_RE.findall(s))
    s = _ID_RE.sub(lambda m: f'id="{fig_id}-{m.group(1)}"', s)
    s = re.sub(r"url\(#([^)]+)\)", lambda m: f"url(#{fig_id}-{m.group(1)})"
               if m.group(1) in ids else m.group(0), s)
    s = re.sub(r'href="#([^"]+)"', lambda m: f'href="#{fig_id}-{m.group(1)}"'
               if m.group(1) in ids else m.group(0), s)
    from markupsafe import escape

    s = s.replace("<svg ", f'<svg class="plot" role="img" aria-label="{escape(title)}" ', 1)
    return s


def decimate(x: np.ndarray, *ys: np.ndarray, n: int = MAX_POINTS) -> tuple[np.ndarray, ...]:
    """Envelope decimation for plotting: keep, per bucket, the first sample and the min and
    max of the first signal (so spikes and jumps survive).

    Parameters
    ----------
    x : ndarray
        The abscissa (time), increasing.
    *ys : ndarray
        Signals on ``x``; the envelope is taken of the first (of ``x`` without any).
    n : int
        About this many points are kept (``n // 3`` buckets of three, plus the last).

    Returns
    -------
    tuple of ndarray
        ``x`` and each ``y`` at the kept samples (unchanged when ``x.size <= n``).
    """
    m = x.size
    if m <= n:
        return (x, *ys)
    y0 = ys[0] if ys else x
    nb = max(n // 3, 1)
    size = -(-m // nb)
    pad = nb * size - m
    yy = np.concatenate([y0, np.full(pad, y0[-1])]).reshape(nb, size)
    base = np.arange(nb) * size
    idx = np.concatenate([base, base + np.argmin(yy, axis=1), base + np.argmax(yy, axis=1), [m - 1]])
    idx = np.unique(np.minimum(idx, m - 1))
    return (x[idx], *(y[idx] for y in ys))


def thin(n: int, limit: int = 6000) -> np.ndarray:
    """Indices of at most ``limit`` evenly spread samples (scatter plots).

    Parameters
    ----------
    n : int
        Number of samples.
    limit : int

    Returns
    -------
    ndarray of int
    """
    if n <= limit:
        return np.arange(n)
    return np.linspace(0, n - 1, limit).astype(int)


# ------------------------------------------------------------------------- rendering
def figure_cells(figures: Any, *, inline_svg: bool = True) -> dict[str, dict[str, Any]]:
    """What a template shows of each figure: ``id -> {"id", "caption", "section", "svg"}``.

    Parameters
    ----------
    figures : iterable of Figure
    inline_svg : bool
        ``True``: ``svg`` is the inline ``<svg>`` element (the HTML file); ``False``: an
        ``<img>`` element with a ``data:image/svg+xml`` URI, the same picture, which
        WeasyPrint renders several times faster (no CSS cascade over every SVG node).

    Returns
    -------
    dict
        In the figures' order; ``svg`` is ``Markup`` (the only markup inserted unescaped).
    """
    import base64

    from markupsafe import Markup, escape

    def body(f: Figure) -> Markup:
        if inline_svg:
            return Markup(f.svg)
        data = base64.b64encode(f.svg.encode("utf-8")).decode("ascii")
        return Markup(f'<img class="plot" alt="{escape(f.caption)}" src="data:image/svg+xml;base64,{data}">')

    return {f.id: {"id": f.id, "caption": f.caption, "svg": body(f), "section": f.section} for f in figures}


def fmt(x: Any, digits: int = 4) -> str:
    """A number for a table: ``digits`` significant figures, ``–`` for NaN/None, ``∞``.

    Parameters
    ----------
    x : Any
    digits : int

    Returns
    -------
    str
    """
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, np.integer):
        return str(int(x))
    if isinstance(x, int):
        return str(x)
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(v):
        return "–"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    return f"{v:.{digits}g}".replace("-", "−")


def fmt_text(x: Any, nd: int = 4) -> str:
    """A value in a section's prose or table as Python prints it: ``nd`` significant figures
    for a float (ASCII minus, ``nan`` as is), ``–`` for None, yes/no for a bool.

    Parameters
    ----------
    x : Any
    nd : int

    Returns
    -------
    str
    """
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.{nd}g}"
    return str(x)


@functools.lru_cache(maxsize=1)
def env() -> Any:
    """The report's Jinja2 environment (autoescaped, strict, the package's templates;
    filters ``unit``, ``num`` (:func:`fmt`), ``fit_note`` and ``count_line``)."""
    import jinja2

    from ..data.units import show_unit
    from .notes import fit_note
    from .verdict import count_line

    e = jinja2.Environment(
        loader=jinja2.PackageLoader("fsnn_toolbox.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    e.filters["unit"] = show_unit  # '' -> "unknown unit", never a guessed one
    e.filters["num"] = fmt
    e.filters["fit_note"] = fit_note
    e.filters["count_line"] = count_line  # "18 of 18 checks passed, 1 not judged"
    return e


def render_fragment(template: str, **context: Any) -> str:
    """A section's HTML from its template (autoescaped; mark SVG with ``Markup``).

    Parameters
    ----------
    template : str
        The template's file name in ``report/templates``.
    **context
        The template's variables.

    Returns
    -------
    str
    """
    return str(env().get_template(template).render(**context))

