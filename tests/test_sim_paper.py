"""The paper's study reproduces its qualitative results; the CLI commands behave."""

from __future__ import annotations

import json

import pytest

from fsnn_toolbox.cli import main
from fsnn_toolbox.sim.paper import run_paper_study


@pytest.fixture(scope="module")
def study():
    return run_paper_study(alternatives=False, sweep=False, transfer=False)


def _run(study, controller, n=None):
    return next(r for r in study.runs if r["controller"] == controller and r["n_harmonics"] == n)


def test_paper_networks_have_17_and_101_neurons_at_a_quarter_of_the_bound(study):
    n2, n5 = _run(study, "pd_fsnn", 2), _run(study, "pd_fsnn", 5)
    assert (n2["n_neurons"], n5["n_neurons"]) == (17, 101)
    # eta = 0.25 * 2 / ||phi||^2 with ||phi||^2 = 1 + N^2, F = eta / 0.01 s
    assert n2["learning_gain"] == pytest.approx(0.25 * 2 / 5 / 0.01)
    assert n5["learning_gain"] == pytest.approx(0.25 * 2 / 26 / 0.01)
    assert "2 / sup||phi||^2" in n2["bound_used"]


def test_tracking_error_does_not_grow_and_beats_pd_alone_3x(study):
    pd = _run(study, "pd")
    for n in (2, 5):
        r = _run(study, "pd_fsnn", n)
        assert r["rms_e_last5s"] <= r["rms_e_first5s"]
        w = r["rms_e_per_5s"]
        assert max(w[4:]) <= 1.05 * min(w[:4])  # no growth in the second half
        assert pd["rms_e_last5s"] >= 3 * r["rms_e_last5s"]


def test_101_neurons_fit_the_friction_better_than_17(study):
    assert _run(study, "pd_fsnn", 5)["fsnn_friction_rmse_last5s"] < _run(study, "pd_fsnn", 2)["fsnn_friction_rmse_last5s"]


def test_exact_compensation_is_the_ideal(study):
    ex = _run(study, "exact")
    assert ex["rms_e_last5s"] < min(_run(study, "pd_fsnn", n)["rms_e_last5s"] for n in (2, 5))


@pytest.mark.slow
def test_cli_paper_json_and_out(tmp_path, capsys):
    assert main(["paper", "--json", "--no-alternatives", "--out", str(tmp_path)]) == 0
    d = json.loads(capsys.readouterr().out)
    keys = {"controller", "n_harmonics", "n_neurons", "rms_e_first5s", "rms_e_last5s",
            "fsnn_friction_rmse_last5s", "weights_converged", "weights_settle_time_s", "learning_gain",
            "learning_map", "bound_used"}
    assert all(keys <= set(r) for r in d["runs"])
    assert d["duration_s"] == 40.0
    # 40 s is too short for the paper's weights to settle (they still move 8-12 % per period)
    assert [r["weights_converged"] for r in d["runs"]] == [None, False, False, None]
    assert len(d["learning_rate_sweep"]) == 10 and len(d["transfer"]) == 2
    assert [c["inputs"] for c in d["transfer"][0]["cases"]] == [["q_d", "q_d_dot"], ["q_d_dot"], ["q_dot"]]
    assert [r["controller"] for r in d["runs"]] == ["pd", "pd_fsnn", "pd_fsnn", "exact"]
    assert (tmp_path / "paper.json").exists() and (tmp_path / "paper_n5.csv").exists()


@pytest.mark.parametrize("value", ["abc", "5", "nan", "12.345"])
def test_cli_paper_bad_duration_exits_2(capsys, value):
    assert main(["paper", "--duration", value, "--json"]) == 2
    err = capsys.readouterr().err
    assert "--duration" in err and len(err.strip().splitlines()) == 1


def test_learning_rate_sweep_scales_the_gain():
    from fsnn_toolbox.sim.paper import learning_rate_sweep

    recs = learning_rate_sweep(duration=10.0, factors=(1.0, 4.0), scenarios=("paper_n2",))
    assert [r["adaptation_gain"] for r in recs] == pytest.approx([10.0, 40.0])
    assert [r["learning_period"] for r in recs] == pytest.approx([0.01, 0.0025])
    assert all(r["weights_converged"] is False for r in recs)  # 10 s: never


def test_cli_simulate(tmp_path, capsys):
    assert main(["simulate", "paper_exact", "--json", "--out", str(tmp_path)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "ok" and d["metrics"]["rms_e_last"] < 1e-3
    import pandas as pd

    frame = pd.read_csv(tmp_path / "paper_exact.csv")
    for col in ("t", "q", "q_dot", "q_d", "e", "r", "tau", "tau_fsnn", "friction", "w_norm", "tau_pd"):
        assert col in frame.columns
    assert len(frame) == 4001


@pytest.mark.parametrize("text, key", [
    ("[plant]\ninertia = 1\nfoo = 2\n", "plant.foo"),
    ("[plant]\ninertia = 1\n[controller]\nkind = 'lqr'\n", "controller.kind"),
    ("[plant]\ninertia = 1\n[friction]\nmodel = 'coulomb'\nfc = -1\n", "'fc'"),
    ("[plant]\ninertia = 1\n[time]\nmode = 'fast'\n", "time.mode"),
    ("[plant]\ninertia = 1\n[time]\nduration = 1\nlog_interval = 0.3\n", "time.duration"),
    ("[plant]\ninertia = 0\n", "'inertia'"),
    ("[plant\ninertia = 1\n", "invalid TOML"),
    ("[plant]\ninertia = 1\n[controller]\nkind = 'pd_fsnn'\ninputs = ['e']\n", "controller.domains"),
])
def test_cli_simulate_bad_scenarios_exit_2_naming_the_key(tmp_path, capsys, text, key):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    out = tmp_path / "out"
    assert main(["simulate", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_jump_neuron_fits_the_friction_step_better():
    from fsnn_toolbox.sim import load_scenario, simulate

    plain = simulate(load_scenario("paper_n2"))
    jump = simulate(load_scenario("paper_n2").with_overrides({"controller.jump": ["q_d_dot"]}))
    assert jump.basis.n_neurons == 18
    assert jump.summary["fsnn_friction_rmse_last"] < 0.8 * plain.summary["fsnn_friction_rmse_last"]
