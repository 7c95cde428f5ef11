"""Friction models are registered kinds: each module owns its physics and facts, the
kernels' dispatch is generated from the registry, and a new kind is one module (the
fixture ``tests/fixtures/exp_coulomb.py``, which no toolbox file names)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.sim import friction as F
from fsnn_toolbox.sim.friction import dispatch

FIXTURES = Path(__file__).resolve().parent / "fixtures"


def test_codes_are_the_kernels_and_avoid_the_reserved_ones() -> None:
    assert F.KIND_CODES == {"none": 0, "coulomb": 1, "viscous": 2, "stribeck": 3, "karnopp": 4,
                            "lugre": 5, "tanh": 6, "tanh_stribeck": 7}
    from fsnn_toolbox.sim import _kernels as K

    assert K.FK_MODEL in F.RESERVED_CODES
    for name, cls in F.FRICTION_MODELS.items():
        assert cls.code == F.KIND_CODES[name] and F.kind_of(cls.code) is cls
    assert F.kind_of(0) is None and F.kind_of(K.FK_MODEL) is None


def test_the_dispatch_is_generated_from_the_registry() -> None:
    src = dispatch.source(F.registered_kinds())
    for cls in F.registered_kinds():
        assert f"if kind == {cls.code}:" in src
        assert cls.kernel_curve.py_func.__module__ in src
    # a kind without a step cannot be dispatched
    class Bad(F.FrictionModel):
        name = "bad"
        kernel_curve = F.Coulomb.kernel_curve
    with pytest.raises(TypeError, match="kernel_step"):
        F.register_friction(Bad)
    with pytest.raises(TypeError, match="taken"):
        F.register_friction(type("Dup", (F.Coulomb,), {"name": "coulomb"}))


def test_registering_after_the_kernel_compiled_is_refused() -> None:
    import fsnn_toolbox.sim._kernels  # noqa: F401  (generates the dispatch)

    class Late(F.Coulomb):
        name = "late_coulomb"

    with pytest.raises(RuntimeError, match="already compiled"):
        F.register_friction(Late)
    assert "late_coulomb" not in F.FRICTION_MODELS


def test_facts_the_simulator_asks() -> None:
    st = F.Stribeck(fc=1.0, fs=2.0, vs=0.1, fv=0.5, delta=2.0)
    assert st.explicit_slip and not st.smooth and st.max_slope() == 1.0 * 2.0 / 0.1 + 0.5
    assert st.auto_substeps(1e-3, 0.0, 1e-3) == int(np.ceil(1e-3 * 20.5 / 1e-3 / 0.2))
    assert F.Coulomb(1.0).auto_substeps(1.0, 1e9, 1e-9) == 1  # exact step: never sub-stepped
    assert F.LuGre().n_states == 1 and F.Coulomb().n_states == 0
    assert F.baseline_models() == ("coulomb", "viscous", "stribeck", "tanh", "tanh_stribeck")
    from fsnn_toolbox.report.schema import BASELINE_MODELS

    assert set(BASELINE_MODELS) == set(F.baseline_models())
    assert F.friction_from_dict({"model": "lugre", "preset": "canudas_de_wit_1995"}) == F.LuGre()
    with pytest.raises(Exception, match="preset must be one of"):
        F.friction_from_dict({"model": "coulomb", "preset": "canudas_de_wit_1995"})


def test_fit_baseline_recovers_a_known_curve_and_refuses_a_non_baseline() -> None:
    v = np.linspace(-1.0, 1.0, 401)
    true = F.Stribeck(fc=2.0, fs=3.0, vs=0.1, fv=0.4, delta=2.0)
    m = F.fit_baseline("stribeck", v, true(v))
    assert m.fit_ is not None and m.fit_.rmse < 1e-6
    with pytest.raises(Exception, match="baseline must be one of"):
        F.fit_baseline("lugre", v, true(v))


_NEW_KIND = """
    import json, sys
    import numpy as np
    sys.path.insert(0, {fixtures!r})
    import exp_coulomb  # registers the kind: nothing in the toolbox names it
    from fsnn_toolbox.sim.friction import KIND_CODES, FRICTION_MODELS, fit_baseline
    from fsnn_toolbox.sim.scenario import load_scenario, scenario_from_dict
    from fsnn_toolbox.sim.simulator import simulate
    out = {{"code": KIND_CODES["exp_coulomb"]}}
    fr = {{"model": "exp_coulomb", "fc": 0.2, "vc": 0.05, "fv": 0.01}}
    sc = load_scenario("paper_pd").with_overrides({{
        "friction": fr, "controller": {{"kind": "open_loop"}}, "reference": {{"kind": "none"}},
        "disturbance": {{"kind": "step", "value": 0.3}}, "time.duration": 0.5,
        "time.step": 1e-4, "time.log_interval": 0.01}})
    runs = {{}}
    for mode in ("continuous", "rk4"):
        res = simulate(sc.with_overrides({{"time.mode": mode}}))
        runs[mode] = res
        out[mode] = {{k: res[k].tolist() for k in ("t", "q", "q_dot", "friction")}}
    # the model's own numpy curve at the logged speeds (an independent evaluation)
    v = runs["continuous"]["q_dot"]
    out["curve"] = sc.plant.friction_torque(v).tolist()
    # round trip through the scenario file form gives the same run
    sc2 = scenario_from_dict(sc.to_dict())
    out["round_trip"] = bool(np.array_equal(simulate(sc2).signals, runs["continuous"].signals))
    # fitted as a report's baseline, from samples of a known curve
    vv = np.linspace(-1.0, 1.0, 301)
    true = FRICTION_MODELS["exp_coulomb"](fc=2.0, vc=0.1, fv=0.3)
    m = fit_baseline("exp_coulomb", vv, true(vv))
    out["fit"] = m.params
    # the controller export takes a scenario on this plant
    from fsnn_toolbox.export import export_controller_c
    r = export_controller_c(load_scenario("paper_n2").with_overrides({{"friction": fr}}), {out_dir!r})
    out["export"] = [r.header.name, r.source.name, r.header.stat().st_size > 0]
    print(json.dumps(out))
"""


@pytest.mark.slow
def test_a_new_friction_kind_is_one_module(tmp_path: Path) -> None:
    """The fixture kind simulates (exact-step sub-steps and RK4; against scipy's solve_ivp),
    fits as a baseline and exports, in a fresh interpreter with its own numba cache (the
    loop compiles once for the new registry)."""
    from scipy.integrate import solve_ivp

    code = textwrap.dedent(_NEW_KIND.format(fixtures=str(FIXTURES), out_dir=str(tmp_path / "c")))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=1800)
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["code"] not in (0, 1, 2, 3, 4, 5, 6, 7, 8)
    # independent check: J v' = d - B v - F(v) by scipy (paper_pd: J = 0.003164, B = 0)
    J, d = 0.003164, 0.3

    def fr(v: float) -> float:
        return 0.2 * -np.expm1(-abs(v) / 0.05) * np.sign(v) + 0.01 * v

    t = np.array(out["continuous"]["t"])
    ref = solve_ivp(lambda _t, x: [x[1], (d - fr(x[1])) / J], (0.0, t[-1]), [0.0, 0.0],
                    t_eval=t, rtol=1e-11, atol=1e-13, method="DOP853")
    for mode in ("continuous", "rk4"):
        np.testing.assert_allclose(out[mode]["q_dot"], ref.y[1], rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(out[mode]["q"], ref.y[0], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(out["continuous"]["friction"], out["curve"], rtol=1e-12, atol=1e-14)
    assert out["round_trip"]
    assert out["fit"] == pytest.approx({"fc": 2.0, "vc": 0.1, "fv": 0.3}, rel=1e-5)
    assert out["export"] == ["fsnn_ctrl.h", "fsnn_ctrl.c", True]
