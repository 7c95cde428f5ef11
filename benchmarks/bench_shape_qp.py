"""The shaped least-squares QP: CasADi's qpOASES and OSQP against SciPy (issue 23).

Run:  python benchmarks/bench_shape_qp.py

The problem is the EMPS friction fit as ``fsnn fit --shape physical`` poses it (5 and 10
harmonics, a jump neuron, the mass beside the FSNN, the default 1001-point grid), on the
estimation part of ``datasets/DATA_EMPS.csv``.  Each solver gets the same normal equations and
constraints; the table gives its median wall time over ``--repeat`` solves, the objective
against qpOASES's and the largest constraint violation.  SciPy's ``trust-constr`` runs once
(on the 3001-row problem it had not finished after 13 minutes: ``--no-trust-constr``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

LOG = os.path.join(os.path.dirname(__file__), os.pardir, "datasets", "DATA_EMPS.csv")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-scipy", action="store_true")
    ap.add_argument("--no-trust-constr", action="store_true", help="SLSQP only (trust-constr took > 13 min)")
    ap.add_argument("--harmonics", type=int, nargs="+", default=[5, 10])
    a = ap.parse_args()
    from scipy.optimize import LinearConstraint, minimize

    from fsnn_toolbox.model import FSNNRegressor
    from fsnn_toolbox.model.shape import solve_shaped_normal
    from fsnn_toolbox.model.workflow import load_fit_data

    ds = load_fit_data(LOG, target="force_N", inputs=["velocity"], linear=["acceleration"], time="t_s",
                       position="qm_m", cutoff=100, edge=49, decimate=10)
    est, _ = ds.split(0.2)
    X, y = est.matrix(["velocity", "acceleration"]), est.column("force_N")
    print(f"shaped QP benchmark; load average {os.getloadavg()[0]:.2f}")
    print(f"  {'N':>3} {'weights':>7} {'rows':>5} {'solver':<13} {'median s':>9} {'objective - qpOASES':>20} "
          f"{'violation':>10}")
    for n in a.harmonics:
        m = FSNNRegressor(n, jump=[0], n_linear=1, shape="physical", period_fraction=0.5).fit(X, y)
        c = m.constraints_
        gram, rhs = m._ne.full_gram(), m._ne.rhs

        def obj(w, gram=gram, rhs=rhs):
            return float(w @ gram @ w - 2 * rhs @ w)

        ref = None
        for solver in ("qpoases", "osqp"):
            ts = []
            for _ in range(a.repeat):
                t0 = time.perf_counter()
                w, info = solve_shaped_normal(gram, rhs, c, solver=solver)
                ts.append(time.perf_counter() - t0)
            ref = obj(w) if ref is None else ref
            print(f"  {n:>3} {w.size:>7} {c.n_rows:>5} {solver:<13} {statistics.median(ts):>9.4f} "
                  f"{obj(w) - ref:>20.3g} {c.violation(w):>10.2g}")
        if a.no_scipy:
            continue
        for method in ("SLSQP",) if a.no_trust_constr else ("SLSQP", "trust-constr"):
            d = np.sqrt(np.diag(gram))
            gs, bs = gram / np.outer(d, d), rhs / d
            Gs, Es = c.G / d, c.E / d
            t0 = time.perf_counter()
            if method == "SLSQP":
                r = minimize(lambda z: z @ gs @ z - 2 * bs @ z, np.zeros(d.size), jac=lambda z: 2 * (gs @ z - bs),
                             method="SLSQP", options={"maxiter": 2000, "ftol": 1e-12},
                             constraints=[{"type": "ineq", "fun": lambda z: Gs @ z - c.h, "jac": lambda z: Gs},
                                          {"type": "eq", "fun": lambda z: Es @ z - c.e, "jac": lambda z: Es}])
            else:
                r = minimize(lambda z: z @ gs @ z - 2 * bs @ z, np.zeros(d.size), jac=lambda z: 2 * (gs @ z - bs),
                             hess=lambda z: 2 * gs, method="trust-constr", options={"maxiter": 5000},
                             constraints=[LinearConstraint(Gs, c.h, np.inf), LinearConstraint(Es, c.e, c.e)])
            dt = time.perf_counter() - t0
            w = r.x / d
            print(f"  {n:>3} {w.size:>7} {c.n_rows:>5} {'scipy ' + method:<13} {dt:>9.4f} {obj(w) - ref:>20.3g} "
                  f"{c.violation(w):>10.2g}")


if __name__ == "__main__":
    main()
