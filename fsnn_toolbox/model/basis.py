"""The Fourier basis of an FSNN: product and tensor forms, jump neurons.

The paper's network (its Figure 1) is the *product* form: a bias plus every
product of one harmonic (cos or sin, ``n = 1..N_i``) of each input, i.e.
``1 + prod(2 N_i)`` neurons (17 for two inputs and N = 2, 101 for N = 5).  The
*tensor* form uses the factors ``{1, cos, sin}`` per input and so also contains
every lower-order (single-input) term: ``prod(1 + 2 N_i)`` neurons.

Because ``cos^2 + sin^2 = 1``, ``||phi(x)||^2`` is a constant of the structure:
``1 + prod(N_i)`` (product) and ``prod(1 + N_i)`` (tensor).  Jump neurons add at
most 1 each.
"""

from __future__ import annotations

import math
import operator
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError, ResourceLimitError, param_error

__all__ = ["FourierBasis", "n_neurons", "structural_phi_norm_sq", "memory_limit_bytes"]

_FORMS = ("product", "tensor")
_JUMP_KINDS = ("sign", "stribeck")
#: fraction of one fundamental period that the domain spans by default
DEFAULT_PERIOD_FRACTION = 0.9


def _as_tuple_int(value: int | Sequence[int], m: int, owner: str, name: str) -> tuple[int, ...]:
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        vals = (int(value),) * m
    else:
        try:
            # integers only: 2.5 or "3" or True is an error, not silently 2, 3 or 1
            vals = tuple(operator.index(v) for v in value if not isinstance(v, bool))  # type: ignore[union-attr]
        except TypeError:
            raise param_error(owner, name, f"an int in [1, {MAX_HARMONICS}] or one per input", value) from None
        if len(vals) != m:
            raise param_error(owner, name, f"an int or a sequence of {m} ints", value)
    if any(not 1 <= v <= MAX_HARMONICS for v in vals):
        raise param_error(owner, name, f"an int in [1, {MAX_HARMONICS}]", value)
    return vals


#: largest number of harmonics of one input, and of neurons of one basis (a larger basis
#: could not be fitted or run in any memory; refused before anything is allocated)
MAX_HARMONICS = 100_000
MAX_NEURONS = 10_000_000


def n_neurons(n_harmonics: Sequence[int], form: str = "product", n_jump: int = 0) -> int:
    """Number of neurons (features) of a basis.

    Parameters
    ----------
    n_harmonics : sequence of int
        Harmonics ``N_i`` per input.
    form : {"product", "tensor"}
        Basis form.
    n_jump : int
        Number of jump neurons.

    Examples
    --------
    >>> n_neurons([2, 2]), n_neurons([5, 5]), n_neurons([2, 2], "tensor")
    (17, 101, 25)
    """
    if form == "product":
        return 1 + math.prod(2 * n for n in n_harmonics) + n_jump
    if form == "tensor":
        return math.prod(1 + 2 * n for n in n_harmonics) + n_jump
    raise param_error("n_neurons", "form", f"one of {_FORMS}", form)


def structural_phi_norm_sq(n_harmonics: Sequence[int], form: str = "product") -> float:
    """The constant ``||phi(x)||^2`` of the Fourier part of a basis.

    Parameters
    ----------
    n_harmonics : sequence of int
        Harmonics ``N_i`` per input.
    form : {"product", "tensor"}
        Basis form.

    Returns
    -------
    float
        ``1 + prod(N_i)`` (product) or ``prod(1 + N_i)`` (tensor).

    Examples
    --------
    >>> structural_phi_norm_sq([2, 2]), structural_phi_norm_sq([5, 5], "tensor")
    (5.0, 36.0)
    """
    if form == "product":
        return float(1 + math.prod(n_harmonics))
    if form == "tensor":
        return float(math.prod(1 + n for n in n_harmonics))
    raise param_error("structural_phi_norm_sq", "form", f"one of {_FORMS}", form)


#: n x n matrices of 8 bytes a least-squares fit holds at its peak (measured: 5.2-5.8)
_GRAM_COPIES = 6


def memory_limit_bytes() -> int:
    """Memory the toolbox allows one basis evaluation to use (``FSNN_MEMORY_LIMIT`` bytes).

    Defaults to half of the machine's physical memory.
    """
    if (os.environ.get("FSNN_MEMORY_LIMIT") or "").strip():
        from .._inputs import _limit

        return int(_limit("FSNN_MEMORY_LIMIT", 0))
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        total = 8 << 30
    return int(total // 2)


@dataclass(frozen=True)
class FourierBasis:
    """A multi-input Fourier basis with optional jump neurons.

    Parameters
    ----------
    n_harmonics : tuple of int
        Harmonics ``N_i`` of each input.
    domain : tuple of (float, float)
        ``(lo, hi)`` of each input, in the input's units.  Inputs are clipped to it
        (the series is periodic; outside its domain it would wrap around).
    base_frequency : tuple of float
        ``w0_i`` in rad per input unit; angle ``t_i = w0_i (x_i - center_i)``.
    form : {"product", "tensor"}
        ``product`` is the paper's Figure 1; ``tensor`` adds the lower-order terms.
    input_names : tuple of str
        Names used in feature names and model files.
    jump : tuple of int
        Indices of the inputs that get a jump neuron (a step at ``x_i = 0``).
    jump_kind : {"sign", "stribeck"}
        ``sign(x)`` alone, or ``sign(x)`` and ``sign(x) exp(-(x / v_s)^2)`` (Coulomb step
        plus Stribeck bump: two neurons per input).
    stribeck_velocity : tuple of float
        ``v_s`` of each jump neuron (only for ``jump_kind="stribeck"``).
    """

    n_harmonics: tuple[int, ...]
    domain: tuple[tuple[float, float], ...]
    base_frequency: tuple[float, ...]
    form: str = "product"
    input_names: tuple[str, ...] = ()
    jump: tuple[int, ...] = ()
    jump_kind: str = "sign"
    stribeck_velocity: tuple[float, ...] = ()
    _arrays: tuple[Any, ...] = field(init=False, repr=False, compare=False)
    _n_jump: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "FourierBasis"
        m = len(self.n_harmonics)
        if m < 1:
            raise param_error(owner, "n_harmonics", "a non-empty sequence", self.n_harmonics)
        nh = _as_tuple_int(self.n_harmonics, m, owner, "n_harmonics")
        if self.form not in _FORMS:
            raise param_error(owner, "form", f"one of {_FORMS}", self.form)
        total = n_neurons(nh, self.form)
        if total > MAX_NEURONS:
            size = str(total) if total < 10**15 else f"about 10^{len(str(total)) - 1}"
            raise ResourceLimitError(
                f"a {self.form} basis with n_harmonics {list(nh) if m <= 8 else f'{list(nh[:8])}...'} has "
                f"{size} neurons, over the limit of {MAX_NEURONS}: use fewer harmonics or inputs")
        if len(self.domain) != m:
            raise param_error(owner, "domain", f"{m} (lo, hi) pairs", self.domain)
        dom = tuple((float(lo), float(hi)) for lo, hi in self.domain)
        for lo, hi in dom:
            if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
                raise param_error(owner, "domain", "finite (lo, hi) pairs with hi > lo", self.domain)
        wf = tuple(float(w) for w in self.base_frequency)
        if len(wf) != m or not all(math.isfinite(w) and w > 0 for w in wf):
            raise param_error(owner, "base_frequency", f"{m} finite values > 0", self.base_frequency)
        names = tuple(self.input_names) or tuple(f"x{i + 1}" for i in range(m))
        if len(names) != m:
            raise param_error(owner, "input_names", f"{m} names", self.input_names)
        jump = tuple(int(j) for j in self.jump)
        if any(not 0 <= j < m for j in jump) or len(set(jump)) != len(jump):
            raise param_error(owner, "jump", f"distinct input indices in [0, {m})", self.jump)
        if self.jump_kind not in _JUMP_KINDS:
            raise param_error(owner, "jump_kind", f"one of {_JUMP_KINDS}", self.jump_kind)
        vs = tuple(float(v) for v in self.stribeck_velocity)
        if self.jump_kind == "stribeck" and jump:
            if len(vs) != len(jump) or not all(math.isfinite(v) and v > 0 for v in vs):
                raise param_error(
                    owner, "stribeck_velocity", f"{len(jump)} finite values > 0", self.stribeck_velocity
                )
        else:
            vs = (1.0,) * len(jump)
        object.__setattr__(self, "n_harmonics", nh)
        object.__setattr__(self, "domain", dom)
        object.__setattr__(self, "base_frequency", wf)
        object.__setattr__(self, "input_names", names)
        object.__setattr__(self, "jump", jump)
        object.__setattr__(self, "stribeck_velocity", vs if self.jump_kind == "stribeck" else ())
        # "stribeck" gives each input a Coulomb step and a Stribeck bump: sign(x), sign(x) e^{-(x/vs)^2}
        jidx: list[int] = []
        jkind: list[int] = []
        jvs: list[float] = []
        for j, v in zip(jump, vs):
            jidx.append(j)
            jkind.append(0)
            jvs.append(v)
            if self.jump_kind == "stribeck":
                jidx.append(j)
                jkind.append(1)
                jvs.append(v)
        object.__setattr__(self, "_n_jump", len(jidx))
        lo_arr = np.array([d[0] for d in dom])
        hi_arr = np.array([d[1] for d in dom])
        arrays = (
            0.5 * (lo_arr + hi_arr),
            np.array(wf),
            lo_arr,
            hi_arr,
            np.array(nh, dtype=np.int64),
            0 if self.form == "product" else 1,
            np.array(jidx, dtype=np.int64),
            np.array(jkind, dtype=np.int64),
            np.array(jvs, dtype=np.float64),
        )
        object.__setattr__(self, "_arrays", arrays)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_data(
        cls,
        X: np.ndarray,
        n_harmonics: int | Sequence[int] = 2,
        *,
        form: str = "product",
        domain: Sequence[tuple[float, float]] | None = None,
        margin: float = 0.05,
        base_frequency: float | Sequence[float] | None = None,
        period_fraction: float = DEFAULT_PERIOD_FRACTION,
        input_names: Sequence[str] = (),
        jump: Sequence[int] = (),
        jump_kind: str = "sign",
        stribeck_velocity: Sequence[float] = (),
    ) -> FourierBasis:
        """Build a basis whose domain (and base frequency) is taken from data.

        Parameters
        ----------
        X : ndarray, shape (n_samples, m)
            Input samples.
        n_harmonics : int or sequence of int
            Harmonics per input.
        form : {"product", "tensor"}
            Basis form.
        domain : sequence of (lo, hi), optional
            Given domain; by default ``[min, max]`` of the data widened by ``margin``
            of its width on each side.
        margin : float
            Relative widening of a data-derived domain.
        base_frequency : float or sequence of float, optional
            By default ``2 pi period_fraction / (hi - lo)``: the domain spans
            ``period_fraction`` of the fundamental period.  A full period makes the
            basis orthogonal but forces ``f(lo) = f(hi)``; half a period makes
            ``cos(n t)`` nearly collinear (singular Gram matrix).
        period_fraction : float
            See ``base_frequency``; in (0, 1].
        input_names, jump, jump_kind, stribeck_velocity
            As in :class:`FourierBasis`.

        Returns
        -------
        FourierBasis
        """
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[:, None]
        m = X.shape[1]
        nh = _as_tuple_int(n_harmonics, m, "FourierBasis", "n_harmonics")
        if not (0 < period_fraction <= 1):
            raise param_error("FourierBasis", "period_fraction", "a float in (0, 1]", period_fraction)
        if not (margin >= 0 and math.isfinite(margin)):
            raise param_error("FourierBasis", "margin", "a float in [0, inf)", margin)
        if domain is None:
            if X.shape[0] == 0:
                raise ParameterError("cannot take a basis domain from zero samples")
            lo = X.min(axis=0)
            hi = X.max(axis=0)
            width = hi - lo
            for i in range(m):
                if not width[i] > 0:
                    name = input_names[i] if input_names else f"input {i}"
                    raise ParameterError(
                        f"input {name!r} has no variation (all {lo[i]!r}): no domain to fit over"
                    )
            dom = tuple((float(a - margin * w), float(b + margin * w)) for a, b, w in zip(lo, hi, width))
        else:
            dom = tuple((float(a), float(b)) for a, b in domain)
        if base_frequency is None:
            wf = tuple(2 * math.pi * period_fraction / (b - a) for a, b in dom)
        elif np.ndim(base_frequency) == 0:
            wf = (float(base_frequency),) * m  # type: ignore[arg-type]
        else:
            wf = tuple(float(w) for w in base_frequency)  # type: ignore[union-attr]
        return cls(nh, dom, wf, form, tuple(input_names), tuple(jump), jump_kind, tuple(stribeck_velocity))

    def with_jump(
        self, jump: Sequence[int], kind: str = "sign", stribeck_velocity: Sequence[float] = ()
    ) -> FourierBasis:
        """A copy with other jump neurons.

        Parameters
        ----------
        jump : sequence of int
            Indices of the inputs that get jump neurons.
        kind : {"sign", "stribeck"}
            Jump kind.
        stribeck_velocity : sequence of float
            ``v_s`` per jump input (``kind="stribeck"`` only).

        Returns
        -------
        FourierBasis
        """
        return FourierBasis(
            self.n_harmonics,
            self.domain,
            self.base_frequency,
            self.form,
            self.input_names,
            tuple(jump),
            kind,
            tuple(stribeck_velocity),
        )

    # ------------------------------------------------------------------ properties
    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m``."""
        return len(self.n_harmonics)

    @property
    def n_fourier(self) -> int:
        """Number of Fourier neurons (bias included, jump neurons excluded)."""
        return n_neurons(self.n_harmonics, self.form)

    @property
    def n_neurons(self) -> int:
        """Number of neurons, jump neurons included."""
        return self.n_fourier + self._n_jump

    @property
    def phi_norm_sq(self) -> float:
        """Structural ``||phi||^2`` of the Fourier part (constant for every x)."""
        return structural_phi_norm_sq(self.n_harmonics, self.form)

    @property
    def sup_phi_norm_sq(self) -> float:
        """``sup_x ||phi(x)||^2`` including jump neurons (each adds at most 1)."""
        return self.phi_norm_sq + self._n_jump

    @property
    def work_size(self) -> int:
        """Scratch entries the kernel needs for one row."""
        extra = 0 if self.form == "product" else 1
        return sum(2 * n + extra for n in self.n_harmonics)

    def kernel_args(self, *, specialised: bool = False) -> tuple[Any, ...]:
        """Arrays for :func:`fsnn_toolbox.model._kernels.phi_row`:
        ``(center, omega, lo, hi, nh, form, jidx, jkind, jvs)``.

        Parameters
        ----------
        specialised : bool
            Put the basis shape code (:func:`fsnn_toolbox.model._kernels.shape_code`) in the
            ``form`` slot, for kernels compiled once per basis shape (the closed loop);
            otherwise the plain form code (0 product, 1 tensor).

        Returns
        -------
        tuple
        """
        if specialised:
            from ._kernels import shape_code

            a = self._arrays
            return (*a[:5], shape_code(a[4], a[5]), *a[6:])
        return self._arrays

    def check_memory(self, n_rows: int, *, what: str = "evaluate") -> None:
        """Refuse, before allocating, a feature matrix larger than the memory limit.

        Parameters
        ----------
        n_rows : int
            Rows of the feature matrix that would be built.
        what : str
            What the memory is for, in the message.

        Raises
        ------
        ResourceLimitError
            With the neuron count and the memory it would need.
        """
        # a fit's peak is the larger of: the feature buffer with the Gram sums (while the
        # rows are folded in), and about 5.3 n x n matrices in the solve (the Gram sums, its
        # symmetric and equilibrated copies, the Cholesky factor or eigenvectors, the data
        # bounds' R); benchmarks/bench_memory_guard.py and tests/test_hardening_contract.py
        # measure it: 6 copies keep the estimate within 1.5x of the peak
        n = self.n_neurons
        if what == "evaluate":
            need = 8 * n_rows * n
        else:
            need = 8 * max(n_rows * n + 2 * n**2, _GRAM_COPIES * n**2)
        limit = memory_limit_bytes()
        if need > limit:
            raise ResourceLimitError(
                f"a basis of {self.n_neurons} neurons on {n_rows} rows needs "
                f"{need / 2**30:.2f} GiB to {what}, over the limit of {limit / 2**30:.2f} GiB "
                "(FSNN_MEMORY_LIMIT): use fewer harmonics or inputs"
            )

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, X: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Feature matrix ``phi(X)``.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_inputs) or (n_samples,) for one input
            Input samples in the inputs' units.
        out : ndarray, shape (n_samples, >= n_neurons), optional
            C-contiguous rows to write into (its first ``n_neurons`` columns); reusing one
            buffer across chunks avoids page-faulting fresh memory every time.

        Returns
        -------
        ndarray, shape (n_samples, n_neurons)
            ``out[:, :n_neurons]`` when ``out`` is given.
        """
        from ._kernels import phi_matrix, phi_rows

        X = np.ascontiguousarray(X, dtype=np.float64)
        if X.ndim == 1 and self.n_inputs == 1:
            X = X[:, None]
        if X.ndim != 2 or X.shape[1] != self.n_inputs:
            raise ParameterError(
                f"basis expects {self.n_inputs} input column(s), got array of shape {X.shape}"
            )
        if out is None:
            self.check_memory(X.shape[0])
            out = np.empty((X.shape[0], self.n_neurons))
        elif out.shape[0] != X.shape[0] or out.shape[1] < self.n_neurons or not out.flags.c_contiguous:
            raise ParameterError(f"out must be C-contiguous of shape ({X.shape[0]}, >= {self.n_neurons})")
        # small batches (single rows in a controller loop) stay off the thread pool
        kernel = phi_matrix if X.shape[0] >= 8192 else phi_rows
        kernel(X, *self._arrays, self.work_size, out)
        return out[:, : self.n_neurons]

    def features(
        self, X: np.ndarray, L: np.ndarray | None = None, out: np.ndarray | None = None
    ) -> np.ndarray:
        """``[phi(X), L]``: the basis features followed by linear regressors.

        Parameters
        ----------
        X : ndarray, shape (n, n_inputs)
            Basis inputs.
        L : ndarray, shape (n, p), optional
            Linear regressors appended as they are.
        out : ndarray, shape (n, n_neurons + p), optional
            C-contiguous buffer to fill.

        Returns
        -------
        ndarray, shape (n, n_neurons + p)
        """
        p = 0 if L is None else L.shape[1]
        if out is None:
            self.check_memory(len(X))
            out = np.empty((len(X), self.n_neurons + p))
        self.evaluate(X, out=out)
        if p:
            out[:, self.n_neurons :] = L
        return out

    def feature_names(self) -> list[str]:
        """Names of the neurons, in feature order (for example ``cos(1w*v)*sin(2w*qd)``)."""
        per_input: list[list[str]] = []
        for name, n in zip(self.input_names, self.n_harmonics):
            f = [] if self.form == "product" else [""]
            for h in range(1, n + 1):
                f += [f"cos({h}w*{name})", f"sin({h}w*{name})"]
            per_input.append(f)
        names = [""]
        for f in per_input:
            names = [a + ("*" if a and b else "") + b for a in names for b in f]
        names = [n or "1" for n in names]
        if self.form == "product":
            names = ["1"] + names
        for j in self.jump:
            nm = self.input_names[j]
            names.append(f"sign({nm})")
            if self.jump_kind == "stribeck":
                names.append(f"stribeck({nm})")
        return names

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (the ``basis`` block of a model file)."""
        return {
            "form": self.form,
            "inputs": list(self.input_names),
            "n_harmonics": list(self.n_harmonics),
            "domain": [list(d) for d in self.domain],
            "base_frequency": list(self.base_frequency),
            "jump": [self.input_names[j] for j in self.jump],
            "jump_kind": self.jump_kind,
            "stribeck_velocity": list(self.stribeck_velocity),
            "n_neurons": self.n_neurons,
            "phi_norm_sq": self.phi_norm_sq,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FourierBasis:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : dict
            A ``basis`` block of a model file.

        Returns
        -------
        FourierBasis

        Raises
        ------
        ParameterError
            On a missing key or a bad value (the message names it).
        """
        try:
            names = tuple(str(n) for n in d["inputs"])
            jump_names = list(d.get("jump", []))
            for j in jump_names:
                if j not in names:
                    raise ParameterError(
                        f"basis.jump names {j!r}, which is not one of the inputs {list(names)}"
                    )
            return cls(
                tuple(int(n) for n in d["n_harmonics"]),
                tuple((float(a), float(b)) for a, b in d["domain"]),
                tuple(float(w) for w in d["base_frequency"]),
                str(d["form"]),
                names,
                tuple(names.index(j) for j in jump_names),
                str(d.get("jump_kind", "sign")),
                tuple(float(v) for v in d.get("stribeck_velocity", [])),
            )
        except KeyError as exc:
            raise ParameterError(f"basis block is missing the key {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            if isinstance(exc, ParameterError):
                raise
            raise ParameterError(f"basis block has a malformed value: {exc}") from None
