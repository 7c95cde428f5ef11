"""Issue 25 parts 1 and 3: a logged signal's sample k acts from its own stamp on, whatever
the stamps' jitter; offset and gain on every signal kind."""

from __future__ import annotations

import numpy as np
import pytest

from fsnn_toolbox.errors import ConfigError, ResourceLimitError
from fsnn_toolbox.sim import scenario_from_dict, simulate
from fsnn_toolbox.sim.logsignal import GRID_TOLERANCE, log_grid
from fsnn_toolbox.sim.signals import Signal

DT = 1e-3


def _pulses(n: int, seed: int = 3) -> np.ndarray:
    """A train of 175 N pulses switching at irregular samples (one switch at sample 343)."""
    rng = np.random.default_rng(seed)
    d = np.zeros(n)
    edges = np.sort(rng.choice(np.arange(20, n - 20), size=40, replace=False))
    edges = np.unique(np.r_[edges, 343, 400])
    level = 0.0
    last = 0
    for e in edges:
        d[last:e] = level
        level = 175.0 - level
        last = e
    d[last:] = level
    return d


def _write(path, t, cols: dict) -> None:
    names = ["t_s", *cols]
    rows = [",".join(repr(float(v)) for v in (ti, *(c[i] for c in cols.values())))
            for i, ti in enumerate(t)]
    path.write_text(",".join(names) + "\n" + "\n".join(rows) + "\n")


def _stamps(n: int, how: str, seed: int = 5) -> np.ndarray:
    k = np.arange(n)
    if how == "exact":
        return k * DT
    if how == "jitter":  # +-2e-8 s about the grid (the drive), 0.343 s just before
        t = k * DT + np.random.default_rng(seed).uniform(-2e-8, 2e-8, n)
        t[343] = 0.34299998
        return t
    if how == "float32":  # stamps stored as float32: errors grow with the time
        return np.asarray(np.float32(k * DT), dtype=float)
    raise AssertionError(how)


def _signal(path, where="disturbance", **extra) -> Signal:
    return Signal.from_dict({"kind": "log", "file": str(path), "time": "t_s", "column": "d_N", **extra},
                            where=where)


@pytest.mark.parametrize("how", ["exact", "jitter", "float32"])
def test_held_sample_k_acts_from_its_stamp_on(tmp_path, how):
    n = 30001 if how == "float32" else 2001  # float32 stamps drift by 1e-6 s at 30 s
    t = _stamps(n, how)
    d = _pulses(n)
    p = tmp_path / "d.csv"
    _write(p, t, {"d_N": d})
    sig = _signal(p)
    k = np.arange(n)
    # at every grid time, and over each step's interior, the value is sample k's
    np.testing.assert_array_equal(sig.evaluate(k * DT)[0], d)
    np.testing.assert_array_equal(sig.evaluate((k[:-1] + 0.5) * DT)[0], d[:-1])
    np.testing.assert_array_equal(sig.evaluate((k[:-1] + 0.98) * DT)[0], d[:-1])
    # 0.343 s: the new level (its stamp is 0.34299998 s in the jittered log)
    assert d[343] != d[342]
    assert sig.evaluate(0.343)[0, 0] == d[343] and sig.evaluate(0.3429)[0, 0] == d[342]
    assert not sig.data.resampled


@pytest.mark.parametrize("how", ["exact", "jitter"])
def test_interpolated_sample_k_is_its_value_at_its_grid_point(tmp_path, how):
    n = 2001
    t = _stamps(n, how)
    d = np.sin(2 * np.pi * 0.7 * np.arange(n) * DT) + (np.arange(n) >= 343)
    p = tmp_path / "r.csv"
    _write(p, t, {"d_N": d})
    sig = _signal(p, where="reference")
    got = sig.evaluate(np.arange(n) * DT)[0]
    # exact on the grid; with jitter, within 1e-5 of a step in time (the fitted step's error)
    tol = 1e-12 if how == "exact" else 1e-5 * float(np.max(np.abs(np.diff(d))))
    np.testing.assert_allclose(got, d, rtol=0, atol=tol)
    assert got[343] - d[343] == pytest.approx(0.0, abs=tol)


def test_missing_samples_are_held_or_interpolated_on_the_grid(tmp_path):
    n = 1000
    t = _stamps(n, "jitter")
    d = _pulses(n)
    keep = np.r_[0:500, 507:n]  # seven samples lost
    p = tmp_path / "gap.csv"
    _write(p, t[keep], {"d_N": d[keep]})
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sig = _signal(p)
    assert sig.data.resampled and sig.data.values.size == n
    got = sig.evaluate(np.arange(n) * DT)[0]
    np.testing.assert_array_equal(got[keep], d[keep])
    np.testing.assert_array_equal(got[500:507], d[499])


def test_off_grid_stamps_are_resampled_with_the_stamp_rule(tmp_path):
    # stamps off any grid (a 0.3 ms shift in the middle): held value = last stamp <= time
    t = np.r_[np.arange(500) * DT, 0.5003 + np.arange(500) * DT]
    d = np.arange(1000, dtype=float)
    p = tmp_path / "off.csv"
    _write(p, t, {"d_N": d})
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sig = _signal(p)
    assert sig.data.resampled
    grid = np.arange(sig.data.values.size) * sig.data.dt
    expect = d[np.searchsorted(t - t[0], grid + GRID_TOLERANCE * sig.data.dt, side="right") - 1]
    np.testing.assert_array_equal(sig.data.values, expect)
    # sample 500 (stamp 0.5003 s) acts from the first grid time after its stamp
    assert sig.evaluate(0.5005)[0, 0] == 499.0 and sig.evaluate(0.501)[0, 0] == 500.0


def test_a_huge_gap_is_refused_before_allocating(tmp_path):
    t = np.r_[np.arange(100) * DT, 1e7 + np.arange(100) * DT]
    with pytest.raises(ResourceLimitError, match="largest gap is .* after row 100"):
        log_grid(t, "x.csv")
    p = tmp_path / "g.csv"
    _write(p, t, {"d_N": np.ones(200)})
    from fsnn_toolbox.errors import FSNNInputError

    with pytest.raises(FSNNInputError, match="grid of 1e\\+10 points for 200 rows"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _signal(p)


def test_a_simulated_run_applies_and_logs_sample_k_at_k(tmp_path):
    n = 3001
    t = _stamps(n, "float32")
    t[343] = 0.34299998
    d = _pulses(n)
    p = tmp_path / "d.csv"
    _write(p, t, {"d_N": d})
    sc = {"plant": {"inertia": 1.0, "damping": 5.0},
          "reference": {"kind": "none"},
          "controller": {"kind": "cascade", "kp": 10.0, "kv": 50.0},
          "disturbance": {"kind": "log", "file": str(p), "time": "t_s", "column": "d_N"},
          "time": {"duration": 3.0, "step": 1e-4, "mode": "sampled", "sample_period": DT,
                   "log_interval": DT}}
    res = simulate(scenario_from_dict(sc))
    np.testing.assert_array_equal(res["disturbance"], d)
    # the plant: v' = (tau + d - B v) / J over each 0.1 ms step; the run's velocity against
    # an independent exact ZOH integration of the same sampled loop
    v_ref = _independent_cascade(d, kp=10.0, kv=50.0, J=1.0, B=5.0, n=n)
    np.testing.assert_allclose(res["q_dot"], v_ref, rtol=1e-9, atol=1e-12)


def _independent_cascade(d, kp, kv, J, B, n, sub=10):
    """The cascade tau = kv (kp (0 - q) - v), held over each 1 ms, on J v' = tau + d - B v
    (exact per sub-step: the plant is linear)."""
    from scipy.linalg import expm

    h = DT / sub
    A = np.array([[0.0, 1.0], [0.0, -B / J]])
    Ad = expm(A * h)
    # input effect over one sub-step of a constant force u: int_0^h e^{A s} ds [0, 1/J]
    M = np.zeros((3, 3))
    M[:2, :2] = A * h
    M[:2, 2] = np.array([0.0, 1.0 / J]) * h
    Bd = expm(M)[:2, 2]
    x = np.zeros(2)
    v = np.empty(n)
    for k in range(n):
        v[k] = x[1]
        if k == n - 1:
            break
        u = kv * (kp * (0.0 - x[0]) - x[1]) + d[k]
        for _ in range(sub):
            x = Ad @ x + Bd * u
    return v


@pytest.mark.parametrize("kind, extra, t, expect", [
    ("none", {"offset": 3.0}, 1.0, 3.0),
    ("none", {"offset": 3.0, "gain": 5.0}, 1.0, 3.0),
    ("step", {"value": 2.0, "time": 0.5, "offset": 1.0, "gain": 3.0}, 0.6, 7.0),
    ("step", {"value": 2.0, "time": 0.5, "offset": 1.0, "gain": 3.0}, 0.4, 1.0),
    ("sine", {"amplitude": 2.0, "frequency": 1.0, "offset": 0.5, "gain": -2.0}, np.pi / 2, -3.5),
    ("ramp", {"rate": 2.0, "offset": 1.0, "gain": 0.5}, 2.0, 3.0),
    ("multisine", {"amplitudes": [1.0, 1.0], "frequencies": [1.0, 3.0], "offset": 1.0, "gain": 2.0},
     np.pi / 2, 1.0 + 2.0 * (1.0 - 1.0)),
    ("chirp", {"amplitude": 1.0, "frequency_start": 1.0, "frequency_end": 1.0, "duration": 1.0,
               "offset": -1.0, "gain": 4.0}, np.pi / 2, 3.0),
])
def test_offset_and_gain_on_every_kind(kind, extra, t, expect):
    for where in ("reference", "disturbance"):
        sig = Signal.from_dict({"kind": kind, **extra}, where=where)
        assert sig.evaluate(t)[0, 0] == pytest.approx(expect, abs=1e-12)
        lo, hi = sig.bounds()[0]
        assert lo - 1e-12 <= expect <= hi + 1e-12


def test_offset_and_gain_on_a_log_disturbance_and_reference(tmp_path):
    n = 500
    t = _stamps(n, "jitter")
    d = _pulses(n)
    p = tmp_path / "d.csv"
    _write(p, t, {"d_N": d})
    sig = _signal(p, gain=2.0, offset=3.1648)
    np.testing.assert_allclose(sig.evaluate(np.arange(n) * DT)[0], 2.0 * d + 3.1648, rtol=1e-15)
    ref = _signal(p, where="reference", offset=1.0)
    np.testing.assert_allclose(ref.evaluate(np.arange(n) * DT)[0], d + 1.0, rtol=0, atol=1e-5 * 175)
    with pytest.raises(ConfigError, match="disturbance.offset must be a finite number"):
        _signal(p, offset="x")


def test_a_time_column_in_ms_is_read_as_ms(tmp_path):
    n = 500
    d = _pulses(n)
    p = tmp_path / "ms.csv"
    rows = [f"{k * 1.0!r},{float(d[k])!r}" for k in range(n)]
    p.write_text("t_ms,d_N\n" + "\n".join(rows) + "\n")
    sig = Signal.from_dict({"kind": "log", "file": str(p), "time": "t_ms", "column": "d_N"},
                           where="disturbance")
    assert sig.data.dt == pytest.approx(1e-3, rel=1e-12)
    assert sig.duration == pytest.approx(0.499)
    np.testing.assert_array_equal(sig.evaluate(np.arange(n) * DT)[0], d)


def test_the_loader_reads_a_t_ms_column_as_milliseconds(tmp_path):
    from fsnn_toolbox.data import load_log

    k = np.arange(2000)
    q = 0.1 * np.sin(2 * np.pi * 1.0 * k * DT)
    p = tmp_path / "ms.csv"
    p.write_text("t_ms,q_m\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(k * 1.0, q)) + "\n")
    ds = load_log(p, time="t_ms", position="q_m", cutoff=50.0)
    assert ds.sample_time == pytest.approx(1e-3) and ds.units["t_ms"] == "s"
    v = ds.column("velocity")
    # d/dt of 0.1 sin(2 pi t): amplitude 0.2 pi m/s (per second, not per millisecond)
    assert np.max(np.abs(v)) == pytest.approx(0.2 * np.pi, rel=0.02)
