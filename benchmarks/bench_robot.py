"""Issue 26's measured result: per-joint torque prediction of the UR10e on runs the fit never saw.

Protocol (fixed before looking at any validation figure):

* fit on ``ur-20_02_12-40sec_12harm.csv`` and ``ur-20_01_31-unload.csv`` (the spec
  ``datasets/ur10e/ur10e.toml``); harmonics {2, 3, 5, 8}, pre-sliding distance {0, 0.3, 1, 3}
  mrad (0: no Dahl state) and ridge {1e-8, 1e-6, 1e-4} chosen by 4-fold blocked
  cross-validation on those two runs only; the linear-friction baseline
  (viscous + Coulomb + offset per joint) gets the same rigid-body part, the same weighted
  least squares, the same stick velocity and its own ridge by the same CV;
* validate once on ``ur-20_02_10-20sec_7harm.csv``, ``ur-20_01_31-load.csv`` (predicted with
  its payload of 2.805 kg at ``tool0``), ``ur-20_01_22-joint_1.csv`` and ``ur-20_01_22-joint_6.csv``;
* figure: per joint ``100 ||tau_hat - tau|| / ||tau||`` against the logged torque (current times
  drive gain, unfiltered), per validation run and pooled over the four (what
  ``fsnn robot compare MODEL.json LOG...`` prints at its top level).

``--diagnose`` adds, per validation run and joint, where the linear model's residual is (its
share of the squared error at rest |v| < 0.01, low speed < 0.1, 0.1-0.5 and > 0.5 rad/s) and
two oracles, **diagnostics only, never a choice**: (A) the fit's rigid body with a very flexible
friction (40 velocity bins, Dahl states at 0.3/1/3 mrad, offset, 8 harmonics of the joint
angle) least-squares fitted *on the validation run itself*, and (B) rigid body and that friction
both refitted on it.  What (A) leaves is out of reach of any friction model of that joint with
the fit's rigid body; the gap between (A) and (B) is rigid-body misfit.

Run from the repository root: ``python benchmarks/bench_robot.py [--json] [--diagnose]
[--model MODEL.json]`` (``--model``: a model ``fsnn robot fit datasets/ur10e/ur10e.toml``
wrote, instead of fitting again; about 9 min on a loaded 2-core machine).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from fsnn_toolbox.robot import fit_robot, load_robot_model, load_robot_spec
from fsnn_toolbox.robot.idim import relative_error

ROOT = Path(__file__).resolve().parents[1] / "datasets" / "ur10e"
VALIDATION = [("ur-20_02_10-20sec_7harm.csv", 0.0), ("ur-20_01_31-load.csv", 2.805),
              ("ur-20_01_22-joint_1.csv", 0.0), ("ur-20_01_22-joint_6.csv", 0.0)]


def _diagnose(model, log) -> dict:  # type: ignore[no-untyped-def]
    """Residual shares by speed class and the two oracles of the module docstring (one run)."""
    from fsnn_toolbox.robot.friction import presliding_state
    from fsnn_toolbox.robot.idim import RunRegressors, design_matrix

    rr = RunRegressors.build(model.arm, log, armature=model.armature)
    lin = model.fits["linear"]
    res = design_matrix(rr, model.base, lin.friction) @ lin.theta + rr.payload - log.tau
    Yb = rr.W[:, :, list(model.base.index)]
    rigid = Yb @ lin.theta[:model.n_base] + rr.payload
    n, nj = log.q.shape

    def flex(j: int) -> np.ndarray:
        v, q = log.v[:, j], log.q[:, j]
        mv = np.abs(v) >= 0.01
        cols = [np.ones(n)] + [presliding_state(q, x0) for x0 in (3e-4, 1e-3, 3e-3)]
        if mv.any():
            e = np.quantile(v[mv], np.linspace(0, 1, 41))
            cols += [((v >= a) & (v <= b) & mv).astype(float) for a, b in zip(e[:-1], e[1:])]
        cols += [f(k * q) for k in range(1, 9) for f in (np.cos, np.sin)]
        return np.column_stack(cols)

    shares, orA = [], []
    for j in range(nj):
        av = np.abs(log.v[:, j])
        tot = float(np.sum(res[:, j] ** 2))
        shares.append({k: 100 * float(np.sum(res[m, j] ** 2)) / tot for k, m in
                       (("rest", av < 0.01), ("low", (av >= 0.01) & (av < 0.1)),
                        ("mid", (av >= 0.1) & (av < 0.5)), ("high", av >= 0.5))})
        Fj = flex(j)
        y = log.tau[:, j] - rigid[:, j]
        w = np.linalg.lstsq(Fj, y, rcond=None)[0]
        orA.append(100 * float(np.linalg.norm(Fj @ w - y) / np.linalg.norm(log.tau[:, j])))
    blocks = [Yb]
    for j in range(nj):
        B = np.zeros((n, nj, flex(j).shape[1]))
        B[:, j, :] = flex(j)
        blocks.append(B)
    X = np.concatenate(blocks, axis=2).reshape(n * nj, -1)
    th = np.linalg.lstsq(X, (log.tau - rr.payload).reshape(-1), rcond=None)[0]
    orB = relative_error((X @ th).reshape(n, nj) + rr.payload, log.tau)
    return {"residual_share_percent": shares, "oracle_friction_on_val": orA, "oracle_all_on_val": orB.tolist()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--diagnose", action="store_true", help="residual by speed class and the oracles")
    ap.add_argument("--model", default=None, help="a model file of datasets/ur10e/ur10e.toml (skip the fit)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    spec = load_robot_spec(ROOT / "ur10e.toml")
    model = load_robot_model(args.model) if args.model else fit_robot(spec)
    t_fit = time.perf_counter() - t0
    fs, lin = model.fits["fsnn"], model.fits["linear"]
    out: dict = {"fit_runs": [r.label for r in spec.runs], "n_base": model.n_base,
                 "n_harmonics": fs.n_harmonics, "presliding": list(fs.presliding), "load": fs.load, "ridge": fs.ridge,
                 "baseline_ridge": lin.ridge, "fit_seconds": t_fit, "joints": list(model.joint_names),
                 "validation": []}
    pooled: dict = {"fsnn": [], "linear": [], "tau": []}
    for f, m in VALIDATION:
        p = model.predict(model.read_log(ROOT / f, payload_mass=m))
        for k in ("fsnn", "linear"):
            pooled[k].append(p.tau[k])
        pooled["tau"].append(p.log.tau)
        g = p.figures()
        fr, lr = np.array(g["fsnn"]["rel_err_percent"]), np.array(g["linear"]["rel_err_percent"])
        out["validation"].append({
            "log": f, "payload_mass": m, "n_samples": p.log.n_samples,
            "fsnn": fr.tolist(), "linear": lr.tolist(), "fsnn_mean": float(fr.mean()), "linear_mean": float(lr.mean()),
            "every_joint_below": bool(np.all(fr < lr)),
            "mean_reduction_percent": float(100 * (1 - fr.mean() / lr.mean()))})
        if args.diagnose:
            out["validation"][-1]["diagnosis"] = _diagnose(model, p.log)
    tau = np.concatenate(pooled["tau"])
    pf, pl = (relative_error(np.concatenate(pooled[k]), tau) for k in ("fsnn", "linear"))
    out["pooled"] = {"fsnn": pf.tolist(), "linear": pl.tolist(), "every_joint_below": bool(np.all(pf < pl)),
                     "mean_reduction_percent": float(100 * (1 - pf.mean() / pl.mean()))}
    if args.json:
        print(json.dumps(out))
        return
    print(f"UR10e: fit on {', '.join(out['fit_runs'])} ({t_fit:.1f} s); {model.n_base} base parameters; "
          f"FSNN {fs.n_harmonics} harmonics, pre-sliding {[1e3 * x for x in fs.presliding]} mrad, "
          f"load term {fs.load}, ridge {fs.ridge:g}; "
          f"baseline ridge {lin.ridge:g} (CV on the fit runs)")
    print("CV (mean relative error on held-out blocks of the fit runs, %): FSNN best "
          f"{min(r['score'] for r in fs.cv):.2f}, linear best {min(r['score'] for r in lin.cv):.2f}")
    head = " ".join(f"{j[:11]:>11s}" for j in model.joint_names)
    for v in out["validation"]:
        print(f"\n{v['log']} (payload {v['payload_mass']} kg, {v['n_samples']} samples), relative torque error %")
        print(f"  {'':8s}{head}   mean")
        print(f"  {'FSNN':8s}" + " ".join(f"{x:11.2f}" for x in v["fsnn"]) + f"  {v['fsnn_mean']:6.2f}")
        print(f"  {'linear':8s}" + " ".join(f"{x:11.2f}" for x in v["linear"]) + f"  {v['linear_mean']:6.2f}")
        print(f"  every joint below the baseline: {v['every_joint_below']}; six-joint mean "
              f"{v['mean_reduction_percent']:+.1f} % lower (goal: >= 15 %)")
        if "diagnosis" in v:
            d = v["diagnosis"]
            print("  linear residual share at rest / <0.1 / 0.1-0.5 / >0.5 rad/s (%): "
                  + "  ".join("/".join(f"{s[k]:.0f}" for k in ("rest", "low", "mid", "high"))
                              for s in d["residual_share_percent"]))
            print(f"  {'oracle A':8s}" + " ".join(f"{x:11.2f}" for x in d["oracle_friction_on_val"])
                  + f"  {np.mean(d['oracle_friction_on_val']):6.2f}   (fit's rigid body, friction fitted on this run)")
            print(f"  {'oracle B':8s}" + " ".join(f"{x:11.2f}" for x in d["oracle_all_on_val"])
                  + f"  {np.mean(d['oracle_all_on_val']):6.2f}   (everything refitted on this run)")
    po = out["pooled"]
    print("\npooled over the four validation runs, relative torque error %")
    print(f"  {'':8s}{head}   mean")
    print(f"  {'FSNN':8s}" + " ".join(f"{x:11.2f}" for x in po["fsnn"]) + f"  {np.mean(po['fsnn']):6.2f}")
    print(f"  {'linear':8s}" + " ".join(f"{x:11.2f}" for x in po["linear"]) + f"  {np.mean(po['linear']):6.2f}")
    print(f"  every joint below the baseline: {po['every_joint_below']}; six-joint mean "
          f"{po['mean_reduction_percent']:+.1f} % lower (goal: >= 15 %)")


if __name__ == "__main__":
    main()
