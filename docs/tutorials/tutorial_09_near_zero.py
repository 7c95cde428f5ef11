"""
9. Friction near zero velocity: the stick band, the Stribeck region, the replay
================================================================================

Friction matters most where the axis is slow: the static band ``[F(0-), F(0+)]`` decides
where it sticks and breaks away, the Stribeck dip how it slips, and both decide what a
simulation of the logged loop does.  Samples far from zero say little about them.

On the shipped brake-wheel log (``datasets/brake_wheel.csv``: a 17-bit encoder, 0.005 N m
torque noise, a sampled PD loop; the generator's true static band is +-1.2 N m) this
tutorial

1. finds the stuck intervals and the slip onsets and estimates ``F(0+)``, ``F(0-)`` with
   their confidence intervals from the events;
2. fits the one-stage model (the inertia and the curve on the sliding samples, the
   transitions' windows dropped) and the two-stage model (the same inertia, then the curve
   on every sample but the stuck intervals, pinned to the events' band);
3. compares both curves with the true friction below 0.1 rad/s;
4. replays the logged loop (its multisine and sampled PD) on each fitted model.

The shape constraints of ``fsnn fit --shape`` combine with the two-stage fit (the pins join
the QP as equalities); on this log ``dissipative,monotone_from=0.2`` leaves the QP infeasible
(qpOASES says so), so they are not shown here.
"""

# %%
# The breakaway events
# --------------------
# A stuck axis does not accelerate, so the logged torque *is* the friction while it is stuck,
# and at the slip onset it is the breakaway torque.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from fsnn_toolbox.data import static_band_from_events, stick_events
from fsnn_toolbox.model.workflow import fit_dataset, load_fit_data

ROOT = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "datasets" / "brake_wheel.csv").is_file())
LOG = ROOT / "datasets" / "brake_wheel.csv"
KW = dict(target="tau_Nm", inputs=["velocity"], linear=["acceleration"])
# cutoff fs/20: the encoder's quantisation noise, differentiated twice, would bias J at fs/10
ds = load_fit_data(LOG, **KW, time="t_s", position="q_rad", cutoff=50.0,
                   extra_columns=["omega_rad_s", "friction_true_Nm"])
events = stick_events(ds.column("t_s"), ds.column("velocity"), ds.column("tau_Nm"))
band = static_band_from_events(events)
print(f"{len(events)} slip onsets; stuck: |velocity| < {events.stick_velocity:.4g} rad/s "
      f"for at least {events.min_stuck:g} s")
print(band.summary("N m"))

# %%
# One stage and two stages
# ------------------------
common = dict(**KW, exclude_transitions=0.05, n_harmonics=5, form="tensor", jump=["velocity"],
              jump_kind="stribeck")
one = fit_dataset(ds, **common)
two = fit_dataset(ds, **common, stick_band="events")


def curve(res, v):  # noqa: ANN001, ANN201
    """The fitted friction curve (the linear terms left out)."""
    return res.model.predict(np.column_stack([v, np.zeros_like(v)]))


for name, res in (("one stage", one), ("two stages", two)):
    lo, hi = curve(res, np.array([-1e-12, 1e-12]))
    print(f"{name:>10}: J = {res.model.linear_coef_[0]:.6g} kg m^2, F(0-) = {lo:+.3f}, "
          f"F(0+) = {hi:+.3f} N m")

# %%
# Below 0.1 rad/s, against the true friction
# ------------------------------------------
# The true friction is a function of the true velocity; the log's measured velocity
# ``omega_rad_s`` carries it (the derived one is smeared by the filter near a stick).
om, fr = ds.column("omega_rad_s"), ds.column("friction_true_Nm")
low = (np.abs(om) >= events.stick_velocity) & (np.abs(om) < 0.1)
for name, res in (("one stage", one), ("two stages", two)):
    err = curve(res, om[low]) - fr[low]
    print(f"{name:>10}: RMS friction error on {low.sum()} samples below 0.1 rad/s: "
          f"{np.sqrt(np.mean(err ** 2)):.3f} N m")

vg = np.linspace(-0.5, 0.5, 1001)
vg = vg[vg != 0]
fig, ax = plt.subplots(figsize=(7, 3.5))
sel = np.abs(om) < 0.5
ax.plot(om[sel], fr[sel], ".", ms=1.5, color="0.6", label="true friction (log)")
for name, res, c in (("one stage", one, "C1"), ("two stages", two, "C0")):
    ax.plot(vg, curve(res, vg), color=c, lw=1.2, label=name)
ax.axhline(band.f0_plus, color="k", ls=":", lw=0.8)
ax.axhline(band.f0_minus, color="k", ls=":", lw=0.8, label="events' band")
ax.set_xlabel("velocity [rad/s]")
ax.set_ylabel("friction [N m]")
ax.legend(fontsize=7)
fig.tight_layout()

# %%
# The logged loop, replayed on each model
# ---------------------------------------
# The log was recorded under a sampled PD controller, so the honest simulation is the same
# loop (``reports/scenarios/brake_wheel_replay_fsnn.toml``: the reference, the controller,
# the fitted model as plant).  In closed loop the position is mostly the reference; the
# tracking error ``q_d - q`` is what the friction decides, so that is what is compared.
from fsnn_toolbox.report.machine import scenario_on_model  # noqa: E402
from fsnn_toolbox.report.study import replay_fit  # noqa: E402

scenario = ROOT / "reports" / "scenarios" / "brake_wheel_replay_fsnn.toml"
with tempfile.TemporaryDirectory() as tmp:
    for name, res in (("one stage", one), ("two stages", two)):
        path = Path(tmp) / f"{name.replace(' ', '_')}.json"
        res.save(path)
        fit, what = replay_fit(scenario_on_model(scenario, path))
        print(f"{name:>10}: FIT of the tracking error {fit:.1f} %")
print(what)
