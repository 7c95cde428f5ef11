"""The validated loop description, the weight-law registry, the learning-rate constant, the
r-loop torque error ("realised eps") and the Spearman correlation: one definition each."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import stats

from fsnn_toolbox import _lawtable
from fsnn_toolbox.design import (
    LAWS,
    LoopDescription,
    check_gains,
    design_gains,
    error_loop,
    kv_min,
    lyapunov_certificate,
    sampled_adaptation_bound,
    ultimate_bounds,
)
from fsnn_toolbox.errors import ParameterError
from fsnn_toolbox.model.lr import DEFAULT_LEARNING_RATE_FRACTION, delta_rule_bound
from fsnn_toolbox.sim import laws as L
from fsnn_toolbox.sim.laws import WEIGHT_LAWS, WeightLaw, law_kind

J = 0.003164
LOOP = dict(inertia=J, kv=2.0, lam=15.0, eps_bound=1.0)


# --------------------------------------------------------------------- the description
@pytest.mark.parametrize("name,value,expected", [
    ("kv", 0.0, "> 0"), ("kv", "x", "a float"), ("lam", math.nan, "> 0"),
    ("inertia", -1.0, "> 0"), ("damping", -0.1, ">= 0"), ("eps_bound", -1.0, ">= 0"),
    ("w_bound", math.inf, ">= 0"), ("sample_time", 0.0, "> 0"), ("phi_norm_sq", -5.0, "> 0"),
])
def test_a_bad_value_is_one_line_naming_it_and_the_caller(name, value, expected):
    with pytest.raises(ParameterError) as exc:
        LoopDescription(**{**LOOP, name: value}, owner="check_gains")
    msg = str(exc.value)
    assert f"'{name}' parameter of check_gains" in msg and expected in msg and "\n" not in msg


def test_unknown_law_and_axis_are_refused():
    with pytest.raises(ParameterError, match="law"):
        LoopDescription(law="nope")
    with pytest.raises(ParameterError, match="axis"):
        LoopDescription(axis="diagonal")
    assert LoopDescription(axis=None).axis is None


def test_need_names_what_is_missing():
    loop = LoopDescription(kv=2.0)
    assert loop.need("kv") == 2.0
    with pytest.raises(ParameterError, match="'lam' parameter of error_loop"):
        loop.need("lam", "error_loop")


def test_replace_checks_only_the_changes_and_refuses_unknown_fields():
    loop = LoopDescription(**LOOP)
    assert loop.replace(kv=3.0).kv == 3.0 and loop.kv == 2.0
    with pytest.raises(ParameterError, match="'kv'"):
        loop.replace(kv=-1.0)
    with pytest.raises(TypeError, match="nope"):
        loop.replace(nope=1.0)


def test_kv_is_validated_once_per_check_gains_call(monkeypatch):
    """The issue counted 6 validations of K_v (4 copies of one validator) in one call."""
    from fsnn_toolbox.design import bounds, cascade, check, gains, loop, sampled

    seen: list[str] = []
    real = loop.checked

    def counting(owner, name, value, **kw):
        seen.append(name)
        return real(owner, name, value, **kw)

    for mod in (loop, bounds, check, gains, sampled, cascade):
        monkeypatch.setattr(mod, "checked", counting)
    gc = check_gains(**LOOP, e_max=0.05, sample_time=1e-4, adaptation_gain=1.0,
                     phi_norm_sq=5.0, certificate=False)
    assert gc.sampled is not None
    assert seen.count("kv") == 1
    assert seen.count("inertia") == 1 and seen.count("lam") == 1


def test_a_description_or_keywords_give_the_same_results():
    kw = dict(inertia=J, kv=1.5, lam=20.0, eps_bound=3.0, damping=0.01, disturbance_bound=0.5,
              law="sigma", sigma=0.2, w_bound=4.0, adaptation_gain=7.0, sample_time=1e-3,
              phi_norm_sq=5.0)
    loop = LoopDescription(**kw)
    a = check_gains(**kw, e_max=0.05, seed=3)
    b = check_gains(loop, e_max=0.05, seed=3)
    assert a.to_dict() == b.to_dict()
    assert ultimate_bounds(loop) == ultimate_bounds(
        "sigma", **{k: v for k, v in kw.items() if k not in ("law", "sample_time", "phi_norm_sq")})
    assert kv_min(0.01, loop) == kv_min(0.01, lam=20.0, eps_bound=3.0, damping=0.01,
                                        disturbance_bound=0.5, law="sigma", sigma=0.2, w_bound=4.0)
    assert error_loop(loop).to_dict() == error_loop(J, 1.5, 20.0, damping=0.01).to_dict()
    assert sampled_adaptation_bound(loop) == sampled_adaptation_bound(
        5.0, inertia=J, kv=1.5, lam=20.0, sample_time=1e-3, damping=0.01)
    c1 = lyapunov_certificate(loop=loop, seed=1)
    c2 = lyapunov_certificate(law="sigma", kv=1.5, lam=20.0, eps_bound=3.0, damping=0.01,
                              disturbance_bound=0.5, sigma=0.2, w_bound=4.0, seed=1)
    assert c1 == c2


def test_a_description_and_keywords_together_are_a_type_error():
    loop = LoopDescription(**LOOP)
    with pytest.raises(TypeError, match="kv"):
        ultimate_bounds(loop, kv=3.0)
    with pytest.raises(TypeError, match="lam"):
        check_gains(loop, lam=3.0)
    with pytest.raises(TypeError, match="inertia"):
        design_gains(loop, inertia=1.0, e_max=0.1)


def test_from_scenario_takes_plant_gains_law_and_period():
    from fsnn_toolbox.sim import load_scenario

    sc = load_scenario("paper_sampled_10ms")
    loop = LoopDescription.from_scenario(sc, eps_bound=10.0)
    assert (loop.inertia, loop.damping) == (sc.plant.inertia, sc.plant.damping)
    assert (loop.kv, loop.lam) == (sc.controller.kv, sc.controller.lam)
    assert loop.sample_time == sc.time.sample_period and loop.law == sc.law.bound_law
    sig = sc.with_overrides({"law.sigma": 0.1})
    assert LoopDescription.from_scenario(sig).law == "sigma"
    assert LoopDescription.from_scenario(load_scenario("paper_n2")).sample_time is None


# --------------------------------------------------------------------- the weight laws
def test_one_list_of_weight_laws_in_one_order():
    assert tuple(WEIGHT_LAWS) == _lawtable.LAW_NAMES == LAWS == L.LAW_NAMES
    assert {k: v.parameter for k, v in WEIGHT_LAWS.items()} == _lawtable.LAW_PARAMETERS
    from fsnn_toolbox.export import ONLINE_LAWS

    assert ONLINE_LAWS == _lawtable.LAW_PARAMETERS


def test_the_registry_refuses_a_law_without_a_name_or_a_name_without_a_law():
    with pytest.raises(ImportError, match="do not match"):
        L._registry(L.LawKind(), L._Sigma())
    with pytest.raises(ImportError, match="do not match"):
        L._registry(*WEIGHT_LAWS.values(), L._Sigma())
    with pytest.raises(ParameterError, match="law"):
        law_kind("sigma-mod")


def test_the_cli_choices_come_from_the_registry():
    from fsnn_toolbox.cli import build_parser

    p = build_parser()
    text = p.format_help()
    assert text  # parser builds without importing the sim stage (tested in test_cli_core)
    for sub in p._subparsers._group_actions[0].choices.values():  # type: ignore[union-attr]
        for act in sub._actions:
            if act.dest in ("law", "online_law"):
                assert tuple(act.choices) == _lawtable.LAW_NAMES


@pytest.mark.parametrize("name", list(WEIGHT_LAWS))
def test_each_law_bound_matches_its_own_lyapunov_derivative(name):
    """Outside the claimed radius L' < 0 at the worst eps and W~ along W (the registry's
    formulas against the registry's L' term)."""
    from fsnn_toolbox.design import lyapunov_derivative

    kw = dict(kv=2.0, lam=15.0, eps_bound=1.0, sigma=0.3, kappa=0.05, w_bound=4.0, w_max=5.0)
    b = ultimate_bounds(name, **kw)
    r = 1.01 * b.r_radius
    wt, wi = np.array([0.5 * 4.0, 0.0]), np.array([4.0, 0.0])
    val = lyapunov_derivative(name, r, 1.0, 0.0, wt, wi, a=2.0, sigma=0.3, kappa=0.05, w_max=5.0)
    assert val < 0
    assert law_kind(name).eta_max(17.0) == delta_rule_bound(17.0) == 2.0 / 17.0


def test_weight_law_kinds_and_bound_law():
    assert WeightLaw().kinds == ["gradient"] and WeightLaw().bound_law == "gradient"
    w = WeightLaw(sigma=0.1, dead_zone=0.01)
    assert w.kinds == ["sigma", "deadzone"] and w.bound_law == "sigma"
    assert WeightLaw(sigma=0.1, w_max=3.0).bound_law == "projection"


def test_one_default_learning_rate_fraction():
    from fsnn_toolbox.model import FSNNRegressor
    from fsnn_toolbox.model.schema import EstimatorDoc

    assert DEFAULT_LEARNING_RATE_FRACTION == 0.25
    assert FSNNRegressor().learning_rate_fraction == DEFAULT_LEARNING_RATE_FRACTION
    assert EstimatorDoc.model_fields["learning_rate_fraction"].default == DEFAULT_LEARNING_RATE_FRACTION
    import inspect

    assert inspect.signature(design_gains).parameters["adaptation_fraction"].default \
        == DEFAULT_LEARNING_RATE_FRACTION


# --------------------------------------------------------------------- realised eps
@pytest.mark.slow
def test_the_sweep_and_crosscheck_share_the_realised_torque_error():
    """Bit for bit: the sweep's eps_realised is max |torque_error| of the same run's log over
    the same window, with a J_hat != J mismatch (plant inertia drawn, J_hat fixed)."""
    from fsnn_toolbox.sim import simulate
    from fsnn_toolbox.sim.rloop import model_mismatch, realised_torque_error
    from fsnn_toolbox.sweep import run_chunk, sweep_from_dict

    spec = sweep_from_dict({
        "sweep": {"name": "t", "scenario": "paper_n2", "seed": 5, "samples": 2, "chunk_size": 2},
        "overrides": {"time.step": 1e-3, "time.duration": 0.6, "metrics.first_window": 0.1,
                      "metrics.last_window": 0.3},
        "random": {"plant.inertia": {"dist": "normal", "mean": 1.0, "std": 0.2, "relative": True}},
        "bounds": {"eps_bound": 2.0}}, source="t.toml")
    rows = run_chunk(spec, 0, spec.n_runs)
    vals = spec.run_values(0, spec.n_runs)
    for j in range(spec.n_runs):
        sc = spec.scenario_for(vals, j)
        dj, _ = model_mismatch(sc)
        assert dj != 0.0
        res = simulate(sc)
        t = res.t
        last = t >= sc.time.duration - sc.metrics["last_window"] - 1e-9 * sc.time.duration
        w_from = t >= t[last][0] - 20 * sc.plant.inertia / (sc.controller.kv + sc.plant.damping)
        w = realised_torque_error(res)
        assert rows.iloc[j]["eps_realised"] == np.max(np.abs(w[w_from]))
        # the old crosscheck definition left the mismatch out: it differs here
        old = res["friction"] - res["tau_fsnn"] - res["disturbance"]
        assert np.max(np.abs(old[w_from])) != np.max(np.abs(w[w_from]))


def test_crosscheck_of_pd_alone_includes_the_inertia_term():
    """PD alone (J_hat = B_hat = 0): the r-loop also sees J (q_d'' + lam e'); the realised
    bound holds with it (and would not without it on a fast reference)."""
    from fsnn_toolbox.design import crosscheck_simulation
    from fsnn_toolbox.sim import Controller, Coulomb, Plant, Scenario, Signal, TimeBase, simulate

    sc = Scenario(plant=Plant(inertia=0.05, friction=Coulomb(fc=1.0)),
                  reference=Signal.sine(0.5, 3.0),
                  controller=Controller(kind="pd", kv=2.0, lam=15.0),
                  time=TimeBase(duration=4.0, step=1e-4, log_interval=1e-4), name="pd")
    res = simulate(sc)
    c = crosscheck_simulation(res)
    assert c.passed, c
    old = np.max(np.abs(res["friction"] - res["tau_fsnn"] - res["disturbance"]))
    assert c.realised_eps > 1.3 * old     # the inertia term is a large part of w
    assert c.sup_r > 1.2 * old / 2.0      # the old realised bound old / K_v fails


def test_crosscheck_refuses_a_controller_without_the_r_loop():
    from fsnn_toolbox.design import crosscheck_simulation
    from fsnn_toolbox.sim import load_scenario, simulate

    sc = load_scenario("hunting_lugre_pid")
    res = simulate(sc.with_overrides({"time.duration": 0.5}))
    with pytest.raises(ParameterError, match="result"):
        crosscheck_simulation(res)


# --------------------------------------------------------------------- spearman
@pytest.mark.parametrize("seed", range(6))
def test_spearman_is_scipys_with_ties(seed):
    from fsnn_toolbox.sweep.summary import spearman

    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 200))
    x = rng.integers(0, 4, n).astype(float) if seed % 2 else rng.normal(size=n)
    y = np.round(rng.normal(size=n) + x, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref = float(stats.spearmanr(x, y).statistic)
    assert spearman(x, y) == pytest.approx(ref, rel=1e-12, abs=1e-15)


def test_spearman_guards():
    from fsnn_toolbox.sweep.summary import spearman

    x = np.array([1.0, 2.0, np.nan, 4.0, 5.0])
    y = np.array([2.0, 1.0, 3.0, np.inf, 0.0])
    assert spearman(x, y) == pytest.approx(float(stats.spearmanr([1, 2, 5], [2, 1, 0]).statistic))
    assert math.isnan(spearman(np.array([1.0, 2.0]), np.array([2.0, 1.0])))
    assert math.isnan(spearman(np.ones(5), np.arange(5.0)))
