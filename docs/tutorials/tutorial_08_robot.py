"""
8. A real robot arm: friction of every joint of a UR10e
=======================================================

A UR10e (six joints) was logged in velocity control by S. Mamedov, D. Ivanov, D. Popov and
S. Klimchik ("Practical Aspects of Model-Based Collision Detection", Frontiers in Robotics
and AI 7:571574, 2020; see ``datasets/README.md`` for the citation and the licence note).
The joint torque is the rigid-body torque plus the joint's friction; neither is known.
``fsnn_toolbox.robot`` builds the rigid-body regressor from the URDF (Pinocchio), reduces it
to base parameters, and identifies them with each joint's friction in one least squares:
once with an FSNN of the joint velocity, once with the linear viscous + Coulomb + offset
friction of the classic IDIM.  Then both predict runs the fit never saw.

This needs Pinocchio: ``pip install 'fsnn_toolbox[robot]'``.
"""

# %%
# The spec
# --------
# The logs have no header: the spec names 1-based column numbers, the drive gains (torque
# per ampere) and the flange frame a payload hangs on.  To keep this page fast we fix the
# harmonics, the ridge, the pre-sliding elements (two Dahl states, 0.3 and 3 mrad: a
# Maxwell-slip pair that holds a joint's friction when it stops) and the load-dependent
# Coulomb term here; ``datasets/ur10e/ur10e.toml`` lets cross-validation on the fit runs
# choose them (``fsnn robot fit``: on those runs it picks this pair and the load term).
import tomllib
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from fsnn_toolbox.robot import fit_robot, robot_spec_from_dict

ROOT = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "datasets" / "ur10e").is_dir())
DATA = ROOT / "datasets" / "ur10e"
doc = tomllib.loads((DATA / "ur10e.toml").read_text())
doc["friction"].update(n_harmonics=3, ridge=1e-4, presliding=[[3e-4, 3e-3]], load=True)
print({k: doc[k] for k in ("robot", "log")})
spec = robot_spec_from_dict(doc, source=DATA / "ur10e.toml")

# %%
# Fit on two runs
# ---------------
# The 12-harmonic identification run and the unloaded run of the load/unload pair.  Each
# joint's FSNN curve is held dissipative and non-decreasing beyond 0.05 rad/s (the spec's
# ``shape``), which makes the solve a QP.
model = fit_robot(spec)
print(f"{model.n_base} base parameters")
for row in model.base_table()[:8]:
    print(f"  {row['name']:30s} {row['value']:10.4f} +- {row['std']:.4f}")
for r in model.fit_runs:
    print(r["log"], "FSNN", np.round(r["rel_err_percent"], 1), "linear", np.round(r["baseline_rel_err_percent"], 1))

# %%
# Each joint's friction
# ---------------------
# The curves against what the fit runs leave over after the identified rigid-body torque.
from fsnn_toolbox.report.robot import friction_figure, prediction_figure  # noqa: E402

logs = [model.read_log(DATA / r.path.name) for r in spec.runs]
friction_figure(model, logs)
plt.show()

# %%
# Runs the fit never saw
# ----------------------
# The 7-harmonic run, and the loaded run predicted with its payload (2.805 kg at ``tool0``).
for name, mass in [("ur-20_02_10-20sec_7harm.csv", 0.0), ("ur-20_01_31-load.csv", 2.805)]:
    pred = model.predict(model.read_log(DATA / name, payload_mass=mass))
    f = pred.figures()
    print(name, "FSNN", np.round(f["fsnn"]["rel_err_percent"], 1), "mean", round(f["fsnn"]["mean_rel_err_percent"], 2))
    print(" " * len(name), "linear", np.round(f["linear"]["rel_err_percent"], 1), "mean",
          round(f["linear"]["mean_rel_err_percent"], 2))
prediction_figure(model, pred)
plt.show()

# %%
# What this shows
# ---------------
# With the same rigid-body part, stick band and weighting, the FSNN with its pre-sliding
# memory predicts the 7-harmonic run about 15 % better than the linear friction of the
# classic IDIM, on every joint (``benchmarks/RESULTS.md``: the full cross-validated fit).  What
# the linear model misses sits at rest and at motion onset: a joint that stops keeps the
# friction it had, which a function of the velocity alone cannot give.  On the loaded run the
# wrists' error is mostly the payload's unknown centre of mass (rigid body, not friction).  The
# same commands from a shell::
#
#     fsnn robot fit datasets/ur10e/ur10e.toml -o ur10e.json
#     fsnn robot compare ur10e.json datasets/ur10e/ur-20_01_31-load.csv --payload 2.805 --json
#     fsnn robot compare ur10e.json datasets/ur10e/ur-20_02_10-20sec_7harm.csv --simulate 3
#     fsnn report reports/robots/ur10e.toml        # the HTML/PDF report with its per-joint verdict
