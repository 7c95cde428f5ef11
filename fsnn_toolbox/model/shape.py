"""Physically shaped friction fits: shape constraints on an FSNN and the QP that fits under them.

A Fourier series left free spends its harmonics where the data is dense, rings at the jump
and can produce friction that feeds energy in (a negative slope at a plateau speed makes an
open-loop plant run away).  The FSNN is linear in its weights ``w``, so on a velocity grid
``v_1 < ... < v_K`` spanning the basis domain every shape property is a linear inequality
``G w >= h`` (or equality ``E w = e``):

``dissipative``
    ``sign(v_k) f(v_k) >= 0`` for ``|v_k| >= stick_band`` (friction opposes motion).
``monotone_from = v_s``
    ``f(v_{k+1}) - f(v_k) >= 0`` on every grid interval with ``min |v| >= v_s`` on one side
    of zero: non-decreasing beyond the Stribeck velocity.
``max_negative_slope = s``
    ``(f(v_{k+1}) - f(v_k)) / (v_{k+1} - v_k) >= -s`` on the other intervals outside the stick
    band: a Stribeck dip is allowed, a runaway is not.
``edge_slope = c`` (over ``edge_fraction`` of the domain at each end)
    slope ``>= c`` where the data is sparse and the series would dip or wrap around.
``symmetry = "odd"``
    ``f(v) + f(-v) = 0`` on the grid (``"none"``: both directions independent).
``bias = False`` (default)
    the bias neuron's weight is 0 (a constant is no friction; ask for it with ``bias``).

Intervals that touch zero are left out of the slope rows: the jump neurons step there.
Least squares under these constraints, ``min ||y - X w||^2 + ridge ||w||^2 + w^T P w``
with ``P`` an optional smoothness penalty (the curve's second derivative, see
:func:`smoothness_penalty`), is a convex QP.  :func:`solve_shaped_lstsq` solves it with
CasADi's conic interface (qpOASES, an active-set solver CasADi ships; OSQP on request),
on the streamed normal equations, after the same symmetric equilibration as
:class:`~fsnn_toolbox.model.lstsq.NormalEquations`.  ``G`` may act on any subset of the
columns: other columns (a mass, rigid-body parameters of a robot arm) stay free.
:func:`project_weights` projects a weight vector onto the same polyhedron (the projected
delta rule).

Why CasADi rather than scipy (``benchmarks/bench_shape_qp.py``, the EMPS problem with 3001
rows): qpOASES solved 13 weights in 0.03 s and 23 in 0.55 s, exactly at the active set;
SciPy's SLSQP took 0.7 s and 8 s and missed the optimum at 23 weights; ``trust-constr`` had
not finished after 13 minutes; OSQP failed at 23 weights.  SciPy remains the independent check
in the tests.
"""

from __future__ import annotations

import contextlib
import math
import os
import time as _time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from .._repr import short_repr
from ..errors import ParameterError

__all__ = [
    "ShapeSpec",
    "ShapeConstraints",
    "ShapedInfo",
    "QP_SOLVERS",
    "shape_constraints",
    "smoothness_penalty",
    "solve_shaped_lstsq",
    "solve_shaped_normal",
    "project_weights",
    "curve_slopes",
]

#: CasADi conic solvers this module drives (both ship with CasADi's pip wheel)
QP_SOLVERS = ("qpoases", "osqp")
_SYMMETRY = ("none", "odd")
#: a preset name and the keys it sets
_PRESETS: dict[str, dict[str, Any]] = {
    "physical": {"dissipative": True, "monotone_from": 0.0},
}


@dataclass(frozen=True)
class ShapeSpec:
    """What shape the fitted friction curve ``f(v)`` must have.

    Parameters
    ----------
    dissipative : bool
        ``f(v) v >= 0`` for ``|v| >= stick_band``.
    stick_band : float
        Half-width (velocity unit) of the band around zero where no shape row applies.
    monotone_from : float, optional
        Non-decreasing for ``|v| >= monotone_from`` (the Stribeck velocity; 0: everywhere
        except across the jump at zero).
    max_negative_slope : float, optional
        Slope at least ``-max_negative_slope`` (force per velocity unit) outside the stick
        band where ``monotone_from`` does not apply: a bounded Stribeck dip.
    edge_slope : float, optional
        Minimum slope (force per velocity unit) over the outer ``edge_fraction`` of the domain
        on each side.
    edge_fraction : float
        See ``edge_slope``; in (0, 0.5].
    symmetry : {"none", "odd"}
        ``odd``: ``f(-v) = -f(v)``; ``none`` (also spelt ``independent``): each direction its own.
    bias : bool
        Keep the bias neuron free (default False: its weight is held at 0).
    grid : int
        Grid points over the domain (the constraints hold there; between them the curve is
        a band-limited series, so a dense grid bounds the violation).
    """

    dissipative: bool = False
    stick_band: float = 0.0
    monotone_from: float | None = None
    max_negative_slope: float | None = None
    edge_slope: float | None = None
    edge_fraction: float = 0.1
    symmetry: str = "none"
    bias: bool = False
    grid: int = 1001

    def __post_init__(self) -> None:
        own = "ShapeSpec"
        sym = "none" if self.symmetry == "independent" else self.symmetry
        if sym not in _SYMMETRY:
            raise ParameterError(f"{own}: 'symmetry' must be one of {_SYMMETRY + ('independent',)}, "
                                 f"got {self.symmetry!r}")
        object.__setattr__(self, "symmetry", sym)
        for name in ("stick_band", "monotone_from", "max_negative_slope"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and not isinstance(v, bool)
                                      and math.isfinite(v) and v >= 0):
                raise ParameterError(f"{own}: {name!r} must be a finite number >= 0, got {v!r}")
        if self.edge_slope is not None and not (isinstance(self.edge_slope, (int, float))
                                                and math.isfinite(self.edge_slope)):
            raise ParameterError(f"{own}: 'edge_slope' must be a finite number, got {self.edge_slope!r}")
        if not (isinstance(self.edge_fraction, (int, float)) and 0 < self.edge_fraction <= 0.5):
            raise ParameterError(f"{own}: 'edge_fraction' must be in (0, 0.5], got {self.edge_fraction!r}")
        if not (isinstance(self.grid, int) and not isinstance(self.grid, bool) and 11 <= self.grid <= 100_000):
            raise ParameterError(f"{own}: 'grid' must be an int in [11, 100000], got {self.grid!r}")
        for name in ("stick_band", "monotone_from", "max_negative_slope", "edge_slope", "edge_fraction"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, float(getattr(self, name)))
        for name in ("dissipative", "bias"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"{own}: {name!r} must be true or false, got {getattr(self, name)!r}")

    # ------------------------------------------------------------------ conversions
    @classmethod
    def coerce(cls, value: ShapeSpec | Mapping[str, Any] | str | None) -> ShapeSpec | None:
        """A spec from a :class:`ShapeSpec`, a dict (a model file's or a recipe's), a string
        (:meth:`parse`) or None.

        Parameters
        ----------
        value : ShapeSpec, dict, str or None

        Returns
        -------
        ShapeSpec or None
        """
        if value is None or isinstance(value, ShapeSpec):
            return value
        if isinstance(value, str):
            return cls.parse(value)
        if isinstance(value, Mapping):
            known = {f.name for f in fields(cls)}
            d = dict(value)
            preset = d.pop("preset", None)
            base: dict[str, Any] = dict(_PRESETS[preset]) if preset in _PRESETS else {}
            if preset is not None and preset not in _PRESETS:
                raise ParameterError(f"shape: unknown preset {preset!r} (known: {sorted(_PRESETS)})")
            bad = sorted(set(d) - known)
            if bad:
                raise ParameterError(f"shape: unknown key {bad[0]!r} (known: {sorted(known)})")
            return cls(**{**base, **d})
        raise ParameterError(f"shape must be a table, a string or None, got {type(value).__name__}")

    @classmethod
    def parse(cls, text: str) -> ShapeSpec:
        """Parse ``"dissipative,monotone_from=0.01,edge_slope=50,odd"``.

        Bare words: ``physical`` (dissipative and non-decreasing beyond 0), ``dissipative``,
        ``monotone`` (``monotone_from=0``), ``odd``, ``independent``, ``bias``; ``key=value``
        for the numbers (``-`` and ``_`` alike in keys).

        Parameters
        ----------
        text : str

        Returns
        -------
        ShapeSpec

        Examples
        --------
        >>> ShapeSpec.parse("dissipative,monotone-from=0.02,odd")
        ShapeSpec(dissipative=True, stick_band=0.0, monotone_from=0.02, max_negative_slope=None, \
edge_slope=None, edge_fraction=0.1, symmetry='odd', bias=False, grid=1001)
        """
        kw: dict[str, Any] = {}
        ints = {"grid"}
        floats = {"stick_band", "monotone_from", "max_negative_slope", "edge_slope", "edge_fraction"}
        for raw in text.split(","):
            tok = raw.strip().replace("-", "_")
            if not tok:
                continue
            if "=" in tok:
                k = tok.split("=", 1)[0].strip()
                v = raw.split("=", 1)[1].strip()  # the raw value: "-" is a sign, not a separator
                if k in ints:
                    try:
                        kw[k] = int(v)
                    except ValueError:
                        raise ParameterError(f"shape: {k}={v!r} is not an integer") from None
                elif k in floats:
                    try:
                        kw[k] = float(v)
                    except ValueError:
                        raise ParameterError(f"shape: {k}={v!r} is not a number") from None
                elif k == "symmetry":
                    kw[k] = v
                else:
                    raise ParameterError(f"shape: unknown key {k!r} in {text!r} (known: "
                                         f"{sorted(ints | floats | {'symmetry'})})")
            elif tok in _PRESETS:
                kw = {**_PRESETS[tok], **kw}
            elif tok in ("dissipative", "bias"):
                kw[tok] = True
            elif tok == "monotone":
                kw["monotone_from"] = 0.0
            elif tok in ("odd", "independent", "none"):
                kw["symmetry"] = tok
            else:
                raise ParameterError(f"shape: unknown word {tok!r} in {text!r} (known: physical, dissipative, "
                                     "monotone, odd, independent, bias, or key=value)")
        return cls(**kw)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (the ``estimator.shape`` block of a model file)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def describe(self) -> str:
        """One line: the constraints this spec asks for."""
        parts = []
        if self.dissipative:
            parts.append("dissipative")
        if self.monotone_from is not None:
            parts.append(f"non-decreasing for |v| >= {self.monotone_from:g}")
        if self.max_negative_slope is not None:
            parts.append(f"slope >= -{self.max_negative_slope:g}")
        if self.edge_slope is not None:
            parts.append(f"slope >= {self.edge_slope:g} over the outer {100 * self.edge_fraction:g} % at each edge")
        if self.symmetry == "odd":
            parts.append("odd")
        parts.append("bias free" if self.bias else "no bias")
        if self.stick_band:
            parts.append(f"outside |v| < {self.stick_band:g}")
        return ", ".join(parts) + f" (on {self.grid} grid points)"


@short_repr("n_rows", "n_equalities", "n_columns")
@dataclass(frozen=True)
class ShapeConstraints:
    """Linear constraints ``G w >= h`` and ``E w = e`` on a weight vector.

    Attributes
    ----------
    G : ndarray, shape (r, n_columns)
    h : ndarray, shape (r,)
    E : ndarray, shape (q, n_columns)
    e : ndarray, shape (q,)
    labels : tuple of str
        Which shape property each row of ``G`` encodes (``dissipative``, ``monotone``, ...).
    eq_labels : tuple of str
        The same for ``E`` (``odd``, ``no_bias``).
    grid : ndarray
        The velocity grid the rows were built on (empty for hand-built constraints).
    """

    G: np.ndarray
    h: np.ndarray
    E: np.ndarray
    e: np.ndarray
    labels: tuple[str, ...] = ()
    eq_labels: tuple[str, ...] = ()
    grid: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        G = np.atleast_2d(np.asarray(self.G, dtype=float))
        E = np.asarray(self.E, dtype=float).reshape(-1, G.shape[1])
        h = np.asarray(self.h, dtype=float).reshape(-1)
        e = np.asarray(self.e, dtype=float).reshape(-1)
        if h.shape[0] != G.shape[0] or e.shape[0] != E.shape[0]:
            raise ParameterError(f"constraints: G has {G.shape[0]} rows but h {h.shape[0]}; E has "
                                 f"{E.shape[0]} rows but e {e.shape[0]}")
        if not (np.all(np.isfinite(G)) and np.all(np.isfinite(h)) and np.all(np.isfinite(E))
                and np.all(np.isfinite(e))):
            raise ParameterError("constraints: G, h, E and e must be finite")
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "h", h)
        object.__setattr__(self, "E", E)
        object.__setattr__(self, "e", e)
        labels = tuple(self.labels) or ("inequality",) * G.shape[0]
        eq_labels = tuple(self.eq_labels) or ("equality",) * E.shape[0]
        if len(labels) != G.shape[0] or len(eq_labels) != E.shape[0]:
            raise ParameterError("constraints: one label per row of G and of E")
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "eq_labels", eq_labels)

    @classmethod
    def from_arrays(cls, G: Any, h: Any, E: Any = None, e: Any = None) -> ShapeConstraints:
        """Constraints from bare arrays (``E``, ``e`` optional).

        Parameters
        ----------
        G, h : array_like
            ``G w >= h``.
        E, e : array_like, optional
            ``E w = e``.

        Returns
        -------
        ShapeConstraints
        """
        G = np.atleast_2d(np.asarray(G, dtype=float))
        n = G.shape[1]
        E = np.zeros((0, n)) if E is None else np.atleast_2d(np.asarray(E, dtype=float))
        e = np.zeros(E.shape[0]) if e is None else np.asarray(e, dtype=float)
        return cls(G, np.asarray(h, dtype=float), E, e)

    @property
    def n_columns(self) -> int:
        """Columns (weights) the constraints act on."""
        return int(self.G.shape[1])

    @property
    def n_rows(self) -> int:
        """Inequality rows."""
        return int(self.G.shape[0])

    @property
    def n_equalities(self) -> int:
        """Equality rows."""
        return int(self.E.shape[0])

    def embed(self, n_columns: int, offset: int = 0) -> ShapeConstraints:
        """The same constraints on columns ``offset : offset + self.n_columns`` of a longer
        weight vector (the others free).

        Parameters
        ----------
        n_columns : int
            Length of the longer weight vector.
        offset : int
            Where this block's columns start.

        Returns
        -------
        ShapeConstraints
        """
        k = self.n_columns
        if offset < 0 or offset + k > n_columns:
            raise ParameterError(f"constraints on {k} columns do not fit at offset {offset} of {n_columns}")
        G = np.zeros((self.n_rows, n_columns))
        G[:, offset:offset + k] = self.G
        E = np.zeros((self.n_equalities, n_columns))
        E[:, offset:offset + k] = self.E
        return replace(self, G=G, E=E)

    def stack(self, other: ShapeConstraints) -> ShapeConstraints:
        """Both sets of rows (on the same columns), for example one block per robot joint.

        Parameters
        ----------
        other : ShapeConstraints

        Returns
        -------
        ShapeConstraints
        """
        if other.n_columns != self.n_columns:
            raise ParameterError(f"cannot stack constraints on {self.n_columns} and {other.n_columns} columns")
        return ShapeConstraints(np.vstack([self.G, other.G]), np.r_[self.h, other.h],
                                np.vstack([self.E, other.E]), np.r_[self.e, other.e],
                                self.labels + other.labels, self.eq_labels + other.eq_labels,
                                np.r_[self.grid, other.grid])

    def slack(self, w: np.ndarray) -> np.ndarray:
        """``G w - h`` (>= 0 where satisfied).

        Parameters
        ----------
        w : ndarray, shape (n_columns,)

        Returns
        -------
        ndarray, shape (n_rows,)
        """
        return self.G @ np.asarray(w, dtype=float) - self.h

    def active(self, w: np.ndarray, rtol: float = 1e-7) -> dict[str, int]:
        """Rows of each kind that hold with equality at ``w`` (within ``rtol`` of the rows' scale).

        Parameters
        ----------
        w : ndarray
        rtol : float

        Returns
        -------
        dict
            Label -> number of active rows, for the labels with at least one.
        """
        w = np.asarray(w, dtype=float)
        act = self.slack(w) <= rtol * self._scale(w)
        out: dict[str, int] = {}
        for lab, a in zip(self.labels, act):
            if a:
                out[lab] = out.get(lab, 0) + 1
        return out

    def violation(self, w: np.ndarray) -> float:
        """Largest violation, relative to ``max_i ||G_i|| ||w|| + max |h|`` (0 when feasible).

        Parameters
        ----------
        w : ndarray, shape (n_columns,)

        Returns
        -------
        float
        """
        w = np.asarray(w, dtype=float)
        scale = self._scale(w)
        v = 0.0
        if self.n_rows:
            v = max(v, float(np.max(-self.slack(w))) / scale)
        if self.n_equalities:
            v = max(v, float(np.max(np.abs(self.E @ w - self.e))) / scale)
        return max(v, 0.0)

    def _scale(self, w: np.ndarray) -> float:
        # one scale for all rows: the largest row norm times ||w|| plus the largest bound (a
        # row that is zero on the weights that carry the curve, like a slope row on the sign
        # neuron, is judged on the scale of the whole curve, not on its own tiny value)
        A = np.vstack([self.G, self.E])
        rn = float(np.max(np.linalg.norm(A, axis=1))) if A.size else 0.0
        b = np.abs(np.r_[self.h, self.e])
        s = rn * float(np.linalg.norm(w)) + (float(np.max(b)) if b.size else 0.0)
        return s if s > 0 else 1.0


def _check_one_input(basis: Any) -> tuple[float, float]:
    if basis.n_inputs != 1:
        raise ParameterError(
            f"shape constraints need a one-input basis (friction of the velocity); this one has "
            f"{basis.n_inputs} inputs {list(basis.input_names)}")
    return basis.domain[0]


def _grid(basis: Any, spec: ShapeSpec) -> np.ndarray:
    lo, hi = _check_one_input(basis)
    pts: list[np.ndarray] = [np.linspace(lo, hi, spec.grid), np.zeros(1)]
    for v in (spec.stick_band, spec.monotone_from):
        if v:
            pts.append(np.array([-v, v]))
    g: np.ndarray = np.unique(np.concatenate(pts))
    return g[(g >= lo) & (g <= hi)]


def shape_constraints(basis: Any, spec: ShapeSpec | Mapping[str, Any] | str, *,
                      n_linear: int = 0) -> ShapeConstraints:
    """The linear constraints of a shape spec on an FSNN's weights.

    Parameters
    ----------
    basis : FourierBasis
        A one-input basis (its jump neurons included: they are part of the curve).
    spec : ShapeSpec, dict or str
        See :class:`ShapeSpec`.
    n_linear : int
        Free columns after the basis neurons (the estimator's linear terms).

    Returns
    -------
    ShapeConstraints
        On ``basis.n_neurons + n_linear`` columns.

    Examples
    --------
    >>> from fsnn_toolbox.model import FourierBasis
    >>> b = FourierBasis.from_data(np.linspace(-1, 1, 11)[:, None], 3, jump=[0])
    >>> c = shape_constraints(b, "dissipative,monotone")
    >>> c.n_columns, sorted(set(c.labels)), c.eq_labels
    (8, ['dissipative', 'monotone'], ('no_bias',))
    """
    sp = ShapeSpec.coerce(spec)
    assert sp is not None
    lo, hi = _check_one_input(basis)
    v = _grid(basis, sp)
    P = basis.evaluate(v[:, None])
    nb = basis.n_neurons
    rows: list[np.ndarray] = []
    rhs: list[float] = []
    labels: list[str] = []

    def add(r: np.ndarray, b: float, lab: str) -> None:
        rows.append(r)
        rhs.append(b)
        labels.append(lab)

    band = sp.stick_band
    if sp.dissipative:
        for i in np.flatnonzero((np.abs(v) >= band) & (v != 0)):
            add(np.sign(v[i]) * P[i], 0.0, "dissipative")
    width = hi - lo
    edge = sp.edge_fraction * width

    def slope_rows(d: np.ndarray, a: float, b: float) -> None:
        """Rows on a slope ``d w`` over ``[a, b]`` (both of one sign, or a point: a == b)."""
        vm = min(abs(a), abs(b))
        if vm < band:
            return
        if sp.monotone_from is not None and vm >= sp.monotone_from:
            add(d, 0.0, "monotone")
        elif sp.max_negative_slope is not None:
            add(d, -float(sp.max_negative_slope), "bounded_slope")
        if sp.edge_slope is not None and (a >= hi - edge or b <= lo + edge):
            add(d, float(sp.edge_slope), "edge_slope")

    # the slope over each grid interval (so f is monotone on the grid) ...
    for k in range(v.size - 1):
        a, b = v[k], v[k + 1]
        if a < 0 < b or a == 0 or b == 0:
            continue  # the jump at zero
        slope_rows((P[k + 1] - P[k]) / (b - a), a, b)
    # ... and at each grid point (between grid points a curve that bends hard, as a series
    # does at the domain's edges, could otherwise turn down), one-sided at the domain's ends
    # (the basis is clipped beyond them)
    delta = 1e-6 * width
    pts = v[v != 0]
    left = np.clip(pts - delta, lo, hi)
    right = np.clip(pts + delta, lo, hi)
    Dp = (basis.evaluate(right[:, None]) - basis.evaluate(left[:, None])) / (right - left)[:, None]
    for k, x in enumerate(pts):
        if abs(x) > delta:
            slope_rows(Dp[k], x, x)
    eq: list[np.ndarray] = []
    eq_labels: list[str] = []
    if sp.symmetry == "odd":
        r = min(-lo, hi)
        if not r > 0:
            raise ParameterError(f"shape: odd symmetry needs a domain around zero, got [{lo:g}, {hi:g}]")
        vp = v[(v > 0) & (v <= r)]
        Pm = basis.evaluate(-vp[:, None])
        Pp = P[np.searchsorted(v, vp)]
        for k in range(vp.size):
            eq.append(Pp[k] + Pm[k])
            eq_labels.append("odd")
    if not sp.bias:
        r0 = np.zeros(nb)
        r0[0] = 1.0  # the bias neuron is the first in both forms
        eq.append(r0)
        eq_labels.append("no_bias")
    G = np.array(rows).reshape(-1, nb)
    E = np.array(eq).reshape(-1, nb)
    # rows of one scale (the solver's tolerances are absolute)
    gn = np.linalg.norm(G, axis=1) if G.size else np.zeros(0)
    gn[~(gn > 0)] = 1.0
    en = np.linalg.norm(E, axis=1) if E.size else np.zeros(0)
    en[~(en > 0)] = 1.0
    c = ShapeConstraints(G / gn[:, None], np.asarray(rhs) / gn if rhs else np.zeros(0),
                         E / en[:, None], np.zeros(E.shape[0]), tuple(labels), tuple(eq_labels), v)
    return c.embed(nb + int(n_linear), 0) if n_linear else c


def smoothness_penalty(basis: Any, *, grid: int = 401, n_linear: int = 0) -> np.ndarray:
    """``P`` with ``w^T P w`` the mean over the domain of ``(W^2 f''(v))^2`` (``W`` the domain's
    width): dimensionless, so ``smoothness * n_samples * w^T P w`` weighs the curvature against
    the sum of squared residuals.

    The second derivative is the second difference on a grid; triples that straddle zero (the
    jump neurons step there) are left out.

    Parameters
    ----------
    basis : FourierBasis
        A one-input basis.
    grid : int
        Grid points.
    n_linear : int
        Free columns after the basis neurons (zero rows and columns of ``P``).

    Returns
    -------
    ndarray, shape (n_neurons + n_linear, n_neurons + n_linear)
    """
    lo, hi = _check_one_input(basis)
    v = np.linspace(lo, hi, int(grid))
    P = basis.evaluate(v[:, None])
    dv = v[1] - v[0]
    width = hi - lo
    keep = ~((v[:-2] < 0) & (v[2:] > 0)) & (v[:-2] != 0) & (v[1:-1] != 0) & (v[2:] != 0)
    D = (P[2:] - 2 * P[1:-1] + P[:-2])[keep] / dv**2 * width**2
    nb = basis.n_neurons
    out = np.zeros((nb + n_linear, nb + n_linear))
    out[:nb, :nb] = D.T @ D / max(D.shape[0], 1)
    return out


@short_repr("solver", "status", "n_active", "seconds")
@dataclass(frozen=True)
class ShapedInfo:
    """How a shaped least-squares problem was solved.

    Attributes
    ----------
    solver : str
        CasADi conic solver used.
    status : str
        The solver's return status.
    success : bool
        The solver reported success.
    n_rows, n_equalities : int
        Constraint rows.
    active : dict
        Constraint kind -> number of rows active at the solution.
    n_active : int
        Active inequality rows in all.
    violation : float
        Largest relative violation at the returned weights.
    seconds : float
        Wall time of the solve.
    ridge, smoothness : float
        The penalties used.
    """

    solver: str
    status: str
    success: bool
    n_rows: int
    n_equalities: int
    active: dict[str, int]
    n_active: int
    violation: float
    seconds: float
    ridge: float = 0.0
    smoothness: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """Plain dict."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def summary(self) -> str:
        """One line: which constraints are active."""
        if not self.active:
            return f"no shape constraint active ({self.n_rows} rows, {self.n_equalities} equalities; {self.solver})"
        act = ", ".join(f"{k} {v}" for k, v in sorted(self.active.items()))
        return (f"active shape constraints: {act} of {self.n_rows} rows (+{self.n_equalities} equalities; "
                f"{self.solver}, {self.status})")


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence the solvers' own printing (qpOASES prints a banner on its first use): CasADi
    routes it through Python's ``sys.stdout``, a plain C solver writes to file descriptor 1,
    and stdout carries the CLI's one JSON object and nothing else."""
    import io
    import sys

    with contextlib.redirect_stdout(io.StringIO()):
        try:
            fd = sys.__stdout__.fileno() if sys.__stdout__ is not None else -1
        except (AttributeError, OSError, ValueError):  # pragma: no cover - no real stdout
            fd = -1
        if fd < 0:
            yield
            return
        saved = os.dup(fd)
        try:
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), fd)
                yield
        finally:
            os.dup2(saved, fd)
            os.close(saved)


def _conic(H: np.ndarray, g: np.ndarray, A: np.ndarray, lba: np.ndarray, uba: np.ndarray,
           solver: str) -> tuple[np.ndarray, str, bool]:
    """``min 1/2 x^T H x + g^T x`` s.t. ``lba <= A x <= uba`` by a CasADi conic solver."""
    import casadi as ca

    if solver not in QP_SOLVERS:
        raise ParameterError(f"QP solver must be one of {QP_SOLVERS}, got {solver!r}")
    n = H.shape[0]
    if A.shape[0] == 0:  # conic needs at least the shape: one trivially satisfied row
        A = np.zeros((1, n))
        lba, uba = np.array([-np.inf]), np.array([np.inf])
    Hd, Ad = ca.DM(H), ca.DM(A)
    if solver == "qpoases":
        opts: dict[str, Any] = {"printLevel": "none", "error_on_fail": False, "nWSR": 100000}
    else:
        opts = {"error_on_fail": False, "osqp": {"verbose": False, "eps_abs": 1e-10, "eps_rel": 1e-10,
                                                 "max_iter": 200000, "polish": True}}
    with _quiet_stdout():
        S = ca.conic("shape_qp", solver, {"h": Hd.sparsity(), "a": Ad.sparsity()}, opts)
        sol = S(h=Hd, g=ca.DM(g), a=Ad, lba=ca.DM(lba), uba=ca.DM(uba))
    st = S.stats()
    x = np.asarray(sol["x"].full()).reshape(-1)
    return x, str(st.get("return_status", "")), bool(st.get("success", False))


def solve_shaped_normal(gram: np.ndarray, rhs: np.ndarray, constraints: ShapeConstraints | None, *,
                        ridge: float = 0.0, penalty: np.ndarray | None = None,
                        solver: str = "qpoases", smoothness: float = 0.0) -> tuple[np.ndarray, ShapedInfo]:
    """Minimise ``w^T gram w - 2 rhs^T w + ridge ||w||^2 + w^T penalty w`` under the constraints.

    The normal-equations form of :func:`solve_shaped_lstsq` (``gram = X^T X``,
    ``rhs = X^T y``), for sums streamed over chunks of rows.

    Parameters
    ----------
    gram : ndarray, shape (n, n)
        Symmetric positive semi-definite.
    rhs : ndarray, shape (n,)
    constraints : ShapeConstraints or None
        On all ``n`` columns (see :meth:`ShapeConstraints.embed`).
    ridge : float
        Ridge penalty (>= 0).
    penalty : ndarray, shape (n, n), optional
        Further quadratic penalty (a smoothness penalty, already weighted).
    solver : {"qpoases", "osqp"}
        CasADi conic solver.
    smoothness : float
        Recorded in the info only (the weight already applied to ``penalty``).

    Returns
    -------
    weights : ndarray, shape (n,)
    info : ShapedInfo
    """
    gram = np.asarray(gram, dtype=float)
    n = gram.shape[0]
    rhs = np.asarray(rhs, dtype=float).reshape(-1)
    if gram.shape != (n, n) or rhs.shape != (n,):
        raise ParameterError(f"shaped least squares: gram must be (n, n) and rhs (n,), got {gram.shape}, {rhs.shape}")
    if not (math.isfinite(ridge) and ridge >= 0):
        raise ParameterError(f"shaped least squares: ridge must be >= 0, got {ridge!r}")
    c = constraints if constraints is not None else ShapeConstraints.from_arrays(np.zeros((0, n)), np.zeros(0))
    if c.n_columns != n:
        raise ParameterError(f"shaped least squares: the constraints act on {c.n_columns} columns, the "
                             f"problem has {n}")
    H = gram + ridge * np.eye(n)
    if penalty is not None:
        H = H + np.asarray(penalty, dtype=float)
    H = 0.5 * (H + H.T)
    # the same symmetric equilibration as NormalEquations.solve: unit diagonal
    d = np.sqrt(np.clip(np.diag(H).copy(), 0.0, None))
    d[~(d > 0)] = 1.0
    Hs = H / np.outer(d, d)
    # a semi-definite Gram matrix (an unexcited direction) gets a vanishing ridge in the
    # equilibrated space, so the QP is strictly convex and its solution unique
    Hs[np.diag_indices(n)] += 1e-12
    gs = -rhs / d
    A = np.vstack([c.G, c.E]) / d[None, :] if (c.n_rows + c.n_equalities) else np.zeros((0, n))
    lba = np.r_[c.h, c.e]
    uba = np.r_[np.full(c.n_rows, np.inf), c.e]
    t0 = _time.perf_counter()
    xs, status, ok = _conic(Hs, gs, A, lba, uba, solver)
    w = xs / d
    if not (ok and np.all(np.isfinite(w)) and c.violation(w) <= 1e-6):
        # measured (benchmarks/bench_shape_qp.py): OSQP can stop far from the solution on an
        # ill-conditioned problem where qpOASES does not; try the other solver once
        other = next(x for x in QP_SOLVERS if x != solver)
        xs2, status2, ok2 = _conic(Hs, gs, A, lba, uba, other)
        w2 = xs2 / d
        if ok2 and np.all(np.isfinite(w2)) and c.violation(w2) <= 1e-6:
            w, status, ok, solver = w2, f"{status2} ({solver} failed: {status})", True, other
        else:
            import warnings

            from ..errors import IllConditionedWarning

            warnings.warn(f"the shaped least-squares QP did not converge ({solver}: {status}; {other}: "
                          f"{status2}); the weights violate the constraints by up to {c.violation(w):.3g} "
                          "(relative): use a ridge penalty or fewer harmonics", IllConditionedWarning,
                          stacklevel=2)
    dt = _time.perf_counter() - t0
    act = c.active(w, rtol=1e-6) if c.n_rows else {}
    info = ShapedInfo(solver=solver, status=status, success=ok, n_rows=c.n_rows, n_equalities=c.n_equalities,
                      active=act, n_active=int(sum(act.values())), violation=c.violation(w), seconds=dt,
                      ridge=float(ridge), smoothness=float(smoothness))
    return w, info


def solve_shaped_lstsq(X: np.ndarray, y: np.ndarray, G: np.ndarray | ShapeConstraints | None = None,
                       h: np.ndarray | None = None, *, E: np.ndarray | None = None, e: np.ndarray | None = None,
                       ridge: float = 0.0, penalty: np.ndarray | None = None,
                       solver: str = "qpoases") -> tuple[np.ndarray, ShapedInfo]:
    """Least squares ``min ||y - X w||^2 + ridge ||w||^2 + w^T penalty w`` subject to
    ``G w >= h`` (and ``E w = e``), as a QP by CasADi's conic interface.

    ``G`` may be zero on some columns: those weights are free (an FSNN's linear terms, the
    rigid-body parameters of a robot arm beside each joint's friction).

    Parameters
    ----------
    X : ndarray, shape (n_samples, n)
        Regressors.
    y : ndarray, shape (n_samples,)
        Target.
    G : ndarray, shape (r, n), or ShapeConstraints, optional
        Inequality rows (or a whole :class:`ShapeConstraints`, then ``h``, ``E``, ``e`` are
        not given).
    h : ndarray, shape (r,), optional
    E, e : ndarray, optional
        Equality rows ``E w = e``.
    ridge : float
        Ridge penalty.
    penalty : ndarray, shape (n, n), optional
        Further positive semi-definite quadratic penalty (for example
        ``smoothness * n_samples * smoothness_penalty(basis)``).
    solver : {"qpoases", "osqp"}
        CasADi conic solver.

    Returns
    -------
    weights : ndarray, shape (n,)
    info : ShapedInfo

    Examples
    --------
    >>> X = np.c_[np.ones(4), np.arange(4.0)]
    >>> w, info = solve_shaped_lstsq(X, np.array([0.0, -1, -2, -3]), np.array([[0.0, 1.0]]), np.zeros(1))
    >>> (np.round(w, 6) + 0.0).tolist(), info.active  # + 0.0: a solver may return -0.0
    ([-1.5, 0.0], {'inequality': 1})
    """
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float).reshape(-1)
    if X.ndim != 2 or X.shape[0] != y.shape[0]:
        raise ParameterError(f"shaped least squares: X must be (n_samples, n) with y (n_samples,), got "
                             f"{X.shape} and {y.shape}")
    if isinstance(G, ShapeConstraints):
        if h is not None or E is not None or e is not None:
            raise ParameterError("shaped least squares: give a ShapeConstraints or G, h (and E, e), not both")
        c: ShapeConstraints | None = G
    elif G is None:
        c = None
    else:
        if h is None:
            raise ParameterError("shaped least squares: G needs h (G w >= h)")
        c = ShapeConstraints.from_arrays(G, h, E, e)
    return solve_shaped_normal(X.T @ X, X.T @ y, c, ridge=ridge, penalty=penalty, solver=solver)


def project_weights(w: np.ndarray, constraints: ShapeConstraints, *, solver: str = "qpoases") -> np.ndarray:
    """The point of the polyhedron ``{G w >= h, E w = e}`` nearest to ``w`` (Euclidean).

    The delta rule's projection step (its update is a Euclidean gradient step, so the
    Euclidean projection keeps it a projected gradient method).

    Parameters
    ----------
    w : ndarray, shape (n,)
    constraints : ShapeConstraints
        On ``n`` columns.
    solver : {"qpoases", "osqp"}

    Returns
    -------
    ndarray, shape (n,)
    """
    w = np.asarray(w, dtype=float)
    n = w.shape[0]
    c = constraints
    if c.violation(w) == 0.0:
        return w.copy()
    A = np.vstack([c.G, c.E])
    x, _, _ = _conic(np.eye(n), -w, A, np.r_[c.h, c.e], np.r_[np.full(c.n_rows, np.inf), c.e], solver)
    return x


def curve_slopes(basis: Any, weights: np.ndarray, lo: float, hi: float, *, n: int = 401) -> tuple[np.ndarray, np.ndarray]:
    """Slope of the FSNN curve (basis part of ``weights``) on a grid of ``[lo, hi]``.

    Parameters
    ----------
    basis : FourierBasis
        One-input basis.
    weights : ndarray
        At least ``basis.n_neurons`` weights (extra ones ignored).
    lo, hi : float
        Velocity range (both of one sign, or the interval across zero is dropped).
    n : int
        Grid points.

    Returns
    -------
    (ndarray, ndarray)
        Interval mid-points and slopes (force per velocity unit).
    """
    _check_one_input(basis)
    v = np.linspace(lo, hi, n)
    f = basis.evaluate(v[:, None]) @ np.asarray(weights, dtype=float)[: basis.n_neurons]
    mid = 0.5 * (v[1:] + v[:-1])
    s = np.diff(f) / np.diff(v)
    keep = ~((v[:-1] <= 0) & (v[1:] >= 0))
    return mid[keep], s[keep]
