"""EMPS as the benchmark defines it, on the estimation run in the repo (issues 13 and 23).

Run:  python benchmarks/bench_emps.py               (about 10-20 minutes on 2 loaded cores)
      python benchmarks/bench_emps.py --self-check  (also: fit on 0-60 %, check on 60-80 %)
      python benchmarks/bench_emps.py --gradients   (also part 2: Jacobian cost, numba vs CasADi)

Protocol (stated once, the same for every row):

* data: ``datasets/DATA_EMPS.csv``, the benchmark's *estimation* run only.  The authors'
  pre-processing: 100 Hz zero-phase low-pass, 49 edge samples dropped, decimation by 10 for
  the one-step (least-squares) fit; simulations run at the log's 1 kHz.
* split: the first 80 % (time order) is the estimation part, the last 20 % is held back.
  Nothing is chosen by looking at the held-back part: the ridge and the smoothness weight of
  every FSNN are chosen by 5-fold *blocked* cross-validation on the estimation part
  (:func:`fsnn_toolbox.ident.select_hyperparameters`: each contiguous block left out in turn,
  the least-squares fit on the others simulated free-run over it, RMSE of the position),
  and so is the share of the base period the velocity domain spans (0.5, 0.7 or the default
  0.9: at 0.5 the first harmonic is monotone over the domain);
  the harmonics are fixed by the issue (5 and 10), the shape is ``physical`` (dissipative,
  non-decreasing beyond zero, no bias neuron).
* criteria: ``equation`` (least squares, a QP under the shape) and ``simulation`` (that,
  refined by the truncated simulation error, every step a QP under the same shape).
* score on the held-back part, reported once: free-run simulation of the position driven by
  the measured force from the part's first measured position and (derived) velocity; RMSE
  and FIT of the position **from sample 20 on** (as the nonlinear-benchmark protocol does);
  beside it the 5-parameter direction-dependent baseline fitted by the same criterion.
* runaway check: the smallest slope of the fitted friction curve over the plateau speeds
  (|v| from 50 % to 100 % of the largest estimation speed): negative means the curve feeds
  energy in there (an open-loop simulation of another run can then run away).

The benchmark's separate test run is not in the repo and is not used here; published figures
on it (dynoNet 2.64 mm, CT-SUBNET 4.61 mm, IDIM simulated about 8.4 mm) are on *that* run,
not on this held-back part.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

LOG = os.path.join(os.path.dirname(__file__), os.pardir, "datasets", "DATA_EMPS.csv")
LOAD = dict(target="force_N", inputs=["velocity"], linear=["acceleration"], time="t_s", position="qm_m",
            cutoff=100, edge=49, decimate=10, jump=["velocity"], valid_fraction=0.2)
SKIP = 20
SHAPE = "physical"
CANDIDATES = {"ridge": [0.0, 0.1, 1.0], "smoothness": [0.0, 1e-4, 1e-3], "period_fraction": [0.5, 0.7, 0.9]}


def _plateau_min_slope(model, v_est):
    from fsnn_toolbox.model.shape import curve_slopes

    vmax = float(np.max(np.abs(v_est)))
    out = []
    for a, b in ((0.5 * vmax, vmax), (-vmax, -0.5 * vmax)):
        out.append(float(curve_slopes(model.basis_, model.weights_, a, b)[1].min()))
    return min(out)


def part1(harmonics, max_nfev, log=LOG, valid_fraction=0.2, label="held-back last 20 %", free=True):
    from fsnn_toolbox.ident import identify_log, select_hyperparameters
    from fsnn_toolbox.ident.oe import simulation_error
    from fsnn_toolbox.ident.structures import DirectionDependent, FSNNStructure
    from fsnn_toolbox.model.shape import ShapeSpec
    from fsnn_toolbox.sim.forward import forward_roles

    load = {**LOAD, "valid_fraction": valid_fraction}
    rows = []
    for n in harmonics:
        t0 = time.perf_counter()
        sel = select_hyperparameters(log, CANDIDATES, criterion="simulation", n_folds=5, n_harmonics=n,
                                     shape=ShapeSpec.parse(SHAPE), **load)
        t_sel = time.perf_counter() - t0
        print(f"  N={n}: {sel.summary()} ({t_sel:.1f} s)", flush=True)
        variants = [("equation", SHAPE, sel.best), ("simulation", SHAPE, sel.best)]
        if free:
            variants.insert(0, ("equation", None, {"ridge": 0.0}))
        for crit, shape, hp in variants:
            t0 = time.perf_counter()
            kw = dict(load, n_harmonics=n, **hp)
            if shape:
                kw["shape"] = ShapeSpec.parse(shape)
            r = identify_log(log, criterion=crit, oe_max_nfev=max_nfev, **kw)
            dt = time.perf_counter() - t0
            ds = r.fit.dataset
            est, _ = ds.split(valid_fraction)
            from fsnn_toolbox.data import Dataset
            from fsnn_toolbox.ident import load_series

            series, _ = load_series(Dataset, ds.spec(), log, "force_N")
            t_split = float(r.fit.document["identification"]["simulation"]["valid_start_time"])
            k = int(np.searchsorted(series.time, t_split))
            val = series.part(k, len(series))
            roles = forward_roles(r.fit.columns, ds.units, position="qm_m")
            st = FSNNStructure(r.fit.model, r.fit.columns, roles)
            try:
                m_f = simulation_error(st, val, skip=SKIP)[0]
            except Exception:  # noqa: BLE001 - a run-away model scores nothing
                m_f = None
            dd = next(m for m in r.models if m.name == DirectionDependent().name)
            b = DirectionDependent(np.array(dd.theta))
            m_b = simulation_error(b, val, skip=SKIP)[0]
            slope = _plateau_min_slope(r.fit.model, est.column("velocity"))
            info = getattr(r.fit.model, "shape_info_", None)
            rows.append(dict(n=n, crit=crit, shape=shape or "none", hp=hp, fsnn=m_f, dd=m_b, slope=slope,
                             active=(info.active if info else {}), seconds=dt, n_val=len(val) - SKIP,
                             t_val=t_split))
            print(f"  N={n} {crit} shape={shape}: {dt:.1f} s", flush=True)
    print(f"\n1. {label}: {rows[0]['n_val']} samples at 1 kHz from t = {rows[0]['t_val']:.3f} s, free run from "
          f"its first sample, RMSE from sample {SKIP} on")
    print(f"  {'N':>2} {'criterion':<10} {'shape':<8} {'ridge':>6} {'smooth':>7} {'FSNN mm':>8} {'FIT %':>6} "
          f"{'DD mm':>6} {'FSNN/DD':>7} {'plateau min slope N s/m':>24} {'fit s':>6}  active (LS)")
    for r in rows:
        f = r["fsnn"]
        fm = f"{1e3 * f.rmse:8.3f} {f.fit_percent:6.2f}" if f is not None else f"{'blew up':>8} {'-':>6}"
        ratio = f"{f.rmse / r['dd'].rmse:7.2f}" if f is not None else f"{'-':>7}"
        print(f"  {r['n']:>2} {r['crit']:<10} {r['shape']:<8} {r['hp'].get('ridge', 0):>6g} "
              f"{r['hp'].get('smoothness', 0):>7g} {fm} {1e3 * r['dd'].rmse:6.3f} {ratio} "
              f"{r['slope']:>24.3g} {r['seconds']:>6.1f}  {r['active']}")
    return rows


def self_check(harmonics, max_nfev):
    """Fit on the first 60 % of the run, check on 60-80 % (the last 20 % is not read)."""
    import pandas as pd

    df = pd.read_csv(LOG)
    n = int(0.8 * len(df))
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "emps_first80.csv")
        df.iloc[:n].to_csv(path, index=False)
        return part1(harmonics, max_nfev, log=path, valid_fraction=0.25,
                     label="self-check: fitted on the first 60 %, scored on 60-80 % of the run", free=False)


def part2():
    from fsnn_toolbox.data import Dataset
    from fsnn_toolbox.ident import load_series, windows
    from fsnn_toolbox.ident.structures import FSNNStructure
    from fsnn_toolbox.model.workflow import fit_log
    from fsnn_toolbox.sim.forward import forward_roles

    r = fit_log(LOG, n_harmonics=5, **{k: v for k, v in LOAD.items()})
    s, _ = load_series(Dataset, r.dataset.spec(), LOG, "force_N")
    st = FSNNStructure(r.model, r.columns, forward_roles(r.columns, r.dataset.units, position="qm_m"))
    n_est = int(0.8 * len(s))
    starts, stops = windows(n_est, n_est // 4)
    th0 = st.theta.copy()
    p = th0.shape[0]

    def sim(theta):
        q, _ = st.forward(theta).simulate_windows(s.time, s.drive, starts, stops, s.position[starts],
                                                  s.velocity[starts])
        return q[:n_est]

    sim(th0)
    t0 = time.perf_counter()
    base = sim(th0)
    t_one = time.perf_counter() - t0
    t0 = time.perf_counter()
    J = np.empty((n_est, p))
    for i in range(p):
        th = th0.copy()
        h = 1e-5 * max(1.0, abs(th[i]))
        th[i] += h
        J[:, i] = (sim(th) - base) / h
    t_fd = time.perf_counter() - t0
    import subprocess
    import sys

    code = ("import time, numpy as np\n"
            "from fsnn_toolbox.sim.forward import ForwardModel\n"
            "from fsnn_toolbox.model.basis import FourierBasis\n"
            f"b = FourierBasis.from_dict({r.model.basis_.to_dict()!r})\n"
            f"fm = ForwardModel(95.0, basis=b, weights=np.array({list(th0[:-1])!r}), input_roles=('velocity',))\n"
            "t = np.arange(2000) * 1e-3; u = 40 * np.sin(3 * t)\n"
            "t0 = time.perf_counter(); fm.simulate(t, u, 0.0, 0.0); print(time.perf_counter() - t0)\n")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    t_py = float(out.stdout.strip()) * n_est / 2000 if out.returncode == 0 else float("nan")
    print(f"\n2. gradients of the truncated simulation error ({starts.shape[0]} windows, {n_est} samples, "
          f"{p} parameters)")
    print(f"  numba: one window simulation {1e3 * t_one:.1f} ms; forward-difference Jacobian {1e3 * t_fd:.0f} ms "
          f"({p} runs); the same code in plain Python (NUMBA_DISABLE_JIT=1, scaled from 2000 samples): "
          f"{t_py:.1f} s per simulation (x{t_py / t_one:.0f} the numba kernel)")
    try:
        import casadi as ca
    except ImportError:
        print("  CasADi not installed: no comparison")
        return
    basis = r.model.basis_
    center, omega, lo, hi, nh, *_ = basis.kernel_args()
    nb = basis.n_neurons
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u")
    dt = ca.SX.sym("dt")
    th = ca.SX.sym("th", p)

    def fric(v):
        z = ca.fmin(ca.fmax(v, float(lo[0])), float(hi[0]))
        a = float(omega[0]) * (z - float(center[0]))
        feats = [1.0]
        for k in range(1, int(nh[0]) + 1):
            feats += [ca.cos(k * a), ca.sin(k * a)]
        feats.append(ca.sign(v))
        return sum(th[i] * feats[i] for i in range(nb))

    m = th[nb]

    def f(xx):
        return ca.vertcat(xx[1], (u - fric(xx[1])) / m)

    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    step = ca.Function("step", [x, ca.vertcat(u, dt), th], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    L = int(stops[0] - starts[0])
    acc = step.mapaccum("acc", L - 1)
    X0 = ca.MX.sym("X0", 2)
    U = ca.MX.sym("U", 2, L - 1)
    TH = ca.MX.sym("TH", p)
    traj = acc(X0, U, ca.repmat(TH, 1, L - 1))
    qtraj = traj[0, :]
    t0 = time.perf_counter()
    jf = ca.Function("window_jacobian", [X0, U, TH], [qtraj, ca.jacobian(qtraj, TH)])
    t_build = time.perf_counter() - t0
    a0 = int(starts[0])
    Ud = np.vstack([s.drive[a0:a0 + L - 1], np.diff(s.time[a0:a0 + L])])
    t0 = time.perf_counter()
    for k in range(starts.shape[0]):
        a0 = int(starts[k])
        Ud = np.vstack([s.drive[a0:a0 + L - 1], np.diff(s.time[a0:a0 + L])])
        jf([s.position[a0], s.velocity[a0]], Ud, th0)
    t_cas = time.perf_counter() - t0
    print(f"  CasADi (SX step, mapaccum, reverse/forward AD, slip only, no stick events): "
          f"build {1e3 * t_build:.0f} ms, Jacobian of all windows {1e3 * t_cas:.0f} ms: "
          f"x{t_cas / t_fd:.1f} the numba forward differences")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="N = 5 only, fewer evaluations")
    ap.add_argument("--self-check", action="store_true", help="also fit on 0-60 %%, check on 60-80 %%")
    ap.add_argument("--gradients", action="store_true", help="also part 2 (Jacobian cost)")
    ap.add_argument("--gradients-only", action="store_true")
    a = ap.parse_args()
    print(f"EMPS benchmark; load average {os.getloadavg()[0]:.2f} at start")
    harm, nfev = ((5,) if a.quick else (5, 10)), (20 if a.quick else 60)
    if not a.gradients_only:
        part1(harm, nfev)
        if a.self_check:
            self_check(harm, nfev)
    if a.gradients or a.gradients_only:
        part2()


if __name__ == "__main__":
    main()
