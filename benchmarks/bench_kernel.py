"""The closed-loop kernel against a hand-written scalar loop of the same scenario (issue 17).

The hand loop is what an engineer would write for the paper's scenario alone: a sine
reference, Coulomb friction with the exact stick-slip step, the partial inverse dynamics +
``K_v r`` + the product-form FSNN on ``(q_d, q_d')`` with ``N`` fixed at compile time, the
weight law ``W' = F phi r`` by explicit Euler, the exponentials of a full step computed
once.  It keeps the toolbox kernel's floating-point operations in the same order (the
harmonic recurrence, the Kronecker product, the four partial sums of ``W . phi``), so its
final weights and state must equal the kernel's bit for bit: the script asserts it, then
times both in the same run (alternating, best of ``--repeat``) and prints

* ns per step of each and their ratio (toolbox / hand);
* GFlop/s of each on the hand loop's flop count (counted below, per step);
* the machine's measured dgemm rate (numpy ``matmul`` of two 2000 x 2000 matrices, one
  thread, in a subprocess with ``OPENBLAS_CORETYPE`` / ``OPENBLAS_L2_SIZE`` unset, which
  slow a current OpenBLAS: see the machine notes), and the loop's share of it;
* with ``--batch R``: ``simulate_batch`` on ``R`` runs of the same scenario (K_v swept,
  one thread) through the batch-major kernel (:mod:`fsnn_toolbox.sim._batch`) and through
  the per-run kernel: ns per run-step, the batch-major kernel's ratio to the hand loop
  (issue 17's goal: <= 0.4x), final weights checked bit for bit between the two.

Scenarios: ``paper_n5`` (101 neurons) and ``paper_n2`` (17 neurons), 40 s at h = 1e-4 s
(400 000 steps).  With ``--loops 1000``: 1000 such loops of paper_n5 (swept) through
``simulate_batch`` on 2 threads and on 1 (the issue's "1000 x 40 s loops in < 10 s on 2
cores" and "second core >= 1.8x").
Run: ``python benchmarks/bench_kernel.py [--repeat 5] [--batch 64] [--loops 1000]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numba as nb
import numpy as np

from fsnn_toolbox.sim import load_scenario, simulate
from fsnn_toolbox.sim.simulator import pack_scenario


def make_hand_loop(N: int):
    """The scalar loop of the paper scenario with ``N`` harmonics per input (2 inputs)."""
    K = 2 * N  # harmonic factors per input
    NW = 1 + K * K

    @nb.njit(nogil=True, fastmath=False)
    def loop(n_steps, h, J, fc, fs, A, om, ph, kv, lam, jh, bh, c_in, w_in, lo_in, hi_in, hg, w, x, wk):
        q = x[0]
        v = x[1]
        k = kv + jh * lam
        # the full step's exponentials (the velocity gain k is constant: no saturation)
        kk = k / J
        xf = kk * h
        ef = math.exp(-xf)
        em1f = -math.expm1(-xf)
        phi = wk[0:NW]
        f1 = wk[NW:NW + K]
        f2 = wk[NW + K:NW + 2 * K]
        for step in range(n_steps):
            t = step * h
            sn = math.sin(om * t + ph)
            cs = math.cos(om * t + ph)
            qd = 0.0 + A * sn
            qdd = 0.0 + A * om * cs
            qddd = 0.0 - A * om * om * sn
            e = qd - q
            ed = qdd - v
            r = ed + lam * e
            tau = jh * (qddd + lam * ed) + bh * (qdd + lam * e) + kv * r
            # the features of (q_d, q_d'), product form
            z = qd
            if z < lo_in[0]:
                z = lo_in[0]
            elif z > hi_in[0]:
                z = hi_in[0]
            th = w_in[0] * (z - c_in[0])
            c1 = math.cos(th)
            s1 = math.sin(th)
            c = c1
            s = s1
            for j in range(N):
                f1[2 * j] = c
                f1[2 * j + 1] = s
                cn = c * c1 - s * s1
                s = s * c1 + c * s1
                c = cn
            z = qdd
            if z < lo_in[1]:
                z = lo_in[1]
            elif z > hi_in[1]:
                z = hi_in[1]
            th = w_in[1] * (z - c_in[1])
            c1 = math.cos(th)
            s1 = math.sin(th)
            c = c1
            s = s1
            for j in range(N):
                f2[2 * j] = c
                f2[2 * j + 1] = s
                cn = c * c1 - s * s1
                s = s * c1 + c * s1
                c = cn
            phi[0] = 1.0
            for a in range(K):
                for b in range(K):
                    phi[1 + a * K + b] = f1[a] * f2[b]
            s0 = 0.0
            s1_ = 0.0
            s2 = 0.0
            s3 = 0.0
            n4 = NW - NW % 4
            for i in range(0, n4, 4):
                s0 += w[i] * phi[i]
                s1_ += w[i + 1] * phi[i + 1]
                s2 += w[i + 2] * phi[i + 2]
                s3 += w[i + 3] * phi[i + 3]
            for i in range(n4, NW):
                s0 += w[i] * phi[i]
            tau += (s0 + s1_) + (s2 + s3)
            a_in = tau + k * v
            for i in range(NW):
                w[i] += hg * (phi[i] * r)
            # the exact Coulomb step of J v' = a - k v - fc sign(v), sticking while |a| <= fs
            trem = h
            for _ in range(6):
                if v == 0.0:
                    if abs(a_in) <= fs:
                        break
                    sg = 1.0 if a_in > 0.0 else -1.0
                else:
                    sg = 1.0 if v > 0.0 else -1.0
                b_ = a_in - sg * fc
                tz = math.inf
                if v != 0.0 and not (abs(k) * 1e-12 * abs(v) >= abs(b_) or b_ == 0.0):
                    arg = -v / (b_ / k)
                    if arg > -1.0:
                        tt = math.log1p(arg) * J / k
                        if tt > 0.0 and math.isfinite(tt):
                            tz = tt
                vinf = b_ / k
                dt = trem if tz >= trem else tz
                xx = kk * dt
                if abs(xx) < 1e-9:
                    acc = (b_ - k * v) / J
                    q = q + v * dt + 0.5 * acc * dt * dt
                    v = v + acc * dt
                else:
                    if dt == h:
                        ee = ef
                        em = em1f
                    else:
                        ee = math.exp(-xx)
                        em = -math.expm1(-xx)
                    vn = vinf + (v - vinf) * ee
                    q = q + vinf * dt + (v - vinf) * em / kk
                    v = vn
                if tz >= trem:
                    if v * sg < 0.0:
                        v = 0.0
                    break
                v = 0.0
                trem -= tz
        x[0] = q
        x[1] = v

    return loop


def flops_per_step(N: int, m: int = 2) -> int:
    """Floating-point operations of one step of the hand loop (add, sub, mul, div; the 6
    sin/cos and the plant's exp/expm1 not counted): reference 11, control 12, features
    ``m (2 + 6 N) + 2N (2N)`` (angle, recurrence, Kronecker product), ``W . phi`` ``2 n + 3``,
    the update ``3 n``, the held torque 2, the plant's full step 12."""
    n = 1 + (2 * N) ** m
    return 11 + 12 + m * (2 + 6 * N) + (2 * N) ** m + (2 * n + 3) + 3 * n + 2 + 12


def hand_args(name: str):
    sc = load_scenario(name)
    pk = pack_scenario(sc)
    b = pk.basis
    center, omega, lo, hi, nh, form, jidx, _, _ = b.kernel_args()
    assert pk.fkind == 1 and pk.rkind == 1 and pk.ckind == 3 and pk.dkind == 0 and int(pk.tb[1]) == 0
    assert form == 0 and jidx.size == 0 and list(pk.xsel) == [2, 3] and pk.rp[1] == 1.0
    assert pk.rp[0] == 0.0 and pk.fp[4] == 0.0 and pk.pp[1] == 0.0 and pk.x0[0] == 0.0 and pk.x0[1] == 0.0
    assert np.all(pk.lawp == 0.0) and math.isinf(pk.pp[2]) and np.all(pk.gains == pk.gains[0])
    N = int(nh[0])
    h = float(pk.tf[0])
    hg = h * float(pk.gains[0])
    args = (int(pk.tb[0]), h, float(pk.pp[0]), float(pk.fp[0]), float(pk.fp[1]), float(pk.rp[2]),
            float(pk.rp[3]), float(pk.rp[4]), float(pk.cp[0]), float(pk.cp[1]), float(pk.cp[2]),
            float(pk.cp[3]), center, omega, lo, hi, hg)
    return sc, N, args, b.n_neurons


def run_hand(loop, args, nw: int, N: int, clock=time.perf_counter):
    w = np.zeros(nw)
    x = np.zeros(2)
    wk = np.zeros(nw + 4 * N)
    t0 = clock()
    loop(*args, w, x, wk)
    return clock() - t0, w, x


def _cpu(fn) -> float:
    c0 = time.process_time()
    fn()
    return time.process_time() - c0


def measure_dgemm(n: int = 2000) -> dict:
    """dgemm rate of this machine, one thread, OpenBLAS core type not forced."""
    code = f"""
import json, time, numpy as np
from threadpoolctl import threadpool_info, threadpool_limits
a = np.random.default_rng(0).standard_normal(({n}, {n})); b = a.T.copy()
with threadpool_limits(1):
    a @ b
    best = min((lambda t0: (a @ b, time.perf_counter() - t0)[1])(time.perf_counter()) for _ in range(3))
info = [{{k: d.get(k) for k in ("internal_api", "version", "architecture", "num_threads")}} for d in threadpool_info()]
print(json.dumps({{"gflops": 2 * {n}**3 / best / 1e9, "seconds": best, "blas": info}}))
"""
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench(name: str, repeat: int, batch: int, dgemm: float) -> None:
    sc, N, args, nw = hand_args(name)
    loop = make_hand_loop(N)
    run_hand(loop, args, nw, N)  # compile
    ref = simulate(sc)  # compile or load the cache
    _, w_hand, x_hand = run_hand(loop, args, nw, N)
    same_w = np.array_equal(w_hand, ref.weights)
    same_x = x_hand[0] == ref.signals[-1, 1] and x_hand[1] == ref.signals[-1, 2]
    assert same_w, f"{name}: hand loop weights differ from the kernel's (max {np.max(np.abs(w_hand - ref.weights)):.3g})"
    assert same_x, f"{name}: hand loop final state differs from the kernel's"
    th = []
    tk = []
    c0 = time.process_time()
    w0 = time.perf_counter()
    for _ in range(repeat):
        th.append(run_hand(loop, args, nw, N)[0])
        tk.append(simulate(sc).elapsed_s)
    cores = (time.process_time() - c0) / (time.perf_counter() - w0)
    # the same in CPU time of this process (less sensitive to other work on the machine)
    ch = []
    ck = []
    for _ in range(repeat):
        ch.append(run_hand(loop, args, nw, N, time.process_time)[0])
        ck.append(_cpu(lambda: simulate(sc)))
    steps = args[0]
    fl = flops_per_step(N)
    hand_ns = min(th) / steps * 1e9
    kern_ns = min(tk) / steps * 1e9
    print(f"{name}: {steps} steps x {nw} neurons, h = {args[1]:g} s; final weights and state "
          f"equal bit for bit: {same_w and same_x}")
    print(f"  hand loop       {hand_ns:7.1f} ns/step  {fl / hand_ns:5.2f} GFlop/s "
          f"({100 * fl / hand_ns / dgemm:4.1f} % of dgemm)")
    print(f"  toolbox kernel  {kern_ns:7.1f} ns/step  {fl / kern_ns:5.2f} GFlop/s "
          f"({100 * fl / kern_ns / dgemm:4.1f} % of dgemm)   RATIO kernel / hand {kern_ns / hand_ns:.2f}x "
          f"(goal <= 1.2x)")
    print(f"  ({fl} flops per step counted; best of {repeat}, alternating; median ratio "
          f"{np.median(tk) / np.median(th):.2f}x; cores obtained {cores:.2f}; load average "
          f"{os.getloadavg()[0]:.2f})")
    print(f"  CPU time: hand loop {min(ch) / steps * 1e9:.1f} ns/step, toolbox kernel (whole simulate "
          f"call) {min(ck) / steps * 1e9:.1f} ns/step: RATIO {min(ck) / min(ch):.2f}x")
    if batch:
        bench_batch(sc, batch, repeat, hand_ns, fl, dgemm, min(ch) / steps * 1e9)


def bench_batch(sc, n_runs: int, repeat: int, hand_ns: float, fl: int, dgemm: float,
                hand_cpu_ns: float) -> None:
    from fsnn_toolbox.sim import simulate_batch

    kvs = np.linspace(1.5, 3.0, n_runs)
    runs = [sc.with_overrides({"controller.kv": float(kv)}) for kv in kvs]
    simulate_batch(runs[:2], threads=1)  # compile or load the caches
    simulate_batch(runs[:2], threads=1, batch_major=False)
    t_b = []
    t_s = []
    c_b = []
    c_s = []
    for _ in range(max(1, repeat // 2)):
        c0 = time.process_time()
        rb = simulate_batch(runs, threads=1)
        c_b.append(time.process_time() - c0)
        t_b.append(rb.elapsed_s)
        c0 = time.process_time()
        rs = simulate_batch(runs, threads=1, batch_major=False)
        c_s.append(time.process_time() - c0)
        t_s.append(rs.elapsed_s)
    # the batch-major kernel with the general update in every block (the sigma W term kept:
    # the path before issue 28 part 3's leak-free update), alternating with the leak-free
    # one, best of max(2, repeat) each
    from fsnn_toolbox.sim import _batch

    c_g = []
    try:
        for _ in range(max(2, repeat)):
            _batch.LEAK_FREE = False
            c0 = time.process_time()
            rg = simulate_batch(runs, threads=1)
            c_g.append(time.process_time() - c0)
            _batch.LEAK_FREE = True
            c0 = time.process_time()
            rb = simulate_batch(runs, threads=1)
            c_b.append(time.process_time() - c0)
            t_b.append(rb.elapsed_s)
    finally:
        _batch.LEAK_FREE = True
    same_g = np.array(rg.weights).tobytes() == np.array(rb.weights).tobytes()
    same = np.array_equal(rb.weights, rs.weights)
    steps = sc.time.n_steps
    b_ns = min(t_b) / (n_runs * steps) * 1e9
    s_ns = min(t_s) / (n_runs * steps) * 1e9
    print(f"  batch-major kernel, {n_runs} runs (K_v swept), 1 thread: {b_ns:6.1f} ns per run-step "
          f"({fl / b_ns:5.2f} GFlop/s, {100 * fl / b_ns / dgemm:4.1f} % of dgemm)   RATIO batch / hand "
          f"{b_ns / hand_ns:.2f}x (goal <= 0.4x)")
    print(f"  per-run kernel on the same batch, 1 thread: {s_ns:6.1f} ns per run-step ({s_ns / b_ns:.2f}x "
          f"the batch-major); final weights equal bit for bit: {same}; load average {os.getloadavg()[0]:.2f}")
    cb = min(c_b) / (n_runs * steps) * 1e9
    cs = min(c_s) / (n_runs * steps) * 1e9
    print(f"  CPU time (whole simulate_batch call, packing included): batch-major {cb:.1f} ns per run-step, "
          f"RATIO to the hand loop {cb / hand_cpu_ns:.2f}x; per-run kernel {cs:.1f} ns ({cs / hand_cpu_ns:.2f}x)")
    cg = min(c_g) / (n_runs * steps) * 1e9
    print(f"  CPU time, batch-major with the general update (sigma W kept, as before issue 28 part 3): "
          f"{cg:.1f} ns per run-step, RATIO to the hand loop {cg / hand_cpu_ns:.2f}x; leak-free / general "
          f"{cb / cg:.2f}x; final weights equal bit for bit: {same_g}; load average {os.getloadavg()[0]:.2f}")
    assert same and same_g, "batch-major weights differ from the per-run kernel's"


def bench_loops(n_runs: int) -> None:
    """``n_runs`` loops of paper_n5 (40 s at h = 1e-4 s; K_v, the Coulomb level and the
    initial velocity swept as in bench_sim.py) through simulate_batch, 2 threads then 1."""
    from fsnn_toolbox.sim import simulate_batch

    base = load_scenario("paper_n5")
    kvs = np.linspace(1.0, 4.0, 10)
    fcs = np.linspace(5.0, 15.0, 10)
    v0s = np.linspace(-0.5, 0.5, max(1, n_runs // 100))
    runs = [base.with_overrides({"controller.kv": float(kv), "friction.fc": float(fc),
                                 "friction.fs": float(fc), "initial.q_dot": float(v0)})
            for kv in kvs for fc in fcs for v0 in v0s][:n_runs]
    simulate_batch(runs[:2], threads=1)
    out = {}
    for th in (2, 1):
        c0 = time.process_time()
        t0 = time.perf_counter()
        res = simulate_batch(runs, threads=th)
        out[th] = (time.perf_counter() - t0, time.process_time() - c0, res.elapsed_s)
    steps = base.time.n_steps
    w2, c2, k2 = out[2]
    w1, c1, k1 = out[1]
    ok = sum(s_ == "ok" for s_ in res.status)
    print(f"{len(runs)} loops of paper_n5 x {steps} steps (40 s at h = 1e-4 s), batch-major: "
          f"2 threads {w2:.1f} s wall (kernel {k2:.1f} s, {c2 / w2:.2f} cores obtained; goal < 10 s on 2 "
          f"free cores), 1 thread {w1:.1f} s (kernel {k1:.1f} s): second core x{k1 / k2:.2f} (goal >= 1.8x "
          f"on a quiet machine); CPU per run-step {c2 / (len(runs) * steps) * 1e9:.1f} ns (2 threads), "
          f"{c1 / (len(runs) * steps) * 1e9:.1f} ns (1 thread); {ok}/{len(runs)} runs ok; load average "
          f"{os.getloadavg()[0]:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--batch", type=int, default=0, help="also time the batch-major kernel on this many runs")
    ap.add_argument("--scenarios", nargs="*", default=["paper_n5", "paper_n2"])
    ap.add_argument("--loops", type=int, default=0,
                    help="then time this many 40 s paper_n5 loops at h = 1e-4 s (1000: the issue's goal)")
    a = ap.parse_args()
    d = measure_dgemm()
    api = ", ".join(f"{b['internal_api']} {b['version']} {b['architecture']}" for b in d["blas"])
    print(f"numba {nb.__version__}, numpy {np.__version__}; dgemm (2000^3, 1 thread, {api}): "
          f"{d['gflops']:.1f} GFlop/s; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for name in a.scenarios:
        bench(name, a.repeat, a.batch, d["gflops"])
    if a.loops:
        bench_loops(a.loops)


if __name__ == "__main__":
    main()
