"""The sim stage's one batch runner (fsnn_toolbox.sim.batch): each run's accumulators are,
bit for bit, the figures the sweep used to decode from that run's log."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fsnn_toolbox.errors import ParameterError
from fsnn_toolbox.sim import layout as L
from fsnn_toolbox.sim import load_scenario, simulate
from fsnn_toolbox.sim.batch import family_key, run_families, run_stacked, stack_runs
from fsnn_toolbox.sim.simulator import pack_scenario


def _short(name: str, **over: float) -> object:
    sc = load_scenario(name)
    d = {"time.duration": 3.0, "metrics.first_window": 0.5, "metrics.last_window": 1.5}
    if sc.time.mode != "sampled":
        d["time.step"] = 1e-3
    d.update(over)
    return sc.with_overrides(d)


def _figures_from_log(sc: object, pk: object) -> dict[str, float]:
    """The reduction of a logged run, operation for operation as the sweep did it before the
    kernel accumulated it (sequential Python floats: the same IEEE operations)."""
    res = simulate(sc, raise_on_failure=False)
    log = res.signals
    rows = log.shape[0]
    t_last = float(pk.tf[L.TF_LAST_START])
    t_eps = float(pk.fx[L.FX_T_EPS])
    dj, db = float(pk.fx[L.FX_DJ]), float(pk.fx[L.FX_DB])
    lam = float(pk.cp[L.CP_LAM])
    rs = np.zeros(3)
    from fsnn_toolbox.sim import _kernels as K

    emax = rmax = epsr = s_tau = tmax = 0.0
    stuck = 0
    for j in range(rows):
        t = log[j, L.LOG_T]
        tau = log[j, L.LOG_TAU]
        s_tau += tau * tau
        tmax = max(tmax, abs(tau))
        stuck += log[j, L.LOG_Q_DOT] == 0.0
        if t >= t_eps:
            K.signal_eval.py_func(pk.rkind, pk.rp, t, rs)
            d = abs(log[j, L.LOG_FRICTION] - log[j, L.LOG_TAU_FSNN] - log[j, L.LOG_DISTURBANCE]
                    + dj * (rs[2] + lam * log[j, L.LOG_E_DOT]) + db * (rs[1] + lam * log[j, L.LOG_E]))
            if d > epsr:
                epsr = d
        if t >= t_last:
            emax = max(emax, abs(log[j, L.LOG_E]))
            rmax = max(rmax, abs(log[j, L.LOG_R]))
    vmax = max(abs(v) for v in log[:, L.LOG_Q_DOT])
    vth = 0.01 * vmax
    qlo, qhi, nsl, t1, t2, run = math.inf, -math.inf, 0, math.nan, math.nan, 0
    for j in range(rows):
        t = log[j, L.LOG_T]
        if abs(log[j, L.LOG_Q_DOT]) <= vth:
            run += 1
        else:
            if run >= 3 and t >= t_last:
                nsl += 1
                t1 = t if nsl == 1 else t1
                t2 = t
            run = 0
        if t >= t_last:
            qlo = min(qlo, log[j, L.LOG_Q])
            qhi = max(qhi, log[j, L.LOG_Q])
    return {"n": rows, "ss_tau": s_tau, "max_tau": tmax, "n_stuck": stuck, "eps_realised": epsr,
            "max_e_last": emax, "sup_r_last": rmax, "v_max": vmax, "q_min_last": qlo, "q_max_last": qhi,
            "slips_last": nsl, "slip_first": t1, "slip_last": t2}


CASES = [
    ("paper_n2", {}),
    ("paper_pd", {}),
    ("paper_sampled_10ms", {}),
    ("paper_exact", {}),
    ("paper_n2", {"controller.inertia_estimate": 0.002, "disturbance.kind": "sine",
                  "disturbance.amplitude": 0.05, "disturbance.frequency": 3.0}),
    ("hunting_lugre_pid", {"time.duration": 12.0, "metrics.last_window": 8.0}),
]


@pytest.mark.parametrize(("name", "over"), CASES)
@pytest.mark.slow
def test_accumulators_are_the_log_figures_bit_for_bit(name: str, over: dict) -> None:
    try:
        sc = _short(name, **over)
    except Exception as exc:  # noqa: BLE001 - an override this scenario does not take
        pytest.skip(f"{name}: {exc}")
    pk = pack_scenario(sc)
    out = run_stacked(stack_runs([pk]))
    want = _figures_from_log(sc, pk)
    got = {k: float(out.column(k)[0]) for k in want}
    for k, v in want.items():
        assert (got[k] == v) or (math.isnan(got[k]) and math.isnan(v)), (k, got[k], v)
    if name == "hunting_lugre_pid":
        assert got["slips_last"] >= 2  # the case exercises the hunting count


def test_families_are_grouped_and_put_back_in_order() -> None:
    a = [_short("paper_n2", **{"controller.kv": kv}) for kv in (1.0, 2.0)]
    b = [_short("paper_pd", **{"controller.kv": kv}) for kv in (1.5, 3.0)]
    mixed = [a[0], b[0], a[1], b[1]]
    packs = [pack_scenario(s) for s in mixed]
    assert family_key(packs[0]) != family_key(packs[1])
    with pytest.raises(ParameterError, match="do not share"):
        stack_runs(packs)
    out = run_families(packs, threads=1)
    alone_a = run_stacked(stack_runs([packs[0], packs[2]]))
    alone_b = run_stacked(stack_runs([packs[1], packs[3]]))
    assert np.array_equal(out.acc[[0, 2]], alone_a.acc, equal_nan=True)
    assert np.array_equal(out.acc[[1, 3]], alone_b.acc, equal_nan=True)
    assert np.array_equal(out.weights[2], alone_a.weights[1]) and out.weights[1].size == 0
    assert np.array_equal(out.w_norm[[0, 2]], alone_a.w_norm)
