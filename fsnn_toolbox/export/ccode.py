"""Generate dependency-free C for a fitted FSNN (a compensator) or a scenario's PD + FSNN law.

The generated code mirrors the toolbox's one implementation of the basis,
:func:`fsnn_toolbox.model._kernels.phi_row`, operation for operation (clipping, the
angle ``t_i = w0_i (clip(x_i) - center_i)``, one ``cos`` and one ``sin`` per input,
the angle-addition recurrence for the harmonics, the in-place Kronecker layout, the
jump neurons on the raw input), and the sim stage's control law and weight law
(:func:`fsnn_toolbox.sim._kernels.control_law` and ``_adapt``), so that in double
precision it reproduces the Python numbers to rounding (bit for bit where the sums
are taken in the same order).

Constraints of the output: C99, only ``<math.h>`` and ``<stddef.h>``, no allocation
(the scratch arrays are automatic variables of fixed size), no global mutable state
(adaptive weights live in a caller-owned struct), every external name carries the
prefix.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._files import write_text_atomic
from .._lawtable import LAW_PARAMETERS
from .._repr import short_repr
from .._version import __version__
from ..errors import ConfigError, ModelFileError, ParameterError, param_error
from ..model.basis import FourierBasis
from ..model.fsnn import FSNNRegressor
from ..model.modelfile import SavedModel, load_model

__all__ = [
    "ExportResult",
    "export_c",
    "export_controller_c",
    "weight_law_for",
    "ONLINE_LAWS",
    "SUPPORTED_CONTROLLERS",
    "feature_flops",
]

#: online weight laws: name -> the WeightLaw parameter it needs (None: plain eq. 28)
ONLINE_LAWS: dict[str, str | None] = dict(LAW_PARAMETERS)
#: controller kinds that can be exported
SUPPORTED_CONTROLLERS = ("pd", "inverse_dynamics", "pd_fsnn")

_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary".split()
)
#: units of the controller's FSNN input signals
_SIGNAL_UNITS = {
    "q": "rad", "q_dot": "rad/s", "q_d": "rad", "q_d_dot": "rad/s", "q_d_ddot": "rad/s^2",
    "e": "rad", "e_dot": "rad/s", "r": "rad/s",
}
#: C expression of each controller FSNN input inside PREFIX_step
_SIGNAL_EXPR = {
    "q": "m->q", "q_dot": "m->q_dot", "q_d": "ref->q_d", "q_d_dot": "ref->q_d_dot",
    "q_d_ddot": "ref->q_d_ddot", "e": "e", "e_dot": "ed", "r": "r",
}


# ---------------------------------------------------------------------------- result
@short_repr("name", "kind", "n_inputs", "n_linear", "n_neurons", "float32")
@dataclass(frozen=True)
class ExportResult:
    """What an export wrote, and what one call costs.

    Attributes
    ----------
    name : str
        The C prefix of every generated name.
    kind : {"model", "controller"}
        A compensator (``PREFIX_predict``) or a scenario's control law (``PREFIX_step``).
    header, source : pathlib.Path
        ``PREFIX.h`` and ``PREFIX.c``.
    float32 : bool
        Single precision (``float``) instead of ``double``.
    n_inputs : int
        Basis inputs ``m``.
    n_linear : int
        Linear regressors after the basis inputs (model export; 0 for a controller).
    n_neurons : int
        Basis neurons (jump neurons included).
    flops : dict of str -> int
        Floating-point additions, multiplications and divisions per call of each
        generated function (``sqrt`` and comparisons not counted), from the layout.
    transcendentals : dict of str -> int
        ``sin``, ``cos`` and ``exp`` calls per call of the basis.
    header_bytes, source_bytes : int
        Sizes of the two files.
    functions : tuple of str
        The generated external functions.
    law : dict or None
        The online weight law compiled in (``adaptation_gain`` F, ``sigma``, ``kappa``,
        ``w_max``, ``dead_zone``, and ``sample_period`` s for a controller), or None.
    info : dict
        Inputs with units and domains, the target, the scheme of a controller.
    """

    name: str
    kind: str
    header: Path
    source: Path
    float32: bool
    n_inputs: int
    n_linear: int
    n_neurons: int
    flops: dict[str, int]
    transcendentals: dict[str, int]
    header_bytes: int
    source_bytes: int
    functions: tuple[str, ...]
    law: dict[str, Any] | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (what ``fsnn export --json`` prints)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "header": str(self.header),
            "source": str(self.source),
            "float32": self.float32,
            "n_inputs": self.n_inputs,
            "n_linear": self.n_linear,
            "n_neurons": self.n_neurons,
            "flops_per_call": dict(self.flops),
            "transcendentals_per_call": dict(self.transcendentals),
            "header_bytes": self.header_bytes,
            "source_bytes": self.source_bytes,
            "functions": list(self.functions),
            "law": self.law,
            **self.info,
        }


# ---------------------------------------------------------------------------- helpers
def _check_name(name: str, owner: str) -> str:
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,30}", name) or (
        name in _C_KEYWORDS
    ):
        raise param_error(owner, "name", "a C identifier of at most 31 characters (not a keyword)", name)
    return name


class _Num:
    """Literal formatting for one precision."""

    def __init__(self, float32: bool) -> None:
        self.float32 = float32
        self.t = "float" if float32 else "double"
        self.sfx = "f" if float32 else ""

    def lit(self, v: float) -> str:
        v = float(v)
        if not math.isfinite(v):
            raise ParameterError(f"cannot export the non-finite constant {v!r} to C")
        if self.float32:
            s = f"{float(np.float32(v)):.9g}"
        else:
            s = f"{v:.17g}"
        if not any(ch in s for ch in ".e"):
            s += ".0"
        return s + self.sfx

    def paren(self, v: float) -> str:
        """A literal safe inside an expression (negative ones in parentheses)."""
        t = self.lit(v)
        return f"({t})" if t.startswith("-") else t

    def fn(self, name: str) -> str:
        return name + ("f" if self.float32 else "")


def _comment(text: str) -> str:
    return text.replace("*/", "* /")


def _array(num: _Num, cname: str, values: Sequence[float] | np.ndarray, names: Sequence[str] | None = None) -> list[str]:
    lines = [f"static const {cname}[{len(values)}] = {{"]
    for i, v in enumerate(values):
        tail = "," if i + 1 < len(values) else ""
        note = f"  /* {i}: {_comment(names[i])} */" if names is not None else ""
        lines.append(f"    {num.lit(v)}{tail}{note}")
    lines.append("};")
    return lines


def feature_flops(basis: FourierBasis) -> tuple[int, dict[str, int]]:
    """Floating-point operations of one basis evaluation, from its layout.

    Counted: per input the angle (1 subtraction, 1 multiplication) and the recurrence
    (6 per harmonic after the first); every multiplication of the Kronecker product
    (``sum_i prod_{j<=i} K_j``); per Stribeck jump neuron a division, a negation and two
    multiplications.  Comparisons (clipping, sign) are not counted.

    Returns
    -------
    flops : int
    transcendentals : dict
        ``{"sin": m, "cos": m, "exp": number of Stribeck neurons}``.
    """
    fl = 0
    length = 1
    extra = 0 if basis.form == "product" else 1
    for n in basis.n_harmonics:
        k = 2 * n + extra
        fl += 2 + 6 * (n - 1)
        length *= k
        fl += length
    jkind = basis.kernel_args()[7]
    n_exp = int(np.sum(jkind == 1))
    fl += 4 * n_exp
    return fl, {"sin": basis.n_inputs, "cos": basis.n_inputs, "exp": n_exp}


def _features_function(basis: FourierBasis, num: _Num, p: str, input_docs: Sequence[str]) -> list[str]:
    """The C body of ``PREFIX_features`` (mirrors ``phi_row`` step by step)."""
    center, omega, lo, hi, nh, form, jidx, jkind, jvs = basis.kernel_args()
    T = f"{p}_real"
    off = 1 if form == 0 else 0
    work_size = basis.work_size
    L = [
        f"void {p}_features(const {T} *x, {T} *phi)",
        "{",
        f"    {T} work[{work_size}];",
        f"    {T} z, th, c1, s1, c, s, v;",
        "    int a, k;",
        "    int len = 1;",
    ]
    if int(np.max(nh)) > 1:
        L += [f"    {T} cn;", "    int h;"]
    L.append("    phi[0] = " + num.lit(1.0) + ";")
    if off:
        L.append(f"    phi[{off}] = " + num.lit(1.0) + ";  /* seed of the Kronecker product; phi[0] is the bias */")
    pos = 0
    for i in range(basis.n_inputs):
        n = int(nh[i])
        k_i = 2 * n + (0 if form == 0 else 1)
        base = pos if form == 0 else pos + 1
        L += [
            f"    /* input {i}: {_comment(input_docs[i])} */",
            f"    z = x[{i}];",
            f"    if (z < {num.lit(lo[i])}) z = {num.lit(lo[i])};",
            f"    else if (z > {num.lit(hi[i])}) z = {num.lit(hi[i])};",
            f"    th = {num.lit(omega[i])} * (z - {num.paren(center[i])});",
            f"    c1 = {num.fn('cos')}(th);",
            f"    s1 = {num.fn('sin')}(th);",
        ]
        if form == 1:
            L.append(f"    work[{pos}] = {num.lit(1.0)};")
        L += [
            "    c = c1;",
            "    s = s1;",
            f"    work[{base}] = c;",
            f"    work[{base + 1}] = s;",
        ]
        if n > 1:
            L += [
                f"    for (h = 1; h < {n}; ++h) {{",
                "        cn = c * c1 - s * s1;",
                "        s = s * c1 + c * s1;",
                "        c = cn;",
                f"        work[{base} + 2 * h] = c;",
                f"        work[{base} + 2 * h + 1] = s;",
                "    }",
            ]
        L += [
            "    /* Kronecker product with the factors so far, from the back (in place) */",
            "    for (a = len - 1; a >= 0; --a) {",
            f"        v = phi[{off} + a];",
            f"        for (k = {k_i - 1}; k >= 0; --k) phi[{off} + a * {k_i} + k] = v * work[{pos} + k];",
            "    }",
            f"    len *= {k_i};",
        ]
        pos += k_i
    nf = basis.n_fourier
    if jidx.shape[0]:
        L.append("    /* jump neurons, on the raw (unclipped) input, sign(0) = 0 */")
        L.append("    {")
        L.append(f"        {T} xv, sg;")
        if int(np.sum(jkind == 1)):
            L.append(f"        {T} q;")
        for j in range(jidx.shape[0]):
            L.append(f"        xv = x[{int(jidx[j])}];")
            L.append(
                f"        sg = xv > {num.lit(0.0)} ? {num.lit(1.0)} : (xv < {num.lit(0.0)} ? "
                f"{num.lit(-1.0)} : {num.lit(0.0)});"
            )
            if int(jkind[j]) == 0:
                L.append(f"        phi[{nf + j}] = sg;")
            else:
                L.append(f"        q = xv / {num.paren(jvs[j])};")
                L.append(f"        phi[{nf + j}] = sg * {num.fn('exp')}(-q * q);")
        L.append("    }")
    L.append("}")
    return L


def _law_block(num: _Num, p: str, law: dict[str, Any], n: int, w: str, dt: str, indent: str) -> list[str]:
    """One explicit-Euler step of ``W' = F (phi r - (sigma + kappa |r|) W)``, dead zone and
    projection, as in the sim stage's ``_adapt``."""
    L: list[str] = []
    d0 = law["dead_zone"]
    body_indent = indent
    if d0 > 0:
        L.append(f"{indent}if (!({num.fn('fabs')}(r) < {num.lit(d0)})) {{")
        body_indent = indent + "    "
    bi = body_indent
    if law["sigma"] > 0 or law["kappa"] > 0:
        L.append(f"{bi}{p}_real sig = {num.lit(law['sigma'])} + {num.lit(law['kappa'])} * {num.fn('fabs')}(r);")
        L.append(f"{bi}for (i = 0; i < {n}; ++i) {w}[i] += {dt} * {num.lit(law['adaptation_gain'])} * "
                 f"(phi[i] * r - sig * {w}[i]);")
    else:
        L.append(f"{bi}for (i = 0; i < {n}; ++i) {w}[i] += {dt} * {num.lit(law['adaptation_gain'])} * "
                 f"(phi[i] * r);")
    if law["w_max"] > 0:
        L += [
            f"{bi}{p}_real n2 = {num.lit(0.0)};",
            f"{bi}for (i = 0; i < {n}; ++i) n2 += {w}[i] * {w}[i];",
            f"{bi}if (n2 > {num.lit(law['w_max'])} * {num.lit(law['w_max'])}) {{",
            f"{bi}    {p}_real f = {num.lit(law['w_max'])} / {num.fn('sqrt')}(n2);",
            f"{bi}    for (i = 0; i < {n}; ++i) {w}[i] *= f;",
            f"{bi}}}",
        ]
    if d0 > 0:
        L.append(f"{indent}}}")
    return L


def _law_flops(law: dict[str, Any], n: int) -> int:
    per = 3 + (2 if (law["sigma"] > 0 or law["kappa"] > 0) else 0)
    fl = 1 + per * n  # dt * F once (loop invariant)
    if law["sigma"] > 0 or law["kappa"] > 0:
        fl += 2
    if law["w_max"] > 0:
        fl += 2 * n + 1 + 1 + n  # norm, w_max^2, division, scaling (when it projects)
    return fl


def _law_doc(law: dict[str, Any]) -> list[str]:
    out = [
        " *   W' = F (phi(x) r - (sigma + kappa |r|) W), integrated by one explicit-Euler step",
        " *   W <- W + dt F (phi r - (sigma + kappa |r|) W) per call (the sim stage's rule), with",
        f" *   F (adaptation_gain) = {law['adaptation_gain']!r}, sigma = {law['sigma']!r}, "
        f"kappa = {law['kappa']!r},",
        f" *   projection onto ||W|| <= w_max = {law['w_max']!r} (0: none), dead zone: no update",
        f" *   while |r| < d0 = {law['dead_zone']!r} (0: none).",
    ]
    return out


def _resolve_law(law: Any, sup_phi_norm_sq: float, owner: str) -> dict[str, Any]:
    from ..sim.laws import WeightLaw

    if not isinstance(law, WeightLaw):
        raise param_error(owner, "online_law", "a WeightLaw (see weight_law_for) or None", law)
    if law.learning_rate_fraction is not None and law.learning_period is None:
        raise ParameterError(
            f"{owner}: an online law given as a learning_rate_fraction needs its learning_period "
            "(the control period, s) to map the rate to an adaptation gain"
        )
    if law.learning_map != "per_sample":
        raise ParameterError(f"{owner}: learning_map {law.learning_map!r} needs K_v; use 'per_sample' "
                             "or give adaptation_gain")
    if law.adaptation_gain is None and law.learning_rate_fraction is None:
        raise ParameterError(f"{owner}: the online law needs adaptation_gain or learning_rate_fraction")
    lg = law.resolve(sup_phi_norm_sq, float(law.learning_period or 1.0), 1.0)
    bound = lg.bound_used
    if law.learning_period is None:
        eta_max = lg.eta_max
        bound = (f"eta_max_sample = 2 / sup||phi||^2 = 2 / {sup_phi_norm_sq:g} = {eta_max:.6g} "
                 f"(structural, per sample); one call is a delta-rule step with eta = F dt, so "
                 f"F = {lg.adaptation_gain:g} stays below it for dt < {eta_max / lg.adaptation_gain:.6g} s"
                 if lg.adaptation_gain > 0 else "F = 0: no adaptation")
    return {
        "adaptation_gain": lg.adaptation_gain,
        "sigma": law.sigma,
        "kappa": law.kappa,
        "w_max": law.w_max,
        "dead_zone": law.dead_zone,
        "kinds": _law_kinds(law),
        "bound": bound,
    }


def _law_kinds(law: Any) -> list[str]:
    return list(law.kinds)


def weight_law_for(kind: str, **params: Any) -> Any:
    """Build the :class:`~fsnn_toolbox.sim.WeightLaw` of an online law named by its kind.

    Parameters
    ----------
    kind : {"gradient", "sigma", "emod", "projection", "deadzone"}
        ``gradient``: the paper's eq. 28 ``W' = F phi r``; the others add one robust
        modification, whose parameter must be given and > 0: ``sigma`` (sigma-mod,
        1/s in units of ``1/F``), ``kappa`` (e-mod), ``w_max`` (projection radius on
        ``||W||``) or ``dead_zone`` (``d0``, units of ``r``).
    **params
        ``adaptation_gain`` (F) or ``learning_rate_fraction`` with ``learning_period``
        (s), and the modification's parameter.  Parameters of other modifications are
        refused (combine them by building a ``WeightLaw`` directly).

    Returns
    -------
    WeightLaw

    Examples
    --------
    >>> weight_law_for("sigma", adaptation_gain=2.0, sigma=0.1).sigma
    0.1
    """
    from ..sim.laws import WeightLaw

    if kind not in ONLINE_LAWS:
        raise param_error("weight_law_for", "kind", f"one of {list(ONLINE_LAWS)}", kind)
    need = ONLINE_LAWS[kind]
    mods = {p for p in ONLINE_LAWS.values() if p is not None}
    given = {k: v for k, v in params.items() if v is not None}
    allowed = {"adaptation_gain", "learning_rate_fraction", "learning_period"} | ({need} if need else set())
    unknown = sorted(set(given) - allowed - mods)
    if unknown:
        raise TypeError(f"weight_law_for() got unexpected keyword argument(s) {unknown}")
    other = sorted(k for k in given if k in mods and k != need)
    if other:
        raise ParameterError(f"online law {kind!r} does not use {other}; pick the law that does")
    if need is not None and not (isinstance(given.get(need), (int, float)) and given[need] > 0):
        raise param_error("weight_law_for", need, f"a float in (0, inf) for the {kind!r} law",
                          given.get(need))
    make: Any = WeightLaw
    try:
        return make(**{k: float(v) for k, v in given.items()})
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(f"online law {kind!r}: {exc}") from None


def _as_model(model: Any, owner: str) -> tuple[FSNNRegressor, list[str], list[str], dict[str, str], str | None]:
    if isinstance(model, (str, os.PathLike)):
        model = load_model(model)
    if isinstance(model, SavedModel):
        return model.estimator, list(model.inputs), list(model.linear), dict(model.units), model.target
    if isinstance(model, FSNNRegressor):
        model._check_fitted()
        m = model.basis_.n_inputs
        names = list(getattr(model, "_input_names", []))
        return model, names[:m], names[m:], {}, None
    raise param_error(owner, "model", "a model file path, a SavedModel or a fitted FSNNRegressor", model)


def _write_pair(out_dir: str | os.PathLike[str], name: str, header: str, source: str) -> tuple[Path, Path]:
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"{out}: exists and is not a folder (the --out folder for {name}.h/.c)")
    hp, cp = out / f"{name}.h", out / f"{name}.c"
    write_text_atomic(hp, header)
    write_text_atomic(cp, source)
    return hp, cp


def _preamble(what: str) -> list[str]:
    return [
        "/*",
        f" * Generated by fsnn_toolbox {__version__} (fsnn export): {what}.",
        " * C99, depends only on <math.h> and <stddef.h>; no allocation, no global mutable state.",
        " * Do not edit: regenerate from the model file or the scenario.",
        " */",
    ]


def _basis_doc(basis: FourierBasis, input_docs: Sequence[str]) -> list[str]:
    center, omega, lo, hi, nh, form, jidx, jkind, jvs = basis.kernel_args()
    L = [" * Inputs of the basis, in order (x[i]):"]
    for i in range(basis.n_inputs):
        L.append(f" *   x[{i}] = {_comment(input_docs[i])}")
        L.append(f" *          domain [{float(lo[i])!r}, {float(hi[i])!r}], center {float(center[i])!r},")
        L.append(f" *          base frequency w0 = {float(omega[i])!r} rad per input unit, N = {int(nh[i])} harmonics")
    L += [
        " * Outside its domain an input is CLIPPED to the nearest edge before the Fourier",
        " * neurons see it (the series is periodic: unclipped it would wrap around), so the",
        " * Fourier part is constant beyond the edges; the jump neurons see the raw input.",
        " * A NaN input gives a NaN output.",
        " *",
        f" * Neurons: {basis.n_neurons} = {basis.n_fourier} Fourier ({basis.form} form)"
        f" + {basis.n_neurons - basis.n_fourier} jump.",
        " * Layout: with t_i = w0_i (clip(x_i) - center_i) and the factors",
    ]
    if basis.form == "product":
        L += [
            " *   F_i = [cos t_i, sin t_i, cos 2t_i, sin 2t_i, ..., sin N_i t_i],",
            " *   phi = [1, kron(F_0, F_1, ...)]  (bias, then every product of one harmonic per",
            " *   input; the first input varies slowest),",
        ]
    else:
        L += [
            " *   F_i = [1, cos t_i, sin t_i, ..., sin N_i t_i],",
            " *   phi = kron(F_0, F_1, ...)  (the first input varies slowest; phi[0] = 1),",
        ]
    L.append(" *   then the jump neurons: sign(x_j), and for Stribeck ones sign(x_j) exp(-(x_j/v_s)^2).")
    names = basis.feature_names()
    if len(names) <= 64:
        L.append(" * Neuron names: " + ", ".join(f"{k}:{_comment(nm)}" for k, nm in enumerate(names)))
    L.append(" * Harmonics come from the angle-addition recurrence: one sin and one cos per input.")
    return L


# ---------------------------------------------------------------------------- model export
def export_c(
    model: Any,
    out_dir: str | os.PathLike[str],
    *,
    name: str = "fsnn",
    float32: bool = False,
    online_law: Any = None,
) -> ExportResult:
    """Export a fitted FSNN (a friction compensator) as a C header and source.

    Writes ``out_dir/NAME.h`` and ``out_dir/NAME.c`` defining

    * ``NAME_real NAME_predict(const NAME_real *x)``: ``W^T phi(x[0:m]) + c^T x[m:m+p]``
      with ``x`` the model's columns (basis inputs, then linear regressors) in its
      units, and the fitted weights as constants;
    * ``void NAME_features(const NAME_real *x, NAME_real *phi)``: the basis alone;
    * ``void NAME_predict_batch(size_t n, const NAME_real *X, NAME_real *y)``: row-major
      ``X`` of ``n`` rows;
    * with ``online_law``: ``NAME_weights`` (a caller-owned struct with the adaptive
      weights ``W``), ``NAME_weights_init``, ``NAME_predict_w`` and
      ``NAME_real NAME_learn(NAME_weights *W, const NAME_real *x, NAME_real r, NAME_real dt)``
      (the prediction with the current ``W``, then one explicit-Euler step of the law
      over ``dt`` seconds with the error signal ``r``).

    Parameters
    ----------
    model : path-like, SavedModel or FSNNRegressor
        A model file or a fitted estimator.
    out_dir : path-like
        Folder to write into (created if missing).
    name : str
        Prefix of every generated name and of the file names (a C identifier).
    float32 : bool
        Generate ``float`` arithmetic (``sinf``, ``cosf``, constants with 9 digits).
    online_law : WeightLaw, optional
        Compile in one step of this weight law (see :func:`weight_law_for`); the
        adaptation gain F comes from ``adaptation_gain`` or from
        ``learning_rate_fraction`` of ``2 / sup||phi||^2`` per ``learning_period``.
        Only the basis weights adapt; the linear coefficients stay as fitted.

    Returns
    -------
    ExportResult

    Raises
    ------
    ParameterError
        A bad name, law or model; ModelFileError for a bad model file.
    """
    owner = "export_c"
    name = _check_name(name, owner)
    est, inputs, linear, units, target = _as_model(model, owner)
    basis = est.basis_
    nb = basis.n_neurons
    w = np.asarray(est.weights_[:nb], dtype=float)
    c = np.asarray(est.weights_[nb:], dtype=float)
    m, p_lin = basis.n_inputs, c.size
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(c))):
        raise ModelFileError(f"{owner}: the model has non-finite weights; nothing to export")
    law = None if online_law is None else _resolve_law(online_law, basis.sup_phi_norm_sq, owner)
    num = _Num(bool(float32))
    P = name.upper()
    T = f"{name}_real"

    def unit(col: str) -> str:
        return units.get(col) or "unit not recorded"

    input_docs = [f"{nm} [{unit(nm)}]" for nm in inputs]
    lin_docs = [f"{nm} [{unit(nm)}]" for nm in linear]
    tgt = f"{target} [{unit(target)}]" if target else "the model's target"

    ff, trans = feature_flops(basis)
    flops = {"features": ff, "predict": ff + 2 * nb + (2 * p_lin + 1 if p_lin else 0)}
    funcs = [f"{name}_features", f"{name}_predict", f"{name}_predict_batch"]
    if law is not None:
        flops["learn"] = flops["predict"] + _law_flops(law, nb)
        funcs += [f"{name}_weights_init", f"{name}_predict_w", f"{name}_learn"]

    # ---------------------------------------------------------------- header
    H = _preamble("FSNN friction compensator")
    H += [
        f"#ifndef {P}_H",
        f"#define {P}_H",
        "",
        "#include <stddef.h>",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        "/*",
        f" * y = W^T phi(x[0:{m}]) + c^T x[{m}:{m + p_lin}]: the model's output {_comment(tgt)}.",
        f" * Columns of x, in order ({name.upper()}_N_COLUMNS = {m + p_lin}):",
    ]
    for i, d in enumerate(input_docs):
        H.append(f" *   x[{i}] = {_comment(d)}  (basis input)")
    for j, d in enumerate(lin_docs):
        H.append(f" *   x[{m + j}] = {_comment(d)}  (linear term, coefficient {float(c[j])!r})")
    H.append(" *")
    H += _basis_doc(basis, input_docs)
    H += [
        " *",
        f" * Precision: {num.t}. Cost per {name}_predict call: {flops['predict']} flops "
        f"(+, *, /) and {trans['sin']} sin, {trans['cos']} cos, {trans['exp']} exp.",
    ]
    if law is not None:
        H += [" *", " * Online law compiled into " + f"{name}_learn:"] + _law_doc(law)
        H.append(f" *   {_comment(law['bound'])}")
    H += [
        " */",
        "",
        f"typedef {num.t} {T};",
        "",
        f"#define {P}_N_INPUTS {m}      /* basis inputs */",
        f"#define {P}_N_LINEAR {p_lin}      /* linear regressors after them */",
        f"#define {P}_N_COLUMNS {m + p_lin}     /* length of x */",
        f"#define {P}_N_NEURONS {nb}    /* length of phi and of W */",
        "",
        "/* phi(x[0:N_INPUTS]) into phi[0:N_NEURONS]. */",
        f"void {name}_features(const {T} *x, {T} *phi);",
        "/* The fitted model at x[0:N_COLUMNS] (weights as compiled constants). */",
        f"{T} {name}_predict(const {T} *x);",
        "/* y[k] = predict(X + k N_COLUMNS) for k < n (X row-major). */",
        f"void {name}_predict_batch(size_t n, const {T} *X, {T} *y);",
    ]
    if law is not None:
        H += [
            "",
            f"#define {P}_ADAPTATION_GAIN {num.lit(law['adaptation_gain'])}",
            f"#define {P}_SIGMA {num.lit(law['sigma'])}",
            f"#define {P}_KAPPA {num.lit(law['kappa'])}",
            f"#define {P}_W_MAX {num.lit(law['w_max'])}",
            f"#define {P}_DEAD_ZONE {num.lit(law['dead_zone'])}",
            "",
            "/* Adaptive weights of the basis neurons, owned by the caller. */",
            f"typedef struct {{ {T} w[{P}_N_NEURONS]; }} {name}_weights;",
            "/* W = the fitted weights. */",
            f"void {name}_weights_init({name}_weights *W);",
            "/* The model at x with the weights W (linear coefficients as fitted). */",
            f"{T} {name}_predict_w(const {name}_weights *W, const {T} *x);",
            "/* Returns predict_w(W, x), then one step of the online law over dt seconds with",
            " * the error signal r (the filtered tracking error e' + lambda e of a PD + FSNN",
            " * controller, or y_measured - y_predicted for plain LMS with eta = F dt). */",
            f"{T} {name}_learn({name}_weights *W, const {T} *x, {T} r, {T} dt);",
        ]
    H += ["", "#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {P}_H */", ""]

    # ---------------------------------------------------------------- source
    S = _preamble("FSNN friction compensator")
    S += [f'#include "{name}.h"', "", "#include <math.h>", ""]
    S += _array(num, f"{T} {name}_W", w, basis.feature_names())
    if p_lin:
        S += _array(num, f"{T} {name}_C", c, list(linear))
    S.append("")
    S += _features_function(basis, num, name, input_docs)
    S.append("")

    def dot_lines(wexpr: str) -> list[str]:
        L = [
            f"    {T} phi[{nb}];",
            f"    {T} y = {num.lit(0.0)};",
            "    int i;",
            f"    {name}_features(x, phi);",
            f"    for (i = 0; i < {nb}; ++i) y += {wexpr}[i] * phi[i];",
        ]
        if p_lin:
            L += [
                "    {",
                f"        {T} yl = {num.lit(0.0)};",
                f"        for (i = 0; i < {p_lin}; ++i) yl += {name}_C[i] * x[{m} + i];",
                "        y += yl;",
                "    }",
            ]
        return L

    S += [f"{T} {name}_predict(const {T} *x)", "{"] + dot_lines(f"{name}_W") + ["    return y;", "}", ""]
    S += [
        f"void {name}_predict_batch(size_t n, const {T} *X, {T} *y)",
        "{",
        "    size_t k;",
        f"    for (k = 0; k < n; ++k) y[k] = {name}_predict(X + k * {m + p_lin});",
        "}",
    ]
    if law is not None:
        S += [
            "",
            f"void {name}_weights_init({name}_weights *W)",
            "{",
            "    int i;",
            f"    for (i = 0; i < {nb}; ++i) W->w[i] = {name}_W[i];",
            "}",
            "",
            f"{T} {name}_predict_w(const {name}_weights *W, const {T} *x)",
            "{",
        ]
        S += dot_lines("W->w") + ["    return y;", "}", ""]
        S += [f"{T} {name}_learn({name}_weights *W, const {T} *x, {T} r, {T} dt)", "{"]
        S += dot_lines("W->w")
        S += _law_block(num, name, law, nb, "W->w", "dt", "    ")
        S += ["    return y;", "}"]
    S.append("")
    header, source = "\n".join(H), "\n".join(S)
    hp, cp = _write_pair(out_dir, name, header, source)
    info = {
        "target": target,
        "inputs": [{"name": nm, "unit": units.get(nm) or None, "domain": list(basis.domain[i])}
                   for i, nm in enumerate(inputs)],
        "linear": [{"name": nm, "unit": units.get(nm) or None, "coefficient": float(c[j])}
                   for j, nm in enumerate(linear)],
    }
    return ExportResult(
        name=name, kind="model", header=hp, source=cp, float32=bool(float32), n_inputs=m,
        n_linear=p_lin, n_neurons=nb, flops=flops, transcendentals=trans,
        header_bytes=len(header.encode()), source_bytes=len(source.encode()),
        functions=tuple(funcs), law=law, info=info,
    )


# ---------------------------------------------------------------------------- controller export
def _same_basis(a: FourierBasis, b: FourierBasis) -> bool:
    for x, y in zip(a.kernel_args(), b.kernel_args()):
        if not np.array_equal(np.asarray(x), np.asarray(y)):
            return False
    return True


def export_controller_c(
    scenario: Any,
    out_dir: str | os.PathLike[str],
    *,
    name: str = "fsnn_ctrl",
    float32: bool = False,
    initial_weights: Any = None,
) -> ExportResult:
    """Export a scenario's PD (+ FSNN) control law as C: one ``step`` per controller sample.

    Writes ``NAME.h`` / ``NAME.c`` with ``NAME_measurement {q, q_dot}``,
    ``NAME_reference {q_d, q_d_dot, q_d_ddot}``, ``NAME_state`` (the adaptive weights
    ``w`` and the last step's ``tau_pd, tau_fsnn, r, e, e_dot, k_velocity``),
    ``void NAME_init(NAME_state *s)`` and
    ``NAME_real NAME_step(NAME_state *s, const NAME_measurement *m, const NAME_reference *ref)``
    returning the torque (N m, saturated at the plant's torque limit).

    ``step`` computes exactly what the sim stage's controller computes at one instant
    (:func:`fsnn_toolbox.sim._kernels.control_law`): ``e = q_d - q``, ``r = e' + lam e``,
    ``tau = J_hat (q_d'' + lam e') + B_hat (q_d' + lam e) + W^T phi(x) + K_v r``, then one
    explicit-Euler step of the scenario's weight law over the sample period
    ``NAME_SAMPLE_PERIOD`` (the scenario's ``sample_period`` when sampled, its step ``h``
    for a continuous-time scenario): call it once per period.

    Parameters
    ----------
    scenario : Scenario, path-like or str
        A scenario, a scenario TOML file or the name of a shipped one; its controller
        kind must be one of :data:`SUPPORTED_CONTROLLERS` and its time mode
        ``continuous`` or ``sampled``.
    out_dir : path-like
        Folder to write into.
    name : str
        Prefix (a C identifier).
    float32 : bool
        ``float`` arithmetic.
    initial_weights : array_like, path-like, SavedModel or FSNNRegressor, optional
        ``W`` at ``init`` (default zeros, as the simulator starts).  A model must have
        the same basis (harmonics, form, domains, base frequencies, jump neurons) and no
        linear terms: a compensator fitted offline that keeps learning on the target.

    Returns
    -------
    ExportResult

    Raises
    ------
    ConfigError
        A controller kind or time mode that cannot be exported, or a model whose basis
        differs from the scenario's.
    """
    from ..sim.scenario import Scenario, load_scenario
    from ..sim.simulator import pack_scenario

    owner = "export_controller_c"
    name = _check_name(name, owner)
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(str(scenario))
    ctrl = sc.controller
    if ctrl.kind not in SUPPORTED_CONTROLLERS:
        raise ConfigError(f"{sc.name}: controller.kind {ctrl.kind!r} cannot be exported "
                          f"(supported: {list(SUPPORTED_CONTROLLERS)})")
    if sc.time.mode == "rk4":
        raise ConfigError(f"{sc.name}: time.mode 'rk4' integrates the weights continuously; export "
                          "needs a discrete law: use time.mode 'sampled' or 'continuous'")
    pk = pack_scenario(sc)
    kv, lam, jh, bh = (float(v) for v in pk.cp[:4])
    tmax = float(pk.pp[2])
    sps = int(pk.tb[2])
    h = float(pk.tf[0])
    dt = h * sps if pk.tb[1] == 2 else h
    basis = pk.basis
    nb = 0 if basis is None else basis.n_neurons
    num = _Num(bool(float32))
    P = name.upper()
    T = f"{name}_real"
    w0 = np.zeros(nb)
    if initial_weights is not None:
        if basis is None:
            raise ConfigError(f"{sc.name}: controller.kind {ctrl.kind!r} has no FSNN weights to initialise")
        if isinstance(initial_weights, (str, os.PathLike, SavedModel, FSNNRegressor)):
            est, _, lin, _, _ = _as_model(initial_weights, owner)
            if lin:
                raise ConfigError(f"{sc.name}: the model has linear terms {lin}; a controller's FSNN has none")
            if not _same_basis(est.basis_, basis):
                raise ConfigError(
                    f"{sc.name}: the model's basis ({est.basis_.n_neurons} neurons, domains "
                    f"{[list(d) for d in est.basis_.domain]}) differs from the controller's "
                    f"({nb} neurons, domains {[list(d) for d in basis.domain]})"
                )
            w0 = np.asarray(est.weights_[:nb], dtype=float)
        else:
            w0 = np.asarray(initial_weights, dtype=float).ravel()
            if w0.shape != (nb,) or not np.all(np.isfinite(w0)):
                raise param_error(owner, "initial_weights", f"{nb} finite numbers", initial_weights)
    law: dict[str, Any] | None = None
    if basis is not None:
        assert pk.learning is not None
        F = float(pk.gains[0]) if pk.gains.size else 0.0
        law = {
            "adaptation_gain": F,
            "sigma": float(pk.lawp[0]),
            "kappa": float(pk.lawp[1]),
            "w_max": float(pk.lawp[2]),
            "dead_zone": float(pk.lawp[3]),
            "sample_period": dt,
            "kinds": _law_kinds(sc.law),
            "bound": pk.learning.bound_used,
        }
    inputs = list(ctrl.inputs) if basis is not None else []
    input_docs = [f"{nm} [{_SIGNAL_UNITS[nm]}]" for nm in inputs]

    # flops of one step
    fl = 1 + 1 + 2 + 1  # e, e', r, K_v r
    if ctrl.kind != "pd":
        fl += 3 + 3 + 2 + 2  # J_hat(..), B_hat(..), the two additions, k
    trans = {"sin": 0, "cos": 0, "exp": 0}
    if basis is not None and law is not None:
        ff, trans = feature_flops(basis)
        fl += ff + 2 * nb + 3 + 1 + _law_flops(law, nb)  # dot (4 partial sums), tau += W^T phi
    flops = {"step": fl}

    kind_text = {
        "pd": "PD on the filtered error: tau = K_v r",
        "inverse_dynamics": "partial inverse dynamics + PD: tau = J_hat (q_d'' + lam e') + "
                            "B_hat (q_d' + lam e) + K_v r",
        "pd_fsnn": "PD + FSNN: tau = J_hat (q_d'' + lam e') + B_hat (q_d' + lam e) + W^T phi(x) + K_v r",
    }[ctrl.kind]
    H = _preamble(f"control law of scenario {_comment(sc.name)}")
    H += [
        f"#ifndef {P}_H",
        f"#define {P}_H",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        "/*",
        f" * {kind_text},",
        " * with e = q_d - q [rad], e' = q_d' - q' [rad/s], r = e' + lam e [rad/s];",
        f" * K_v = {kv!r} N m s/rad, lam = {lam!r} 1/s, J_hat = {jh!r} kg m^2, B_hat = {bh!r} N m s/rad.",
    ]
    if math.isfinite(tmax):
        H.append(f" * The torque is saturated at +-{tmax!r} N m (the plant's torque limit).")
    else:
        H.append(" * No torque limit (the scenario's plant has none).")
    k_vel = kv if ctrl.kind == "pd" else kv + jh * lam
    factor = (k_vel + float(pk.pp[1])) * dt / float(pk.pp[0])
    H += [
        f" * Call {name}_step once per sample period {name.upper()}_SAMPLE_PERIOD = {dt!r} s",
        f" * (the scenario's {'sample period' if pk.tb[1] == 2 else 'integration step h of its continuous-time controller'}).",
    ]
    if pk.tb[1] != 2:
        H += [
            " * The scenario simulates a continuous-time controller (its velocity feedback acts",
            " * inside each step); run with a zero-order hold at this period it is the sampled loop.",
        ]
    H += [
        f" * Sampled r-loop factor (K_v + J_hat lam + B) T / J = {factor:.4g} with the plant's J and B"
        + (" (< 2: stable)." if factor < 2 else ": >= 2, the sampled loop is UNSTABLE at this period."),
        " * Units: q rad, q_dot rad/s, q_d rad, q_d_dot rad/s, q_d_ddot rad/s^2, torque N m.",
    ]
    if basis is not None and law is not None:
        H += [" *", " * FSNN:"] + _basis_doc(basis, input_docs)
        H += [" *", " * Weight law, once per step after the torque is computed (W is in the state):"]
        H += _law_doc(law)
        H.append(f" *   with dt = {name.upper()}_SAMPLE_PERIOD; {_comment(law['bound'])}")
        if initial_weights is not None:
            H.append(" *   W starts from the weights given at export (see the .c file).")
        else:
            H.append(" *   W starts from zero, as in the simulator.")
    H += [
        f" * Cost per {name}_step call: {fl} flops (+, *, /) and {trans['sin']} sin, "
        f"{trans['cos']} cos, {trans['exp']} exp.",
        " */",
        "",
        f"typedef {num.t} {T};",
        "",
        f"#define {P}_SAMPLE_PERIOD {num.lit(dt)}  /* s */",
        f"#define {P}_N_NEURONS {nb}",
        f"#define {P}_KV {num.lit(kv)}",
        f"#define {P}_LAMBDA {num.lit(lam)}",
        "",
        f"typedef struct {{ {T} q; {T} q_dot; }} {name}_measurement;  /* rad, rad/s */",
        f"typedef struct {{ {T} q_d; {T} q_d_dot; {T} q_d_ddot; }} {name}_reference;  "
        "/* rad, rad/s, rad/s^2 */",
        "typedef struct {",
    ]
    if nb:
        H.append(f"    {T} w[{nb}];      /* adaptive FSNN weights W (N m) */")
    H += [
        f"    {T} tau_pd;     /* last step: K_v r, N m */",
        f"    {T} tau_fsnn;   /* last step: W^T phi(x) before the update, N m */",
        f"    {T} r;          /* last step: r, rad/s */",
        f"    {T} e;          /* last step: e, rad */",
        f"    {T} e_dot;      /* last step: e', rad/s */",
        f"    {T} k_velocity; /* last step: velocity-feedback gain inside tau (0 when saturated), N m s/rad */",
        f"}} {name}_state;",
        "",
        "/* Initial state: W as exported, diagnostics zero. */",
        f"void {name}_init({name}_state *s);",
        "/* One controller sample: returns the torque (N m) and updates the state. */",
        f"{T} {name}_step({name}_state *s, const {name}_measurement *m, const {name}_reference *ref);",
        "",
        "#ifdef __cplusplus",
        "}",
        "#endif",
        "",
        f"#endif /* {P}_H */",
        "",
    ]

    S = _preamble(f"control law of scenario {_comment(sc.name)}")
    S += [f'#include "{name}.h"', "", "#include <math.h>", ""]
    if nb and basis is not None:
        S += _array(num, f"{T} {name}_W0", w0, basis.feature_names())
        S.append("")
        S += _features_function(basis, num, name, input_docs)
        S.append("")
    S += [f"void {name}_init({name}_state *s)", "{"]
    if nb:
        S += ["    int i;", f"    for (i = 0; i < {nb}; ++i) s->w[i] = {name}_W0[i];"]
    zero = num.lit(0.0)
    S += [
        f"    s->tau_pd = {zero};", f"    s->tau_fsnn = {zero};", f"    s->r = {zero};",
        f"    s->e = {zero};", f"    s->e_dot = {zero};", f"    s->k_velocity = {zero};", "}", "",
        f"{T} {name}_step({name}_state *s, const {name}_measurement *m, const {name}_reference *ref)",
        "{",
        f"    const {T} lam = {num.lit(lam)};",
        f"    const {T} kv = {num.lit(kv)};",
        f"    {T} e = ref->q_d - m->q;",
        f"    {T} ed = ref->q_d_dot - m->q_dot;",
        f"    {T} r = ed + lam * e;",
        f"    {T} tau_pd = kv * r;",
        f"    {T} tau_ad = {zero};",
        f"    {T} k = kv;",
        f"    {T} tau;",
    ]
    if ctrl.kind == "pd":
        S.append("    tau = tau_pd;")
    else:
        S += [
            f"    tau = {num.lit(jh)} * (ref->q_d_ddot + lam * ed) + {num.lit(bh)} * (ref->q_d_dot + lam * e)"
            " + tau_pd;",
            f"    k = kv + {num.lit(jh)} * lam;",
        ]
    if nb and law is not None:
        S += [
            "    {",
            f"        {T} xin[{len(inputs)}];",
            f"        {T} phi[{nb}];",
            "        int i;",
        ]
        for i, nm in enumerate(inputs):
            S.append(f"        xin[{i}] = {_SIGNAL_EXPR[nm]};")
        S += [
            f"        {name}_features(xin, phi);",
        ]
        # four partial sums in the order of the sim stage's control_law (bit-identical tau)
        n4 = nb - nb % 4
        S += [
            "        {",
            f"            {T} s0 = {num.lit(0.0)}, s1 = {num.lit(0.0)}, s2 = {num.lit(0.0)}, s3 = {num.lit(0.0)};",
            f"            for (i = 0; i < {n4}; i += 4) {{",
            "                s0 += s->w[i] * phi[i];",
            "                s1 += s->w[i + 1] * phi[i + 1];",
            "                s2 += s->w[i + 2] * phi[i + 2];",
            "                s3 += s->w[i + 3] * phi[i + 3];",
            "            }",
            f"            for (i = {n4}; i < {nb}; ++i) s0 += s->w[i] * phi[i];",
            "            tau_ad = (s0 + s1) + (s2 + s3);",
            "        }",
            "        tau += tau_ad;",
        ]
        S += _law_block(num, name, law, nb, "s->w", num.lit(dt), "        ")
        S.append("    }")
    if math.isfinite(tmax):
        S += [
            f"    if (tau > {num.lit(tmax)}) {{",
            f"        tau = {num.lit(tmax)};",
            f"        k = {zero};",
            f"    }} else if (tau < {num.lit(-tmax)}) {{",
            f"        tau = {num.lit(-tmax)};",
            f"        k = {zero};",
            "    }",
        ]
    S += [
        "    s->tau_pd = tau_pd;",
        "    s->tau_fsnn = tau_ad;",
        "    s->r = r;",
        "    s->e = e;",
        "    s->e_dot = ed;",
        "    s->k_velocity = k;",
        "    return tau;",
        "}",
        "",
    ]
    header, source = "\n".join(H), "\n".join(S)
    hp, cp = _write_pair(out_dir, name, header, source)
    info = {
        "scenario": sc.name,
        "controller": ctrl.kind,
        "sample_period_s": dt,
        "time_mode": sc.time.mode,
        "inputs": [{"name": nm, "unit": _SIGNAL_UNITS[nm],
                    "domain": list(basis.domain[i]) if basis is not None else None}
                   for i, nm in enumerate(inputs)],
        "torque_limit_Nm": tmax if math.isfinite(tmax) else None,
        "sampled_loop_factor": factor,
    }
    return ExportResult(
        name=name, kind="controller", header=hp, source=cp, float32=bool(float32),
        n_inputs=len(inputs), n_linear=0, n_neurons=nb, flops=flops, transcendentals=trans,
        header_bytes=len(header.encode()), source_bytes=len(source.encode()),
        functions=(f"{name}_init", f"{name}_step") + ((f"{name}_features",) if nb else ()),
        law=law, info=info,
    )
