"""Generate dependency-free C for a fitted FSNN (a compensator) or a scenario's PD + FSNN law.

The generated code mirrors the toolbox's one implementation of the basis,
:func:`fsnn_toolbox.model.kernels.phi_row`, operation for operation (clipping, the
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

The skeleton of each file (layout, functions, comments) is a Jinja template in
``fsnn_toolbox/export/templates`` (``model.h.j2``, ``model.c.j2``, ``controller.h.j2``,
``controller.c.j2``, shared macros in ``_c.j2``); every number reaches the C text through
the emitters here (:class:`_Num`: the exact float literals of one precision), and the
basis layout through :func:`_basis_context`.
"""

from __future__ import annotations

import functools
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
from ..sim.controllers import CONTROLLER_KIND_SPECS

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
#: controller kinds that can be exported (registered ``exportable``:
#: :class:`fsnn_toolbox.sim.controllers.ControllerKind`)
SUPPORTED_CONTROLLERS = tuple(n for n, k in CONTROLLER_KIND_SPECS.items() if k.exportable)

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


def _chomp(text: str) -> str:
    """A macro's lines without the last newline (the calling line supplies it)."""
    return text[:-1] if text.endswith("\n") else text


@functools.lru_cache(maxsize=2)
def _templates(float32: bool) -> Any:
    """The Jinja environment of the C skeletons (``export/templates``), with the numeric
    emitters of one precision as filters."""
    import jinja2

    num = _Num(float32)
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("fsnn_toolbox.export", "templates"),
        autoescape=False,  # C, not HTML
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters.update(lit=num.lit, paren=num.paren, fn=num.fn, repr=repr, comment=_comment,
                       fmt=format, chomp=_chomp)
    env.globals["version"] = __version__
    return env


def _render(template: str, float32: bool, **context: Any) -> str:
    return str(_templates(bool(float32)).get_template(template).render(**context))


def _basis_context(basis: FourierBasis, input_docs: Sequence[str]) -> dict[str, Any]:
    """The basis layout the templates' ``basis_doc`` and ``features`` macros print: per
    input its clip range, angle and place in the work array, per jump neuron its input."""
    center, omega, lo, hi, nh, form, jidx, jkind, jvs = basis.kernel_args()
    inputs = []
    pos = 0
    for i in range(basis.n_inputs):
        n = int(nh[i])
        k = 2 * n + (0 if form == 0 else 1)
        inputs.append({"doc": input_docs[i], "lo": float(lo[i]), "hi": float(hi[i]),
                       "center": float(center[i]), "omega": float(omega[i]), "n": n, "k": k,
                       "pos": pos, "base": pos if form == 0 else pos + 1})
        pos += k
    nf = basis.n_fourier
    jumps = [{"input": int(jidx[j]), "stribeck": int(jkind[j]) != 0, "vs": float(jvs[j]),
              "neuron": nf + j} for j in range(jidx.shape[0])]
    return {
        "form": basis.form, "n_neurons": basis.n_neurons, "n_fourier": nf,
        "n_jump": basis.n_neurons - nf, "names": list(basis.feature_names()),
        "inputs": inputs, "jumps": jumps, "n_stribeck": int(np.sum(jkind == 1)),
        "off": 1 if form == 0 else 0, "work_size": basis.work_size,
        "max_harmonics": int(np.max(nh)),
    }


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


def _law_flops(law: dict[str, Any], n: int) -> int:
    per = 3 + (2 if (law["sigma"] > 0 or law["kappa"] > 0) else 0)
    fl = 1 + per * n  # dt * F once (loop invariant)
    if law["sigma"] > 0 or law["kappa"] > 0:
        fl += 2
    if law["w_max"] > 0:
        fl += 2 * n + 1 + 1 + n  # norm, w_max^2, division, scaling (when it projects)
    return fl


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

    ctx = dict(
        name=name, P=P, T=T, real=num.t, m=m, p_lin=p_lin, nb=nb, law=law, flops=flops,
        trans=trans, input_docs=input_docs, linear_docs=lin_docs, target_doc=tgt,
        coefficients=[float(v) for v in c], weights=w, linear=list(linear),
        basis=_basis_context(basis, input_docs),
    )
    header = _render("model.h.j2", num.float32, **ctx)
    source = _render("model.c.j2", num.float32, **ctx)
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
    from ..sim import layout as L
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
    kv, lam, jh, bh = (float(pk.cp[i]) for i in (L.CP_KV, L.CP_LAM, L.CP_J_HAT, L.CP_B_HAT))
    tmax = float(pk.pp[L.PP_TAU_MAX])
    sampled = int(pk.tb[L.TB_MODE]) == L.MODE_SAMPLED
    h = float(pk.tf[L.TF_H])
    dt = h * int(pk.tb[L.TB_STEPS_PER_SAMPLE]) if sampled else h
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
            "sigma": float(pk.lawp[L.LAW_SIGMA]),
            "kappa": float(pk.lawp[L.LAW_KAPPA]),
            "w_max": float(pk.lawp[L.LAW_W_MAX]),
            "dead_zone": float(pk.lawp[L.LAW_DEAD_ZONE]),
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

    k_vel = kv if ctrl.kind == "pd" else kv + jh * lam
    factor = (k_vel + float(pk.pp[L.PP_B])) * dt / float(pk.pp[L.PP_J])
    ctx = dict(
        name=name, P=P, T=T, real=num.t, scenario=sc.name, kind=ctrl.kind, kv=kv, lam=lam,
        j_hat=jh, b_hat=bh, torque_limit=tmax if math.isfinite(tmax) else None, dt=dt,
        sampled=sampled, factor=factor, nb=nb, law=law, flops=flops, trans=trans,
        initial_weights=initial_weights is not None, initial=w0, inputs=inputs,
        input_exprs=[_SIGNAL_EXPR[nm] for nm in inputs],
        basis=_basis_context(basis, input_docs) if basis is not None else None,
    )
    header = _render("controller.h.j2", num.float32, **ctx)
    source = _render("controller.c.j2", num.float32, **ctx)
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
