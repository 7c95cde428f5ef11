"""The report's closed-loop sections on the identified machine (issue 14 part 6)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.errors import ConfigError
from fsnn_toolbox.report.machine import period_rms, time_to_converged_error, time_to_level

ROOT = Path(__file__).resolve().parents[1]


def test_period_rms_and_the_convergence_times_say_yes_and_no():
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    e = np.exp(-t) + 0.01 * np.sin(2 * np.pi * t)
    rms = period_rms(t, e, 1.0)
    assert rms.size == 10 and np.all(np.diff(rms[:4]) < 0)
    tc = time_to_converged_error(rms, 1.0)
    assert 2.0 <= tc <= 6.0
    # a run still falling at the end has not converged before its last period
    assert time_to_converged_error(np.array([8.0, 4.0, 2.0, 1.0]), 1.0) == 3.0
    # the common level: reached at once, late, or never
    assert time_to_level(np.array([0.5, 0.4, 0.45]), 1.0, 0.5) == 0.0
    assert time_to_level(np.array([2.0, 0.4, 0.6, 0.45]), 1.0, 0.5) == 3.0
    assert math.isnan(time_to_level(np.array([0.1, 0.9]), 1.0, 0.5))


def _recipe(tmp_path: Path, machine: str) -> Path:
    src = (ROOT / "reports" / "emps.toml").read_text()
    src = src[: src.index("\n[machine]") + 1] + machine
    src = src.replace('path = "../datasets/DATA_EMPS.csv"', f'path = "{ROOT / "datasets" / "DATA_EMPS.csv"}"')
    p = tmp_path / "r.toml"
    p.write_text(src)
    return p


@pytest.mark.parametrize("machine, needle", [
    ('[machine]\nreplay = ["nope.toml"]\n', "nope.toml"),
    ('[machine]\nreplay = "x.toml"\n', "[machine].replay"),
    ('[machine]\ntwin = []\nlabels_twin = ["a"]\n', "[machine].labels_twin"),
    ('[machine]\ncolour = 1\n', "[machine].colour"),
])
def test_bad_machine_table_is_a_clear_error(tmp_path, machine, needle):
    from fsnn_toolbox.report.recipe import load_recipe

    with pytest.raises(ConfigError) as ei:
        load_recipe(_recipe(tmp_path, machine))
    assert needle in str(ei.value)


@pytest.mark.slow
def test_emps_report_replays_the_fit_better_than_the_idim_model(tmp_path):
    from fsnn_toolbox.cli import main

    rc = main(["report", str(ROOT / "reports" / "emps.toml"), "--out", str(tmp_path), "--format", "html",
               "--quiet"])
    assert rc in (0, 3)  # written (the verdict is the recipe's)
    html = (tmp_path / "emps.html").read_text()
    sec = html[html.index('id="machine"'):]
    sec = sec[: sec.index("</section>")]
    rows = re.findall(r"<tr><td>([^<]*)</td><td>([0-9.e+-]+)</td>", sec)
    rel = {lab: float(v) for lab, v in rows}
    fsnn = rel["fitted FSNN model"]
    idim = next(v for k, v in rel.items() if k.startswith("IDIM"))
    assert 5.0 < idim < 5.6 and fsnn < idim - 0.5
    assert "check_cascade on the plant" in sec and "Compensation study on the identified twin" in sec
    assert sec.count("<svg") >= 2


def test_machine_rows_join_the_verdict_and_can_say_no():
    from fsnn_toolbox.report.machine import machine_rows

    sec = {"replay": [{"label": "fitted", "force_rel_pct": 4.3}, {"label": "IDIM", "force_rel_pct": 5.3}],
           "gains": {"checks": [{"name": "sampled_stable", "passed": True, "value": 0.96, "limit": 1.0,
                                 "detail": "radius < 1"}]},
           "warm_faster": True, "common_level": 1e-3}
    rows = {r.name: r for r in machine_rows(sec)}
    assert set(rows) == {"replay_force_error", "drive: sampled_stable", "warm_start_faster"}
    assert all(r.passed for r in rows.values())
    sec["replay"][0]["force_rel_pct"] = 6.0
    sec["warm_faster"] = False
    sec["gains"]["checks"][0].update(passed=False, value=1.2)
    assert not any(r.passed for r in machine_rows(sec))
    assert machine_rows({"replay": [{"label": "only", "force_rel_pct": 4.0}]}) == []


def _short(tmp_path: Path, name: str, duration: float) -> Path:
    """A shipped brake-wheel machine scenario, shortened, its log path made absolute."""
    src = (ROOT / "reports" / "scenarios" / f"{name}.toml").read_text()
    src = re.sub(r"(?m)^duration = .*$", f"duration = {duration}", src)
    src = src.replace('file = "../../datasets/', f'file = "{ROOT / "datasets"}/')
    p = tmp_path / f"{name}.toml"
    p.write_text(src)
    return p


def test_machine_study_then_figures_and_html_without_simulating(tmp_path, monkeypatch):
    """The section's simulations are machine_study's; its figures and HTML only read them."""
    from markupsafe import Markup

    import fsnn_toolbox.sim as sim
    from fsnn_toolbox.report.machine import (
        machine_figures,
        machine_html,
        machine_rows,
        machine_section,
        machine_study,
    )

    model = ROOT / "reports" / "scenarios" / "brake_wheel_model.json"
    replay = [("fitted", _short(tmp_path, "brake_wheel_replay_fsnn", 6.0)),
              ("", _short(tmp_path, "brake_wheel_replay_true", 6.0))]
    twin = [("zero", _short(tmp_path, "brake_wheel_twin_zero", 12.6)),
            ("warm", _short(tmp_path, "brake_wheel_twin_warm", 12.6))]
    ms = machine_study(replay, twin, model_file=model)
    sec = ms.section
    assert [r["label"] for r in sec["replay"]] == ["fitted", "brake_wheel_replay_true"]
    assert sec["replay"][0]["plant"] == "fitted model" and sec["replay"][0]["status"] == "ok"
    assert all(math.isfinite(r["force_rel_pct"]) for r in sec["replay"])
    assert [r["what"] for r in sec["twin"]] == ["online FSNN from zero", "online FSNN, warm-started"]
    assert all(len(r["period_rms"]) == 2 for r in sec["twin"])  # two whole periods of 2 pi s
    assert isinstance(sec["warm_faster"], bool) and sec["common_level"] > 0
    assert sec["gains"] is None  # a PD replay: no cascade to check
    rows = machine_rows(sec)
    assert [r.name for r in rows] == ["replay_force_error", "warm_start_faster"]
    assert len(ms.replay_traces) == 2 and ms.replay_traces[0][1]["t"].size > 100

    def refuse(*_a, **_k):
        raise AssertionError("simulated while rendering")

    monkeypatch.setattr(sim, "simulate", refuse)
    figs = machine_figures(ms)
    assert [f.id for f in figs] == ["fig-machine-replay", "fig-machine-twin"]
    html = machine_html(ms, {f.id: {"id": f.id, "svg": Markup(f.svg), "caption": f.caption} for f in figs})
    assert html.count("<svg") == 2 and "Replay of the logged loop" in html
    assert "Compensation study on the identified twin" in html and "<h3>The drive" not in html
    monkeypatch.undo()
    # the one-call form gives the same tables
    one = machine_section(replay[:1], [], model_file=model)
    assert one["replay"][0] == sec["replay"][0] and one["twin"] == [] and one["html"].count("<svg") == 1
