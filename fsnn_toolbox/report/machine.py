"""The report's closed-loop sections on the identified machine: the replay of the logged
loop, the real drive's gains design-checked, and the compensation study on the twin.

A recipe's ``[machine]`` table lists scenario files (relative to the recipe):

* ``replay``: scenarios with a ``[replay]`` table (the logged loop: reference and
  disturbance from the log, the drive's controller, a plant) — the section tabulates the
  simulated-against-measured force and position errors (RMS, relative, per direction) and
  draws the overlay and the error;
* ``twin``: the compensation study on the identified twin (drive alone, drive + frozen
  FSNN, drive + online FSNN from zero, warm-started...) — per reference period RMS error,
  and the time each run takes to reach its converged error;
* ``labels_replay`` / ``labels_twin``: row labels (default: the scenario names).

In every listed scenario a ``[plant] model`` and a ``[controller] initial_model`` are
replaced by the recipe's own fitted model (so the plant is the report's identification,
not a file fitted elsewhere), and an FSNN controller without ``initial_model`` (online from
zero) takes that model's basis; scenarios without those keys run as written (the
parametric baseline's replay, for instance).  The drive's gains are checked with
:func:`~fsnn_toolbox.design.cascade.check_cascade` on the fitted mass when the first replay
scenario's controller is a cascade.

"Converged error" of a twin run: the RMS tracking error of its last reference period;
the run *reaches* it at the start of the first period from which every later period's RMS
error stays within ``CONVERGED_TOLERANCE`` (10 %) of it.  The warm-started and the
from-zero FSNN are compared on a common level, 10 % above the worse of their two converged
errors: the warm start is *faster* when it gets below that level for good earlier.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .base import Figure, fmt_text, plain, rc, svg_from_figure

__all__ = ["machine_section", "machine_study", "machine_study_of", "machine_figures", "machine_html",
           "machine_rows", "MachineStudy", "scenario_on_model", "period_rms", "time_to_converged_error",
           "time_to_level", "CONVERGED_TOLERANCE"]

#: a period's RMS error within this fraction of the last period's counts as converged
CONVERGED_TOLERANCE = 0.10


def _fmt(x: Any, nd: int = 4) -> str:
    return "–" if isinstance(x, float) and not math.isfinite(x) else fmt_text(x, nd)


def _cells(rows: list[dict[str, Any]], keys: tuple[str, ...]) -> list[list[str]]:
    """The formatted cells of a table (columns ``keys``) for the template's ``grid``."""
    return [[_fmt(r[k]) for k in keys] for r in rows]


def scenario_on_model(path: Path, model_file: Path | None) -> Any:
    """The scenario at ``path`` with its model keys pointed at ``model_file``.

    Parameters
    ----------
    path : Path
        A scenario file.
    model_file : Path or None
        A fitted model file: replaces ``[plant] model`` and ``[controller] initial_model``,
        and gives an FSNN controller without ``initial_model`` its basis (None: as written).

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        The file cannot be read or is not a valid scenario.
    """
    import tomllib

    from ..errors import ConfigError
    from ..sim import scenario_from_dict

    try:
        d = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: {exc}") from None
    if model_file is not None:
        pt = d.get("plant")
        if isinstance(pt, dict) and "model" in pt:
            pt["model"] = str(model_file)
        ct = d.get("controller")
        if isinstance(ct, dict) and "initial_model" in ct:
            ct["initial_model"] = str(model_file)
        elif isinstance(ct, dict) and "inputs" in ct and ct.get("kind") in ("pd_fsnn", "cascade_fsnn"):
            # an FSNN from zero: on the fitted model's basis, so that it compares with the
            # warm-started one
            from ..sim.warmstart import BASIS_KEYS, controller_from_model

            kw = controller_from_model(model_file, {"inputs": tuple(ct["inputs"])}, str(path))
            for k in BASIS_KEYS:
                v = kw[k]
                ct[k] = [list(x) for x in v] if k == "domains" else (list(v) if isinstance(v, tuple) else v)
    return scenario_from_dict(d, source=str(path))


def period_rms(t: np.ndarray, e: np.ndarray, period: float) -> np.ndarray:
    """RMS of ``e`` over each whole period ``[k P, (k + 1) P)`` of the run.

    Parameters
    ----------
    t, e : ndarray
        Times (s) and the error.
    period : float
        ``P``, s.

    Returns
    -------
    ndarray
    """
    n = int(math.floor((t[-1] + 1e-9) / period)) if t.size else 0
    out = []
    for k in range(n):
        m = (t >= k * period - 1e-12) & (t < (k + 1) * period - 1e-12)
        out.append(float(np.sqrt(np.mean(e[m] ** 2))) if np.any(m) else math.nan)
    return np.array(out)


def time_to_converged_error(rms: np.ndarray, period: float, tol: float = CONVERGED_TOLERANCE) -> float:
    """Start time (s) of the first period from which every later period's RMS error lies
    within ``tol`` of the last period's (NaN with fewer than two periods).

    Parameters
    ----------
    rms : ndarray
        Per-period RMS errors (:func:`period_rms`).
    period : float
        ``P``, s.
    tol : float
        Relative tolerance.

    Returns
    -------
    float
    """
    if rms.size < 2 or not np.all(np.isfinite(rms)):
        return math.nan
    final = rms[-1]
    ok = np.abs(rms - final) <= tol * final
    k = rms.size - 1
    while k > 0 and ok[k - 1]:
        k -= 1
    return k * period


def time_to_level(rms: np.ndarray, period: float, level: float) -> float:
    """Start time (s) of the first period from which every period's RMS error stays at or
    below ``level`` (NaN if the last one is above it).

    Parameters
    ----------
    rms : ndarray
        Per-period RMS errors.
    period : float
        ``P``, s.
    level : float
        The error level.

    Returns
    -------
    float
    """
    if rms.size == 0 or not np.all(np.isfinite(rms)) or rms[-1] > level:
        return math.nan
    k = rms.size - 1
    while k > 0 and rms[k - 1] <= level:
        k -= 1
    return k * period


def _replay_figure(traces: list[tuple[str, dict[str, np.ndarray]]], prefix: str) -> Figure:
    import matplotlib
    from matplotlib.figure import Figure as MplFigure

    cap = ("Replay of the logged loop: measured force (black) and the simulated drive force of "
           "each plant (top); simulated minus measured (bottom).")
    with matplotlib.rc_context(rc()):  # type: ignore[arg-type]
        fig = MplFigure(figsize=(7.6, 4.4))
        ax = fig.subplots(2, 1, sharex=True)
        first = True
        for i, (label, s) in enumerate(traces):
            # every sample (not decimated): an envelope of these noisy traces thins their
            # antialiased bands visibly (a quarter of the drawn pixels change at 2x)
            if first:
                ax[0].plot(s["t"], s["force_measured"], color="k", lw=0.7, label="measured")
                first = False
            ax[0].plot(s["t"], s["force_sim"], color=f"C{i}", lw=0.6, label=label)
            ax[1].plot(s["t"], s["force_sim"] - s["force_measured"], color=f"C{i}", lw=0.5, label=label)
        ax[0].set_ylabel(plain("force"))
        ax[1].set_ylabel(plain("error"))
        ax[1].set_xlabel("t [s]")
        ax[0].legend(loc="upper right", fontsize=7)
        fig.subplots_adjust(left=0.1, right=0.98, bottom=0.12, top=0.97, hspace=0.1)
        fid = f"{prefix}-replay"
        return Figure(fid, "machine", cap, svg_from_figure(fig, fid, cap))


def _twin_figure(rows: list[dict[str, Any]], prefix: str) -> Figure:
    import matplotlib
    from matplotlib.figure import Figure as MplFigure

    cap = ("Compensation study on the identified twin: RMS tracking error of each reference "
           "period; the markers show when each run reaches its converged error.")
    with matplotlib.rc_context(rc()):  # type: ignore[arg-type]
        fig = MplFigure(figsize=(7.6, 3.2))
        ax = fig.subplots(1, 1)
        for i, r in enumerate(rows):
            rms = np.asarray(r["period_rms"], dtype=float)
            tk = np.arange(rms.size) * r["period"]
            ax.semilogy(tk, rms, "-", color=f"C{i}", lw=1.0, label=r["label"])
            tc = r["t_converged"]
            if math.isfinite(tc):
                k = int(round(tc / r["period"]))
                ax.semilogy([tc], [rms[k]], "o", color=f"C{i}", ms=4)
        ax.set_xlabel("start of the period [s]")
        ax.set_ylabel(plain("RMS e per period"))
        ax.legend(fontsize=7)
        fig.subplots_adjust(left=0.12, right=0.98, bottom=0.16, top=0.96)
        fid = f"{prefix}-twin"
        return Figure(fid, "machine", cap, svg_from_figure(fig, fid, cap))


@dataclass
class MachineStudy:
    """The simulations of a recipe's ``[machine]`` table and what the section shows of them
    (:func:`machine_study`); rendered by :func:`machine_figures` and :func:`machine_html`.

    Attributes
    ----------
    section : dict
        ``{"title", "replay": rows, "twin": rows, "gains": dict or None, "warm_faster": bool
        or None}`` (and ``"common_level"`` with a warm-started and a from-zero FSNN): what
        :func:`machine_rows` judges and ``--json`` prints.
    replay_traces : list of (str, dict)
        Each replayed plant's label and its ``replay_signals`` (``t``, ``force_measured``,
        ``force_sim``), for the figure.
    """

    section: dict[str, Any]
    replay_traces: list[tuple[str, dict[str, np.ndarray]]] = field(default_factory=list)


def machine_study(replay: list[tuple[str, Path]], twin: list[tuple[str, Path]], *,
                  model_file: Path | None = None) -> MachineStudy:
    """Simulate the replay and twin scenarios and check the drive's gains.

    Parameters
    ----------
    replay, twin : list of (label, path)
        Scenario files (labels may be empty: the scenario's name is used).
    model_file : Path, optional
        The recipe's fitted model file (replaces ``plant.model`` and
        ``controller.initial_model`` in the scenarios).

    Returns
    -------
    MachineStudy
    """
    from ..sim import simulate
    from ..sim.convergence import reference_period

    out: dict[str, Any] = {"title": "The identified machine in closed loop", "replay": [], "twin": [],
                           "gains": None, "warm_faster": None}
    traces: list[tuple[str, dict[str, np.ndarray]]] = []
    first: tuple[Any, Any] | None = None
    for label, path in replay:
        sc = scenario_on_model(path, model_file)
        res = simulate(sc, raise_on_failure=False)
        first = first or (sc, res)
        lab = label or sc.name
        sig = res.replay_signals
        if sig is not None and "force_sim" in sig:
            traces.append((lab, {k: np.asarray(sig[k]) for k in ("t", "force_measured", "force_sim")}))
        rp = res.extra.get("replay") or {}
        f, q = rp.get("force") or {}, rp.get("position") or {}
        pdir = f.get("per_direction") or {}
        plant = ("fitted model" if sc.plant.model is not None else
                 f"{sc.plant.friction.name if sc.plant.friction else 'no'} friction, J = {sc.plant.inertia:g}")
        out["replay"].append({
            "label": lab, "plant": plant, "status": res.status,
            "force_rel_pct": f.get("rel_error_pct"), "force_rms": f.get("rms"),
            "plus_pct": (pdir.get("positive") or {}).get("rel_error_pct"),
            "minus_pct": (pdir.get("negative") or {}).get("rel_error_pct"),
            "rest_pct": (pdir.get("rest") or {}).get("rel_error_pct"),
            "position_rms": q.get("rms"), "position_rel_pct": q.get("rel_error_pct")})
    if first is not None and first[0].controller.kind in ("cascade", "cascade_fsnn"):
        out["gains"] = _gains(*first)
    rows: list[dict[str, Any]] = []
    for label, path in twin:
        sc = scenario_on_model(path, model_file)
        res = simulate(sc, raise_on_failure=False)
        period, _src = reference_period(sc.reference)
        rms = period_rms(res.t, res["e"], period) if res.status == "ok" else np.array([])
        c = sc.controller
        what = ("drive alone" if not c.has_fsnn else
                ("frozen FSNN" if c.frozen else
                 ("online FSNN, warm-started" if c.initial_weights is not None and any(c.initial_weights)
                  else "online FSNN from zero")))
        rows.append({"label": label or sc.name, "what": what, "status": res.status, "period": period,
                     "period_rms": rms, "rms_first": float(rms[0]) if rms.size else math.nan,
                     "rms_last": float(rms[-1]) if rms.size else math.nan,
                     "t_converged": time_to_converged_error(rms, period),
                     "weights_settle_s": res.summary.get("weights_settle_time_s")})
    if rows:
        warm = [r for r in rows if r["what"] == "online FSNN, warm-started"]
        zero = [r for r in rows if r["what"] == "online FSNN from zero"]
        if warm and zero:
            # the common converged level: the worse of the two last-period errors, + 10 %
            level = (1 + CONVERGED_TOLERANCE) * max(warm[0]["rms_last"], zero[0]["rms_last"])
            for r in (warm[0], zero[0]):
                r["t_common_level"] = time_to_level(np.asarray(r["period_rms"]), r["period"], level)
            tw, tz = warm[0]["t_common_level"], zero[0]["t_common_level"]
            out["warm_faster"] = bool(math.isfinite(tw) and math.isfinite(tz) and tw < tz)
            out["common_level"] = level
        for r in rows:
            r.setdefault("t_common_level", math.nan)
            r["period_rms"] = r["period_rms"].tolist()
    out["twin"] = rows
    return MachineStudy(out, traces)


def machine_figures(ms: MachineStudy, prefix: str = "fig-machine") -> list[Figure]:
    """The section's figures: the replay overlay (with replays) and the twin's per-period
    errors (with twin runs).

    Parameters
    ----------
    ms : MachineStudy
    prefix : str
        HTML id prefix of the figures.

    Returns
    -------
    list of Figure
    """
    out = []
    if ms.section["replay"]:
        out.append(_replay_figure(ms.replay_traces, prefix))
    if ms.section["twin"]:
        out.append(_twin_figure(ms.section["twin"], prefix))
    return out


def machine_html(ms: MachineStudy, figures: dict[str, Any], prefix: str = "fig-machine") -> str:
    """The section's HTML (escaped text, tables, the figures).

    Parameters
    ----------
    ms : MachineStudy
    figures : dict
        Figure id -> ``{"id", "svg" (Markup), "caption"}`` (the rendered
        :func:`machine_figures`).
    prefix : str
        Their id prefix.

    Returns
    -------
    str
    """
    from .base import render_fragment

    out = ms.section
    ctx: dict[str, Any] = {"replay_rows": [], "gains_rows": None, "twin_rows": []}
    if out["replay"]:
        ctx["replay_rows"] = _cells(out["replay"], ("label", "force_rel_pct", "force_rms", "plus_pct",
                                                    "minus_pct", "rest_pct", "position_rms", "status"))
        ctx["replay_figure"] = figures[f"{prefix}-replay"]
    g = out["gains"]
    if g is not None:
        ctx["gains_text"] = g["text"]
        ctx["gains_rows"] = _cells(g["checks"], ("name", "passed", "value", "limit", "detail"))
    rows = out["twin"]
    if rows:
        level = out.get("common_level", math.nan)
        tol = format(100 * CONVERGED_TOLERANCE, "g")
        ctx["twin_text"] = (
            "The fitted model as the plant; the drive controller alone and with an FSNN compensator "
            "(frozen at the fitted weights, online from zero, online warm-started from the fit). "
            "Converged error: the RMS error of the last reference period; reached at the start of the "
            f"first period from which every later one stays within {tol} % of it. Warm start against "
            "zero: the time each needs to get, for good, below the common level "
            f"{tol} % above the worse of their two converged errors"
            + ("" if not math.isfinite(level) else " (" + _fmt(level) + ")") + "."
            + ("" if out["warm_faster"] is None else
               " The warm-started FSNN reaches its converged error "
               + ("faster than" if out["warm_faster"] else "not faster than")
               + " the one started from zero."))
        ctx["twin_rows"] = _cells(rows, ("label", "what", "rms_first", "rms_last", "t_converged",
                                         "t_common_level", "weights_settle_s", "status"))
        ctx["twin_figure"] = figures[f"{prefix}-twin"]
    html = render_fragment("machine.html.j2", **ctx)
    return html[:-1] if html.endswith("\n") else html  # the last line's newline


def machine_section(replay: list[tuple[str, Path]], twin: list[tuple[str, Path]], *,
                    model_file: Path | None = None, prefix: str = "fig-machine") -> dict[str, Any]:
    """Build the replay, drive-gains and twin-study section in one call
    (:func:`machine_study`, :func:`machine_figures`, :func:`machine_html`).

    Parameters
    ----------
    replay, twin : list of (label, path)
        Scenario files (labels may be empty: the scenario's name is used).
    model_file : Path, optional
        The recipe's fitted model file (replaces ``plant.model`` and
        ``controller.initial_model`` in the scenarios).
    prefix : str
        HTML id prefix of the figures.

    Returns
    -------
    dict
        ``{"title", "html" (escaped, inline SVG), "replay": rows, "twin": rows, "gains": dict
        or None, "warm_faster": bool or None}``.
    """
    from .base import figure_cells

    ms = machine_study(replay, twin, model_file=model_file)
    figs = figure_cells(machine_figures(ms, prefix))
    return {**ms.section, "html": machine_html(ms, figs, prefix)}


def machine_rows(sec: dict[str, Any]) -> list[Any]:
    """The verdict rows of a machine section (:func:`machine_section`).

    * ``replay_force_error``: the first replayed plant (the fitted model) reproduces the
      logged force at least as well as every other replayed plant (the parametric
      reference); only with two or more replays.
    * ``drive: <check>``: each :func:`~fsnn_toolbox.design.check_cascade` check of the drive.
    * ``warm_start_faster``: the warm-started FSNN gets below the common converged level
      before the one started from zero (with both in the twin study).

    Parameters
    ----------
    sec : dict
        The section.

    Returns
    -------
    list of VerdictRow
    """
    from .verdict import VerdictRow

    out: list[Any] = []
    rep = sec.get("replay") or []
    if len(rep) >= 2:
        first = rep[0].get("force_rel_pct")
        others = [r.get("force_rel_pct") for r in rep[1:]]
        vals = [x for x in others if x is not None and math.isfinite(x)]
        best = min(vals) if vals else math.nan
        ok = first is not None and math.isfinite(first) and math.isfinite(best) and first <= best
        out.append(VerdictRow(
            "closed loop", "replay_force_error", float(first if first is not None else math.nan), float(best),
            "%", bool(ok),
            f"relative force error of the logged loop replayed on {rep[0]['label']} <= that of the best "
            f"other replayed plant ({', '.join(str(r['label']) for r in rep[1:])})"))
    g = sec.get("gains")
    for c in (g or {}).get("checks", []):
        out.append(VerdictRow("design", f"drive: {c['name']}", float(c["value"]), float(c["limit"]), "",
                              bool(c["passed"]), str(c["detail"])))
    if sec.get("warm_faster") is not None:
        level = float(sec.get("common_level", math.nan))
        out.append(VerdictRow(
            "closed loop", "warm_start_faster", float(bool(sec["warm_faster"])), 1.0, "", bool(sec["warm_faster"]),
            f"the FSNN warm-started from the fit gets below the common converged level ({level:.4g}) for good "
            "before the one started from zero", ">="))
    return out


def _gains(sc: Any, res: Any) -> dict[str, Any]:
    """check_cascade of the scenario's drive on its plant's mass, with the friction's
    static band as the bound the loop must reject and the logged reference's speeds."""
    from ..design.cascade import check_cascade

    c = sc.controller
    pl = sc.plant
    if pl.model is not None:
        lo, hi = pl.model.static_band(0.0)
        v = np.asarray(res["q_dot"]) if res.status == "ok" else np.zeros(1)
        fr = np.abs(pl.model.friction(v[v != 0])) if np.any(v != 0) else np.zeros(1)
        eps = float(max(abs(lo), abs(hi), float(np.max(fr))))
        stat = float(max(abs(lo), abs(hi)))
    else:
        f = pl.effective_friction
        eps = float(f.breakaway) if f is not None else 0.0
        stat = eps
    qd1 = np.asarray(res["q_d_dot"]) if res.status == "ok" else np.zeros(1)
    t = np.asarray(res["t"])
    qd2 = np.gradient(qd1, t) if t.size > 2 else np.zeros(1)
    chk = check_cascade(inertia=pl.inertia, kp=float(c.kp), kv=float(c.kv), gain=float(c.gain),
                        damping=0.0, eps_bound=eps, reference_velocity_max=float(np.max(np.abs(qd1))),
                        reference_accel_max=float(np.max(np.abs(qd2))), static_friction=stat,
                        sample_time=sc.time.sample_period if sc.time.mode == "sampled" else None)
    text = (f"check_cascade on the plant's mass {pl.inertia:.6g}, kp = {c.kp:g}, kv = {c.kv:g}, gain = "
            f"{c.gain:g}: velocity gain {chk.velocity_gain:.6g}, damping ratio {chk.damping_ratio:.4g}, "
            f"error bound {chk.e_bound:.4g} (friction bound {eps:.4g}, the reference's speeds from the "
            f"log); " + ("all checks passed." if chk.passed else "failed: "
                         + ", ".join(k.name for k in chk.checks if not k.passed) + "."))
    return {"text": text, "passed": bool(chk.passed), "e_bound": chk.e_bound,
            "checks": [{"name": k.name, "passed": bool(k.passed), "value": float(k.value),
                        "limit": float(k.limit), "detail": k.detail} for k in chk.checks]}


def machine_study_of(recipe: Any, fit_result: Any) -> MachineStudy:
    """:func:`machine_study` of a recipe's ``[machine]`` scenarios on its fitted model
    (written to a temporary model file).

    Parameters
    ----------
    recipe : Recipe
    fit_result : FitResult
        The study's fit (its model is the plant).

    Returns
    -------
    MachineStudy
    """
    import tempfile

    with tempfile.TemporaryDirectory(prefix="fsnn-machine-") as tmp:
        mf = Path(tmp) / "fitted_model.json"
        fit_result.save(mf)
        return machine_study(list(recipe.machine_replay), list(recipe.machine_twin), model_file=mf)
