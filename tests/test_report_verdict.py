"""Verdict checks that can fail: each says no on a bad case, a FAIL exits 3 with the files
written, and a deliberately poor fit of the shipped brake-wheel log fails."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from fsnn_toolbox.cli import main
from fsnn_toolbox.report import load_recipe, run_study
from fsnn_toolbox.report.recipe import VerdictSpec
from fsnn_toolbox.report.verdict import closed_loop_rows, identification_rows, weights_converged_of

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "reports" / "brake_wheel.toml"


def _fp(y: np.ndarray, y_hat: np.ndarray, n_est: int, j_hat: float = 1.0) -> SimpleNamespace:
    model = SimpleNamespace(linear_coef_=np.array([j_hat]))
    return SimpleNamespace(y=y, y_hat=y_hat, n_estimation=n_est, slip=np.ones(y.shape, bool),
                           velocity=np.linspace(-1.0, 1.0, y.size), velocity_name="v", stick_velocity=0.01, target_name="tau",
                           result=SimpleNamespace(model=model))


def _recipe(**verdict: float) -> SimpleNamespace:
    return SimpleNamespace(verdict=VerdictSpec(**verdict),
                           fit=SimpleNamespace(linear=["acceleration"]),
                           checks=SimpleNamespace(inertia=1.0))


def test_identification_checks_say_no() -> None:
    rng = np.random.default_rng(0)
    y = np.sin(np.linspace(0, 60, 4000))
    white = y + 0.01 * rng.standard_normal(y.size)
    rows = {r.name: r for r in identification_rows(_recipe(), _fp(y, white, 3000, 1.01))}
    assert rows["fit_quality"].passed and rows["residual_whiteness"].passed
    assert rows["inertia"].passed and rows["inertia"].value == pytest.approx(1.0)
    # a biased prediction, correlated residuals, and J 10 % off: all three fail
    ar = np.zeros(y.size)
    for k in range(1, y.size):
        ar[k] = 0.95 * ar[k - 1] + 0.2 * rng.standard_normal()
    bad = {r.name: r for r in identification_rows(_recipe(), _fp(y, y + ar, 3000, 1.10))}
    assert not bad["fit_quality"].passed and not bad["residual_whiteness"].passed
    assert not bad["inertia"].passed and bad["inertia"].value == pytest.approx(10.0)
    # no validation part: the checks fail instead of disappearing
    none = {r.name: r for r in identification_rows(_recipe(), _fp(y, y, y.size))}
    assert not none["fit_quality"].passed and math.isnan(none["fit_quality"].value)


def _run(label: str, kind: str, rms: float, status: str = "ok", **summary: object) -> SimpleNamespace:
    return SimpleNamespace(label=label, kind=kind, result=SimpleNamespace(status=status, summary=summary),
                           metrics={"rms_e_last": rms, "max_e_last": 2 * rms, "last_window": 5.0})


def test_closed_loop_checks_say_no() -> None:
    gains = SimpleNamespace(e_bound=0.05)
    conv = {"weights_converged": True, "weights_settle_time_s": 3.0}
    runs = [_run("PD", "pd", 0.02), _run("fsnn", "pd_fsnn", 0.005, **conv),
            _run("slow", "pd_fsnn", 0.015, weights_converged=False, weights_settle_time_s=None),
            _run("broken", "regressor", math.nan, status="diverged", **conv),
            _run("exact", "exact", 1e-5)]
    rows = {r.name: r for r in closed_loop_rows(runs, gains, _recipe())}
    assert not any("run completed" in n for n in rows)
    assert rows["fsnn: weights_converged"].passed and rows["fsnn: improvement_over_pd"].passed
    assert rows["fsnn: improvement_over_pd"].value == pytest.approx(4.0)
    assert not rows["slow: weights_converged"].passed
    assert not rows["slow: improvement_over_pd"].passed            # 1.33x < 2x
    assert not rows["broken: simulation"].passed                   # a failed run fails
    assert not rows["broken: weights_converged"].passed
    assert not rows["broken: improvement_over_pd"].passed
    assert "exact: simulation" not in rows                         # finished: no row
    # without a PD alone run there is nothing to compare with: fail, not skip
    alone = {r.name: r for r in closed_loop_rows(runs[1:2], gains, _recipe())}
    assert not alone["fsnn: improvement_over_pd"].passed


def test_weights_converged_adapter() -> None:
    # a summary without the key (e.g. a batch run, which keeps no logs) reports nothing
    assert weights_converged_of({}) == (None, None, False)
    assert weights_converged_of({"weights_converged": True, "weights_settle_time_s": 2.5}) == (True, 2.5, True)
    assert weights_converged_of({"weights_converged": False, "weights_settle_time_s": None}) == (False, None, True)
    # the converged time is the combined one (weights and error settled), not the weights' alone
    both = {"weights_converged": True, "weights_settle_time_s": 2.5, "error_settle_time_s": 7.25,
            "settle_time_s": 7.25}
    assert weights_converged_of(both) == (True, 7.25, True)
    from fsnn_toolbox.report.study import _settle_s

    assert _settle_s(both) == 7.25
    assert weights_converged_of({**both, "weights_converged": False, "settle_time_s": None}) == (False, None, True)


def _brake_recipe(folder: Path, *, poor: bool, closed_loop: bool = False) -> Path:
    text = SHIPPED.read_text(encoding="utf-8")
    text = text.replace('path = "../datasets/brake_wheel.csv"',
                        f'path = "{(ROOT / "datasets" / "brake_wheel.csv").as_posix()}"')
    text = text.replace('replay = "scenarios/', f'replay = "{(ROOT / "reports" / "scenarios").as_posix()}/')
    head, tail = text.split("[closed_loop]", 1)
    if poor:   # 1 harmonic (no selection), no jump neuron, transitions kept, one stage
        head = head.replace("n_harmonics = 5", "n_harmonics = 1")
        head = "\n".join(ln for ln in head.splitlines()
                         if not ln.startswith(("jump", "exclude_transitions", "stick_band", "select",
                                               "curve_input")))
    head = head.replace("delta_epochs = 15", "delta_epochs = 2")
    if closed_loop:
        text = head + "[closed_loop]\nduration = 4.0\n" + tail.split("\n", 1)[1].replace(
            'scenario = "scenarios/', f'scenario = "{(ROOT / "reports" / "scenarios").as_posix()}/')
    else:
        text = head
    p = folder / ("poor.toml" if poor else "good.toml")
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.slow
def test_poor_fit_of_the_brake_wheel_fails_with_exit_3(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o"
    rc = main(["report", str(_brake_recipe(tmp_path, poor=True)), "--out", str(out), "--format",
               "html", "--quiet", "--json"])
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert rc == 3 and d["verdict"] == "FAIL"
    assert (out / "brake_wheel.html").is_file()          # written whatever the verdict
    # (the design checks have a "stick_band" of their own: F_s / ((K_v + B) lambda) <= e_max)
    checks = {c["name"]: c for c in d["checks"] if c["section"] == "identification"}
    assert not checks["fit_quality"]["passed"] and checks["fit_quality"]["value"] < 90
    assert not checks["inertia"]["passed"] and checks["inertia"]["value"] > 20
    # the checks that look where friction matters name the poor fit too (its J < 0: the
    # replay's plant cannot be built, a failed simulation)
    for name in ("stick_band", "low_speed_error", "simulation_fit", "residual_whiteness"):
        assert not checks[name]["passed"] and not checks[name]["skipped"], checks[name]
    err = cap.err
    assert all(n in err for n in ("stick_band", "low_speed_error", "simulation_fit"))
    assert checks["stick_band"]["value"] > 50
    # the shipped identification passes them on the same log
    good = {r.name: r for r in run_study(load_recipe(_brake_recipe(tmp_path, poor=False))).verdict_rows
            if r.section == "identification"}
    assert good["fit_quality"].passed and good["fit_quality"].value > 95
    assert good["inertia"].passed and good["inertia"].value < 2.0
    assert good["stick_band"].passed and good["stick_band"].value < 5.0     # measured 2.01 %
    assert good["low_speed_error"].passed and good["low_speed_error"].value < 0.05   # measured 0.0119 N m
    # residual_input_independence is shown, not judged (it does not fail the poor fit either)
    assert good["residual_input_independence"].skipped and good["residual_whiteness"].passed
    assert good["simulation_fit"].passed and good["simulation_fit"].value > 90


@pytest.mark.slow
def test_brake_wheel_report_lists_the_five_check_kinds(tmp_path: Path) -> None:
    st = run_study(load_recipe(_brake_recipe(tmp_path, poor=False, closed_loop=True)))
    names = [r.name for r in st.verdict_rows]
    for kind in ("fit_quality", "residual_whiteness", "residual_input_independence", "inertia",
                 "stick_band", "low_speed_error", "simulation_fit"):
        assert kind in names
    for label in ("PD + FSNN, 17 neurons", "PD + FSNN, 101 neurons", "Regressor adaptive"):
        assert f"{label}: weights_converged" in names
        assert f"{label}: improvement_over_pd" in names
    assert not any("run completed" in n for n in names)
    assert st.passed == all(r.passed for r in st.verdict_rows)


@pytest.mark.slow
def test_report_states_the_identifiable_dimension(tmp_path: Path) -> None:
    recipe = tmp_path / "circle.toml"
    recipe.write_text("""
[report]
name = "circle"
[data]
scenario = "paper_exact"
duration = 8.0
[fit]
target = "friction"
inputs = ["q_d", "q_d_dot"]
n_harmonics = 5
form = "product"
delta_epochs = 2
baselines = ["coulomb"]
[checks]
inertia = 0.003164
kv = 2.0
lam = 15.0
certificate = false
""", encoding="utf-8")
    from fsnn_toolbox.report import build_report

    out = build_report(recipe, out_dir=tmp_path / "o", formats=("html",))
    ident = out.study.fit.result.identifiability
    assert not ident.determined and ident.n_parameters == 101 and ident.dimension < 101
    html = out.html.read_text(encoding="utf-8")
    assert f"the data determines {ident.dimension} of 101 weight directions" in html
    assert "inputs are dependent" in html
    assert not any("IllConditionedWarning" in w for w in out.study.warnings)


@pytest.mark.parametrize(("table", "line", "message"), [
    ("verdict", "fit_min_percent = 150", "[verdict].fit_min_percent must be a finite number >= 0 and <= 100"),
    ("verdict", "inertia_tolerance = 0", "[verdict].inertia_tolerance must be a finite number > 0"),
    ("verdict", "fit_min = 90", "unknown key [verdict].fit_min"),
    ("fit", "exclude_transitions = -0.1", "[fit].exclude_transitions must be a finite number > 0"),
])
def test_bad_verdict_and_transition_keys(tmp_path: Path, table: str, line: str, message: str) -> None:
    from fsnn_toolbox.errors import ConfigError
    from fsnn_toolbox.report import recipe_from_dict

    text = _brake_recipe(tmp_path, poor=False).read_text(encoding="utf-8")
    key = line.split("=")[0].strip()
    text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(f"{key} ="))
    text = text.replace(f"[{table}]\n", f"[{table}]\n{line}\n", 1)
    import tomllib

    with pytest.raises(ConfigError) as err:
        recipe_from_dict(tomllib.loads(text), tmp_path / "r.toml")
    assert message in str(err.value) and str(err.value).count("\n") == 0


def test_exclude_transitions_needs_a_time_column(tmp_path: Path) -> None:
    from fsnn_toolbox.errors import ConfigError
    from fsnn_toolbox.report import recipe_from_dict

    d = {"report": {"name": "x"}, "data": {"path": str(ROOT / "datasets" / "brake_wheel.csv")},
         "fit": {"target": "tau_Nm", "inputs": ["omega_rad_s"], "exclude_transitions": 0.05},
         "checks": {"inertia": 1.0, "kv": 1.0, "lam": 1.0}}
    with pytest.raises(ConfigError, match=r"\[fit\].exclude_transitions needs \[data\].time"):
        recipe_from_dict(d, tmp_path / "r.toml")


def test_the_ultimate_bound_of_a_run_uses_the_eps_of_the_network_in_its_loop() -> None:
    """A PD + FSNN run's ``|e|`` bound takes ``eps_N`` of its own network (the gradient law's
    radius is ``b / a``, so it scales with ``eps_N + b_d``); a continuous network facing a
    friction jump keeps about half the jump (Gibbs), and a curve in its span leaves ~0."""
    from fsnn_toolbox.design import ultimate_bounds
    from fsnn_toolbox.model.basis import FourierBasis
    from fsnn_toolbox.report.study import _network_eps
    from fsnn_toolbox.report.verdict import _run_e_bound

    v = np.linspace(-1.0, 1.0, 4001)
    basis = FourierBasis(n_harmonics=(5,), domain=((-1.2, 1.2),), base_frequency=(0.9 * np.pi / 1.2,),
                         form="tensor")
    phi = basis.evaluate(v[:, None])
    smooth = phi @ np.linspace(-0.3, 0.3, basis.n_neurons)
    assert _network_eps(phi, smooth) < 1e-9
    jump = 1.2 * np.sign(v) + 0.1 * v
    assert 0.5 * 1.2 <= _network_eps(phi, jump) <= 1.2 * 1.5

    b = ultimate_bounds("gradient", kv=1.5, lam=20.0, eps_bound=0.08, disturbance_bound=0.02)
    gains = SimpleNamespace(e_bound=b.e_bound, bounds=b, law="gradient", disturbance_bound=0.02,
                            eps=SimpleNamespace(eps_bound=0.08))
    bound, how = _run_e_bound(gains, 1.0)
    exact = ultimate_bounds("gradient", kv=1.5, lam=20.0, eps_bound=1.0, disturbance_bound=0.02)
    assert bound == pytest.approx(exact.e_bound, rel=1e-12)
    assert "this run's network" in how
    # unknown network eps, or another law: the design check's bound stands
    assert _run_e_bound(gains, float("nan"))[0] == b.e_bound
    sig = SimpleNamespace(**{**vars(gains), "law": "sigma"})
    assert _run_e_bound(sig, 1.0)[0] == b.e_bound


@pytest.mark.slow
def test_identification_only_recipe_on_emps_builds_without_checks(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """No controller, no [checks]: the verdict is the identification's alone, and a check the
    log does not allow is a skipped row that says why."""
    recipe = ROOT / "reports" / "emps_ident.toml"
    assert "\n[checks]" not in recipe.read_text(encoding="utf-8")
    rc = main(["report", str(recipe), "--out", str(tmp_path), "--format", "html", "--quiet", "--json"])
    d = json.loads(capsys.readouterr().out)
    # measured: FAIL 6 of 7, residual_whiteness 0.28 against 0.2 (exit 3, the report written)
    assert rc == 3 and (tmp_path / "emps_ident.html").is_file()
    assert {c["section"] for c in d["checks"]} == {"identification"}
    rows = {c["name"]: c for c in d["checks"]}
    assert rows["inertia"]["skipped"] and "no [checks].inertia" in rows["inertia"]["detail"]
    assert rows["simulation_fit"]["passed"] and not rows["simulation_fit"]["skipped"]
    assert "free run" in rows["simulation_fit"]["detail"]
    assert (rc == 0) == all(c["passed"] for c in d["checks"])
    html = (tmp_path / "emps_ident.html").read_text(encoding="utf-8")
    assert "identification-only recipe" in html and "skipped" in html


def test_checks_the_log_cannot_support_are_skipped_not_failed() -> None:
    """Too few samples after decimation (whiteness, independence) or in the low-speed window:
    a skipped row saying why (counted as passed), not a NaN that fails the verdict; with
    enough samples the same checks can still fail."""
    from fsnn_toolbox.report.verdict import independence_row, low_speed_row, whiteness_row

    rng = np.random.default_rng(0)
    short = rng.standard_normal(40)
    kw = dict(decimation=4, lags=25, max_fraction=0.2, what="residuals")
    for row in (whiteness_row(short, **kw), independence_row(short, short, input_name="v", **kw),
                low_speed_row(short[:9], velocity_limit=0.1, stick_velocity=0.01, limit=1.0, unit="N m",
                              against="the true friction", velocity_name="v")):
        assert row.skipped and row.passed and "fewer than" in row.detail, row
    slow = np.cumsum(rng.standard_normal(4000))            # a random walk: far from white
    assert not whiteness_row(slow, **kw).passed
    assert not independence_row(slow, slow, input_name="v", **kw).passed
    bad = low_speed_row(np.full(10, 2.0), velocity_limit=0.1, stick_velocity=0.01, limit=1.0, unit="N m",
                        against="the true friction", velocity_name="v")
    assert not bad.skipped and not bad.passed and bad.value == pytest.approx(2.0)


def test_the_count_names_rows_not_judged_apart() -> None:
    from fsnn_toolbox.report.verdict import VerdictRow, count_line, information_row, skipped_row

    ok = VerdictRow("identification", "fit_quality", 99.0, 90.0, "%", True, "", ">=")
    bad = VerdictRow("identification", "inertia", 3.0, 2.0, "%", False, "", "<=")
    info = information_row(VerdictRow("identification", "x", 0.5, 0.2, "", False, "", "<="), "why")
    skip = skipped_row("identification", "y", 0.2, "", "<=", "no log")
    assert count_line([ok, ok]) == "2 of 2 checks passed"
    assert count_line([ok, bad]) == "1 of 2 checks passed"
    # a row shown as information (it would fail) or skipped is neither a pass nor a check
    assert count_line([ok, bad, info, skip]) == "1 of 2 checks passed, 2 not judged"
