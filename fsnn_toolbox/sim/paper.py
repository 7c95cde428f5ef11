"""The paper's section 6 study: PD alone, PD + FSNN with 17 and 101 neurons, exact
compensation, and the alternatives behind the choices the paper leaves open.

The runs come from the scenario files shipped in ``fsnn_toolbox/sim/scenarios/``
(``paper_pd``, ``paper_n2``, ``paper_n5``, ``paper_exact``); the alternatives are
overrides of ``paper_n2`` / ``paper_n5``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._files import write_text_atomic
from .._repr import short_repr
from .scenario import Scenario, load_scenario
from .simulator import SimulationResult, sampled_loop_factor, simulate
from .transfer import TransferResult, transfer_test

__all__ = ["PaperStudy", "run_paper_study", "write_paper_study", "paper_scenario", "learning_rate_sweep",
           "PAPER_RUNS", "CHOICES", "SWEEP_FACTORS"]

#: multiples of the paper's adaptation gain F in the learning-rate sweep (``T_learn`` =
#: 0.01 s / factor under the per-sample map)
SWEEP_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)

#: (controller label, scenario name) of the study's main runs
PAPER_RUNS = (("pd", "paper_pd"), ("pd_fsnn", "paper_n2"), ("pd_fsnn", "paper_n5"),
              ("exact", "paper_exact"))

#: (label, base scenario, overrides, why it was tried)
_ALTERNATIVES: tuple[tuple[str, str, dict[str, Any], str], ...] = (
    ("inputs (q_d_dot, e)", "paper_n2",
     {"controller.inputs": ["q_d_dot", "e"], "controller.domains": [[-0.55, 0.55], [-0.1, 0.1]]},
     "section 2 of the paper: desired trajectory and error as inputs"),
    ("inputs (q_d_dot, e), N=5", "paper_n5",
     {"controller.inputs": ["q_d_dot", "e"], "controller.domains": [[-0.55, 0.55], [-0.1, 0.1]]},
     "as above with 101 neurons"),
    ("inputs (q_dot, q_d) measured velocity", "paper_n2",
     {"controller.inputs": ["q_dot", "q_d"], "controller.domains": [[-0.6, 0.6], [-0.55, 0.55]]},
     "section 5 of the paper: phi(q')"),
    ("inputs (q_dot, q_d) measured velocity, N=5", "paper_n5",
     {"controller.inputs": ["q_dot", "q_d"], "controller.domains": [[-0.6, 0.6], [-0.55, 0.55]]},
     "as above with 101 neurons"),
    ("jump neuron on q_d_dot", "paper_n2", {"controller.jump": ["q_d_dot"]},
     "the core issue's sign neuron (off in the paper's runs): 18 neurons"),
    ("jump neuron on q_d_dot, N=5", "paper_n5", {"controller.jump": ["q_d_dot"]},
     "as above, 102 neurons"),
    ("regressor adaptive, theta = [J, B, Fc]", "paper_pd",
     {"controller.kind": "regressor", "law.regressor_gains": [0.001, 0.01, 10.0]},
     "the comparison of the paper's conclusion: Slotine-Li with Y = [q_d'' + lam e', "
     "q_d' + lam e, sign(q_d')]"),
    ("tensor form", "paper_n2", {"controller.form": "tensor"},
     "the full tensor basis (single-input terms included), 25 neurons"),
    ("closed-loop learning map", "paper_n2", {"law.learning_map": "closed_loop"},
     "eta = F T / (K_v + B) instead of eta = F T: F twice as large"),
    ("sampled T = 0.01 s", "paper_sampled_10ms", {},
     "the paper's data interval as the controller period"),
    ("sampled T = 0.01 s, frictionless", "paper_sampled_10ms", {"friction": {"model": "none"}},
     "the linear instability of the sampled loop without friction's dissipation"),
    ("sampled T = 0.001 s", "paper_sampled_10ms", {"time.sample_period": 0.001},
     "a sample period that satisfies (K_v + J lam) T / J < 2"),
)


def paper_scenario(name: str) -> Scenario:
    """A shipped paper scenario by name (``paper_pd``, ``paper_n2``, ``paper_n5``,
    ``paper_exact``, ``paper_sampled_10ms``)."""
    return load_scenario(name)


def _run_record(controller: str, res: SimulationResult) -> dict[str, Any]:
    s = res.summary
    basis = res.basis
    rec: dict[str, Any] = {
        "controller": controller,
        "scenario": res.name,
        "n_harmonics": basis.n_harmonics[0] if basis is not None else None,
        "n_neurons": basis.n_neurons if basis is not None else None,
        "rms_e_first5s": s["rms_e_first"],
        "rms_e_last5s": s["rms_e_last"],
        "fsnn_friction_rmse_last5s": s["fsnn_friction_rmse_last"] if basis is not None else None,
        "weights_converged": s.get("weights_converged"),
        "weights_settle_time_s": s.get("weights_settle_time_s"),
        "settle_time_s": s.get("settle_time_s"),
        "convergence": res.extra.get("convergence"),
        "learning_gain": res.learning.adaptation_gain if (basis is not None and res.learning) else None,
        "learning_map": res.learning.mapping if (basis is not None and res.learning) else None,
        "bound_used": res.learning.bound_used if (basis is not None and res.learning) else None,
        "learning_rate": res.learning.eta if (basis is not None and res.learning) else None,
        "eta_max": res.learning.eta_max if (basis is not None and res.learning) else None,
        "max_abs_e": s["max_abs_e"],
        "w_norm_final": s["w_norm_final"] if basis is not None else None,
        "inputs": list(basis.input_names) if basis is not None else None,
        "scheme": res.scheme,
        "status": res.status,
    }
    if controller == "exact":
        rec["compensation_friction_rmse_last5s"] = s["fsnn_friction_rmse_last"]
    # RMS tracking error in consecutive 5 s windows: "does not grow"
    t = res.t
    e = res["e"]
    win = []
    w = 5.0
    k = 0
    while (k + 1) * w <= t[-1] + 1e-9:
        m = (t >= k * w - 1e-9) & (t <= (k + 1) * w + 1e-9)
        win.append(float(math.sqrt(float((e[m] ** 2).mean()))))
        k += 1
    rec["rms_e_per_5s"] = win
    return rec


@short_repr("runs", summary="summary_text")
@dataclass
class PaperStudy:
    """Result of :func:`run_paper_study`.

    Attributes
    ----------
    runs : list of dict
        One record per main run (``controller`` in ``pd, pd_fsnn, exact``, with
        ``n_harmonics, n_neurons, rms_e_first5s, rms_e_last5s`` (rad),
        ``fsnn_friction_rmse_last5s`` (N m), ``weights_converged``,
        ``settle_time_s`` (the converged time, s or None) and ``weights_settle_time_s`` (the
        weights test alone; :mod:`~fsnn_toolbox.sim.convergence`),
        ``convergence`` (the criterion and the end-of-run changes), ``learning_gain``
        (``F``), ``learning_map`` (how ``F`` was obtained, in words), ``bound_used``, ...).
    alternatives : list of dict
        The alternatives tried for the open choices, with their numbers.
    choices : dict
        The choices made where the paper is silent, and why.
    results : list of SimulationResult
        The main runs' full results (not serialised).
    duration : float
        Length of every run, s (the paper: 40).
    learning_rate_sweep : list of dict
        :func:`learning_rate_sweep`'s records.
    transfer : list of TransferResult
        :func:`~fsnn_toolbox.sim.transfer.transfer_test` on ``paper_n2`` and ``paper_n5``.
    """

    runs: list[dict[str, Any]]
    alternatives: list[dict[str, Any]]
    choices: dict[str, str]
    results: list[SimulationResult] = field(default_factory=list, repr=False)
    duration: float = 40.0
    learning_rate_sweep: list[dict[str, Any]] = field(default_factory=list)
    transfer: list[TransferResult] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``{"duration_s", "runs": [...], "alternatives": [...], "choices": {...},
        "learning_rate_sweep": [...], "transfer": [...]}``."""
        return {"duration_s": self.duration, "runs": self.runs, "alternatives": self.alternatives,
                "choices": self.choices, "learning_rate_sweep": self.learning_rate_sweep,
                "transfer": [t.to_dict() for t in self.transfer]}

    def summary_text(self) -> str:
        """A human-readable table."""
        def fmt(x: Any, f: str) -> str:
            if isinstance(x, (int, float)) and not isinstance(x, bool):
                return format(x, f)
            width = int(f.lstrip(">").split(".")[0] or 1)
            return "-".rjust(width)

        d = self.duration
        lines = [f"runs of {d:g} s; weights convergence: "
                 + (self.runs[1]["convergence"]["criterion"]["criterion"]
                    if len(self.runs) > 1 and self.runs[1].get("convergence") else "-"),
                 f"{'controller':<10} {'N':>2} {'neurons':>7} {'rms e 0-5s':>11} {'rms e last 5s':>14} "
                 f"{'fric rmse':>9} {'settle':>9} {'F':>8}"]
        for r in self.runs:
            settle = ("-" if r["weights_converged"] is None else
                      (format(r["settle_time_s"], ".2f") + " s") if r["weights_converged"] else "not conv.")
            lines.append(
                f"{r['controller']:<10} {fmt(r['n_harmonics'], '>2')} {fmt(r['n_neurons'], '>7')} "
                f"{r['rms_e_first5s'] * 1e3:>8.2f} mrad {r['rms_e_last5s'] * 1e3:>9.2f} mrad "
                f"{fmt(r['fsnn_friction_rmse_last5s'], '>9.3f')} {settle:>9} "
                f"{fmt(r['learning_gain'], '>8.3f')}")
        for r in self.runs:
            if r.get("learning_map"):
                lines.append(f"  {r['scenario']}: learning-rate mapping: {r['learning_map']}")
        if self.learning_rate_sweep:
            lines.append("learning-rate sweep (F = factor x the paper's; per-sample map, T_learn = 0.01 s / factor):")
            lines.append(f"  {'scenario':<9} {'factor':>6} {'F':>8} {'T_learn':>8} {'settle':>10} "
                         f"{'rms e last 5s':>14} {'fric rmse':>9}")
            for r in self.learning_rate_sweep:
                settle = (format(r["settle_time_s"], ".2f") + " s") if r["weights_converged"] else "not conv."
                e = r["rms_e_last5s"]
                lines.append(f"  {r['scenario']:<9} {r['factor']:>6g} {r['adaptation_gain']:>8.3f} "
                             f"{r['learning_period']:>7.4g}s {settle:>10} "
                             f"{(e * 1e3 if e is not None else float('nan')):>9.2f} mrad "
                             f"{fmt(r['fsnn_friction_rmse_last5s'], '>9.3f')}")
        for t in self.transfer:
            lines.append(t.summary_text())
        if self.alternatives:
            lines.append("alternatives:")
        for a in self.alternatives:
            settle = (format(a["settle_time_s"], ".2f") + " s") if a.get("weights_converged") else (
                "not conv." if a.get("weights_converged") is False else "-")
            lines.append(f"  {a['label']:<44} status={a['status']:<8} rms e last 5s = "
                         f"{(a['rms_e_last5s'] or float('nan')) * 1e3:8.2f} mrad  fric rmse = "
                         f"{(a['fsnn_friction_rmse_last5s'] if a['fsnn_friction_rmse_last5s'] is not None else float('nan')):7.3f}"
                         f"  settle {settle}")
        return "\n".join(lines)


CHOICES = {
    "fsnn_inputs": "(q_d, q_d_dot): the desired trajectory (paper section 2). With the measured "
                   "velocity q_dot as input the smooth fit of the friction step acts as negative "
                   "damping near q_dot = 0 and the weights do not converge; (q_d_dot, e) tracks worse "
                   "(see alternatives). The product form needs two inputs; q_d with q_d_dot puts the "
                   "data on a circle where sign(q_d_dot) is a smooth enough function of both.",
    "domains_and_base_frequency": "each input's reference range widened by 10 %; base frequency "
                                  "2 pi 0.9 / width (the domain spans 0.9 of a period: the model "
                                  "stage's default, avoiding both f(lo) = f(hi) and a singular Gram).",
    "damping": "B = 0 (the paper gives none); B_hat = B.",
    "time_base": "continuous-time controller, h = 1e-4 s, exact stick-slip plant step, weights by "
                 "explicit Euler at h, logging every 0.01 s (the paper's data interval). Sampled at "
                 "0.01 s the loop factor (K_v + J lam) T / J = 6.47 > 2 (see alternatives).",
    "learning_rate": "eta_max = 2 / ||phi||^2 per sample (structural: 1 + N^2 = 5 or 26), eta = "
                     "0.25 eta_max, F = eta / T_learn with T_learn = 0.01 s: the paper's delta rule "
                     "(eq. 7) applied once per sample of its only stated interval (0.01 s), written "
                     "as the continuous law W' = F phi r (eq. 28). In continuous time any F > 0 is "
                     "Lyapunov-stable, so this T_learn sets the learning speed and with it every "
                     "settling time; the learning_rate_sweep shows the settle time against F.",
    "convergence": "weights converged when ||W(t) - W(t-P)|| <= 0.05 ||W(t)|| and the per-period "
                   "RMS error falls by <= 5 % per period, from t_s to the end, for >= 3 periods "
                   "(P = 2 pi s, the reference period); see fsnn_toolbox.sim.convergence.",
    "transfer": "weights frozen at the end of the learning run (adaptation gain 0, the same basis), "
                "then q_d = 0.35 sin(1.4 t) (amplitude x 0.7, frequency x 1.4: both inputs stay inside "
                "the training domains) for 20 s; metrics after the first test period.",
    "pd_alone": "the paper's loop with the FSNN removed (partial inverse dynamics + K_v r).",
    "exact": "the true friction at the measured velocity (in the desired direction while at rest).",
}


def _duration(sc: Scenario, duration: float | None) -> Scenario:
    return sc if duration is None else sc.with_overrides({"time.duration": float(duration)})


def learning_rate_sweep(*, duration: float | None = None, factors: tuple[float, ...] = SWEEP_FACTORS,
                        scenarios: tuple[str, ...] = ("paper_n2", "paper_n5"),
                        progress: Callable[[float], None] | None = None) -> list[dict[str, Any]]:
    """Settle time and tracking against the adaptation gain ``F`` (the paper's runs with
    ``F`` scaled by each factor, i.e. ``T_learn = 0.01 s / factor`` under the per-sample
    map at 25 % of the maximum).

    Parameters
    ----------
    duration : float, optional
        Run length, s (default: the scenarios', 40 s).
    factors : tuple of float
        Multiples of the paper's ``F``.
    scenarios : tuple of str
        Shipped scenarios to sweep.
    progress : callable, optional
        Called with the fraction done.

    Returns
    -------
    list of dict
        One record per run: ``scenario, n_neurons, factor, adaptation_gain`` (``F``),
        ``learning_period`` (``T_learn``, s), ``status, weights_converged,
        weights_settle_time_s, settle_time_s, rms_e_last5s`` (rad), ``fsnn_friction_rmse_last5s`` (N m),
        ``weights_change_last`` (per period, relative).
    """
    out = []
    n = len(factors) * len(scenarios)
    for i, (name, fac) in enumerate((nm, f) for nm in scenarios for f in factors):
        if not (math.isfinite(fac) and fac > 0):
            from ..errors import ParameterError

            raise ParameterError(f"learning_rate_sweep: factors must be > 0, got {fac!r}")
        sc = _duration(load_scenario(name), duration)
        t0 = sc.law.learning_period or 0.01
        sc = sc.with_overrides({"law.learning_period": t0 / fac})
        res = simulate(sc, raise_on_failure=False)
        ok = res.status == "ok"
        s = res.summary
        conv = res.extra.get("convergence", {})
        out.append({
            "scenario": name, "n_neurons": res.basis.n_neurons if res.basis else None, "factor": fac,
            "adaptation_gain": res.learning.adaptation_gain if res.learning else None,
            "learning_period": t0 / fac, "status": res.status,
            "weights_converged": s["weights_converged"], "weights_settle_time_s": s["weights_settle_time_s"],
            "settle_time_s": s["settle_time_s"],
            "rms_e_last5s": s["rms_e_last"] if ok else None,
            "fsnn_friction_rmse_last5s": s["fsnn_friction_rmse_last"] if ok else None,
            "weights_change_last": conv.get("weights_change_last"),
        })
        if progress:
            progress((i + 1) / n)
    return out


def run_paper_study(*, alternatives: bool = True, duration: float | None = None, sweep: bool = True,
                    transfer: bool = True,
                    progress: Callable[[float], None] | None = None) -> PaperStudy:
    """Run the paper's section 6 (and, optionally, the alternatives, the learning-rate
    sweep and the transfer test).

    Parameters
    ----------
    alternatives : bool
        Also run the alternatives behind the open choices (12 more runs).
    duration : float, optional
        Length of every run, s (default: the paper's 40 s).  The weights' convergence is
        measured independently of it (:mod:`~fsnn_toolbox.sim.convergence`).
    sweep : bool
        Also run :func:`learning_rate_sweep` (10 runs).
    transfer : bool
        Also run :func:`~fsnn_toolbox.sim.transfer.transfer_test` on ``paper_n2`` and
        ``paper_n5`` (the learning runs last ``duration``).
    progress : callable, optional
        Called with the fraction done.

    Returns
    -------
    PaperStudy
    """
    n_sweep = len(SWEEP_FACTORS) * 2 if sweep else 0
    todo = len(PAPER_RUNS) + (len(_ALTERNATIVES) if alternatives else 0) + n_sweep + (2 if transfer else 0)
    done = 0.0

    def tick(k: float = 1.0) -> None:
        nonlocal done
        done += k
        if progress:
            progress(min(done / todo, 1.0))

    runs = []
    results = []
    for label, name in PAPER_RUNS:
        res = simulate(_duration(load_scenario(name), duration), log_weights=True)
        results.append(res)
        runs.append(_run_record(label, res))
        tick()
    alts = []
    if alternatives:
        for label, base, ov, why in _ALTERNATIVES:
            sc = load_scenario(base).with_overrides(ov) if ov else load_scenario(base)
            sc = _duration(sc, duration)
            res = simulate(sc, log_weights=True, raise_on_failure=False)
            rec = {"label": label, "why": why, "overrides": ov, "status": res.status,
                   "stopped_at_s": res.stopped_at,
                   "sampled_loop_factor": sampled_loop_factor(sc)}
            if res.status == "ok":
                r = _run_record(sc.controller.kind, res)
                rec.update({k: r[k] for k in ("rms_e_first5s", "rms_e_last5s",
                                              "fsnn_friction_rmse_last5s", "weights_converged",
                                              "weights_settle_time_s", "settle_time_s", "n_neurons",
                                              "learning_gain",
                                              "learning_map")})
                if res.learning is not None and sc.controller.kind == "regressor":
                    rec["learning_map"] = res.learning.mapping
                if sc.controller.kind == "regressor":
                    rec["fsnn_friction_rmse_last5s"] = res.summary["fsnn_friction_rmse_last"]
                    rec["theta_final"] = res.weights.tolist()
            else:
                rec.update(rms_e_first5s=None, rms_e_last5s=None, fsnn_friction_rmse_last5s=None,
                           weights_converged=False, weights_settle_time_s=None, settle_time_s=None,
                           n_neurons=None,
                           learning_gain=None,
                           learning_map=res.learning.mapping if res.learning is not None else None)
            alts.append(rec)
            tick()
    sweep_recs = learning_rate_sweep(duration=duration, progress=lambda f: None) if sweep else []
    tick(n_sweep)
    transfers = []
    if transfer:
        for name in ("paper_n2", "paper_n5"):
            transfers.append(transfer_test(name, train_duration=duration))
            tick()
    d = results[0].scenario.time.duration
    return PaperStudy(runs, alts, dict(CHOICES), results, d, sweep_recs, transfers)


def write_paper_study(study: PaperStudy, out_dir: str | Path) -> list[Path]:
    """Write each main run's signals as CSV and the study as ``paper.json``, atomically."""
    from ..data import write_log

    out = Path(out_dir)
    paths = []
    for res in study.results:
        p = out / f"{res.name}.csv"
        write_log(res.to_frame(), p)
        paths.append(p)
    from .._json import to_jsonable

    p = out / "paper.json"
    write_text_atomic(p, json.dumps(to_jsonable(study.to_dict()), indent=2, allow_nan=False) + "\n")
    paths.append(p)
    return paths
