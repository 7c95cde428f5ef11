"""Issue 26's measured result: per-joint torque prediction of the UR10e on runs the fit never saw.

Protocol (fixed before looking at any validation figure):

* fit on ``ur-20_02_12-40sec_12harm.csv`` and ``ur-20_01_31-unload.csv`` (the spec
  ``datasets/ur10e/ur10e.toml``); harmonics {2, 3, 5, 8} and ridge {1e-8, 1e-6, 1e-4} chosen by
  4-fold blocked cross-validation on those two runs only; the linear-friction baseline
  (viscous + Coulomb + offset per joint) gets the same rigid-body part, the same weighted
  least squares, the same stick velocity and its own ridge by the same CV;
* validate once on ``ur-20_02_10-20sec_7harm.csv``, ``ur-20_01_31-load.csv`` (predicted with
  its payload of 2.805 kg at ``tool0``), ``ur-20_01_22-joint_1.csv`` and ``ur-20_01_22-joint_6.csv``;
* figure: per joint ``100 ||tau_hat - tau|| / ||tau||`` against the logged torque (current times
  drive gain, unfiltered).

Run from the repository root: ``python benchmarks/bench_robot.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from fsnn_toolbox.robot import fit_robot, load_robot_spec

ROOT = Path(__file__).resolve().parents[1] / "datasets" / "ur10e"
VALIDATION = [("ur-20_02_10-20sec_7harm.csv", 0.0), ("ur-20_01_31-load.csv", 2.805),
              ("ur-20_01_22-joint_1.csv", 0.0), ("ur-20_01_22-joint_6.csv", 0.0)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    spec = load_robot_spec(ROOT / "ur10e.toml")
    model = fit_robot(spec)
    t_fit = time.perf_counter() - t0
    fs, lin = model.fits["fsnn"], model.fits["linear"]
    out: dict = {"fit_runs": [r.label for r in spec.runs], "n_base": model.n_base,
                 "n_harmonics": fs.n_harmonics, "ridge": fs.ridge, "baseline_ridge": lin.ridge,
                 "fit_seconds": t_fit, "joints": list(model.joint_names), "validation": []}
    for f, m in VALIDATION:
        p = model.predict(model.read_log(ROOT / f, payload_mass=m))
        g = p.figures()
        fr, lr = np.array(g["fsnn"]["rel_err_percent"]), np.array(g["linear"]["rel_err_percent"])
        out["validation"].append({
            "log": f, "payload_mass": m, "n_samples": p.log.n_samples,
            "fsnn": fr.tolist(), "linear": lr.tolist(), "fsnn_mean": float(fr.mean()), "linear_mean": float(lr.mean()),
            "every_joint_below": bool(np.all(fr < lr)),
            "mean_reduction_percent": float(100 * (1 - fr.mean() / lr.mean()))})
    if args.json:
        print(json.dumps(out))
        return
    print(f"UR10e: fit on {', '.join(out['fit_runs'])} ({t_fit:.1f} s); {model.n_base} base parameters; "
          f"FSNN {fs.n_harmonics} harmonics, ridge {fs.ridge:g}; baseline ridge {lin.ridge:g} (CV on the fit runs)")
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


if __name__ == "__main__":
    main()
