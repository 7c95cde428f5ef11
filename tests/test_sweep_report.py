"""The robustness summary (against scipy and hand counts) and the report section."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from fsnn_toolbox.report.robustness import robustness_figures, robustness_section
from fsnn_toolbox.sweep import run_chunk, spearman, summarize, sweep_from_dict

SPEC = {
    "sweep": {"name": "rep", "scenario": "paper_n2", "seed": 4, "samples": 4, "chunk_size": 8},
    "overrides": {"time.step": 1e-3, "time.duration": 0.5, "metrics.first_window": 0.1,
                  "metrics.last_window": 0.2},
    "grid": {"controller.kv": [1.0, 2.0, 4.0]},
    "random": {"friction.fc": {"dist": "uniform", "low": 5.0, "high": 15.0, "also": ["friction.fs"]}},
    "spec": {"e_max": 0.03},
    "bounds": {"eps_bound": 1.5},
    "summary": {"heatmap": ["friction.fc", "controller.kv"], "bins": 3, "worst": 3},
}


@pytest.fixture(scope="module")
def sweep():
    spec = sweep_from_dict(SPEC, source="rep.toml")
    runs = run_chunk(spec, 0, spec.n_runs)
    return spec, runs, summarize(runs, spec)


def test_spearman_matches_scipy():
    rng = np.random.default_rng(0)
    x = rng.normal(size=200)
    y = x**3 + rng.normal(size=200)
    y[:20] = y[0]  # ties
    assert spearman(x, y) == pytest.approx(stats.spearmanr(x, y).statistic, rel=1e-12)
    assert math.isnan(spearman(np.ones(10), y[:10]))


def test_summary_counts(sweep):
    spec, runs, s = sweep
    assert s.n_runs == 12 and s.n_diverged == int(runs["diverged"].sum())
    assert s.fraction_meeting_spec == runs["meets_spec"].mean()
    assert s.fraction_bound_held == runs["bound_held"].mean()
    assert s.fraction_design_meets_spec == runs["design_meets_spec"].mean()
    reg = s.region
    assert sum(reg[k]["inside_bound"] + reg[k]["outside_bound"] for k in reg) == 12
    assert reg["design_ok"]["inside_bound"] == int((runs["design_meets_spec"] & runs["bound_held"]).sum())
    # e_bound = 1.5 / K_v / 15 <= 0.03 only for K_v >= 3.33: the K_v = 4 grid point
    assert reg["design_ok"]["inside_bound"] + reg["design_ok"]["outside_bound"] == 4
    for row in s.sensitivity:
        col = runs[row["parameter"]].to_numpy()
        assert row["spearman"] == pytest.approx(stats.spearmanr(col, runs["max_e_last"]).statistic, rel=1e-12)
    worst = runs.sort_values("max_e_last", ascending=False).head(3)
    assert [w["run"] for w in s.worst] == worst["run"].tolist()
    assert s.target_quantiles["max"] == runs["max_e_last"].max()


def test_heatmap_cells(sweep):
    spec, runs, s = sweep
    hm = s.heatmap
    assert hm["x"] == "friction.fc" and hm["y"] == "controller.kv"
    count = np.array(hm["count"])
    assert count.shape == (3, 3) and count.sum() == 12
    # the grid axis gets one row per grid value
    assert count.sum(axis=1).tolist() == [4, 4, 4]
    held = np.array(hm["fraction_bound_held"], dtype=float)
    row = runs[runs["controller.kv"] == 4.0]
    xi = np.clip(np.searchsorted(hm["x_edges"], row["friction.fc"], side="right") - 1, 0, 2)
    for c in range(3):
        m = xi == c
        if m.any():
            assert held[2, c] == pytest.approx(row["bound_held"][m].mean())
        else:
            assert math.isnan(held[2, c])


def test_section_html_and_figures(sweep):
    spec, runs, s = sweep
    sec = robustness_section(s, runs)
    assert set(sec) == {"title", "html", "table"}
    assert sec["title"] == "Robustness: sweep rep"
    html = sec["html"]
    assert html.count("<svg") == 2 and "&lt;tr&gt;" not in html
    assert "Where the computed bounds hold" in html and "Worst cases" in html
    ids = re.findall(r'<figure id="([^"]+)"', html)
    assert ids == ["fig-robustness-heatmap", "fig-robustness-hist"]
    assert {r["quantity"] for r in sec["table"]} >= {"runs", "meeting the spec", "inside the computed bound on |r|"}
    figs = robustness_figures(s)  # without the runs table: the heat maps only
    assert [f.id for f in figs] == ["fig-robustness-heatmap"]


def test_section_escapes_user_text(sweep):
    spec, runs, s = sweep
    import dataclasses

    evil = dataclasses.replace(s, name="<script>x</script>")
    html = robustness_section(evil, runs)["html"]
    assert "<script>" not in html and "&lt;script&gt;" in html


def test_all_diverged_summary_does_not_crash(sweep):
    spec, runs, s = sweep
    bad = runs.copy()
    bad["diverged"] = True
    bad["meets_spec"] = False
    bad["bound_held"] = False
    t = summarize(bad, spec)
    assert t.n_diverged == 12 and math.isnan(t.target_quantiles["median"])
    assert robustness_section(t, bad)["html"]
    assert isinstance(pd.DataFrame(t.sensitivity), pd.DataFrame)


def test_section_from_a_sweep_folder(tmp_path):
    from fsnn_toolbox.errors import ConfigError
    from fsnn_toolbox.report.robustness import robustness_section_from_folder
    from fsnn_toolbox.sweep import read_summary, run_sweep

    spec = sweep_from_dict(SPEC, source="rep.toml")
    res = run_sweep(spec, tmp_path)
    back = read_summary(res.folder)
    assert back.n_runs == res.summary.n_runs and back.sensitivity == res.summary.sensitivity
    assert back.heatmap["count"] == res.summary.heatmap["count"]
    sec = robustness_section_from_folder(res.folder)
    assert sec["html"].count("<svg") == 2
    with pytest.raises(ConfigError, match="not a finished sweep folder"):
        robustness_section_from_folder(tmp_path / "nothing")


@pytest.mark.slow
def test_robustness_section_appears_in_the_report(tmp_path):
    from fsnn_toolbox.errors import ConfigError
    from fsnn_toolbox.report import build_report, load_recipe
    from fsnn_toolbox.sweep import run_sweep

    res = run_sweep(sweep_from_dict(SPEC, source="rep.toml"), tmp_path / "sweeps")
    t = np.arange(600) * 0.01
    v = 0.8 * np.sin(2.0 * t)
    f = 1.5 * np.tanh(v / 0.05) + 0.3 * v
    rows = "\n".join(f"{a!r},{b!r},{c!r}" for a, b, c in zip(t.tolist(), v.tolist(), f.tolist()))
    (tmp_path / "log.csv").write_text(f"t,v,f\n{rows}\n")
    body = """
[report]
name = "rob"
[data]
path = "log.csv"
time = "t"
[fit]
target = "f"
inputs = ["v"]
n_harmonics = 3
delta_epochs = 2
baselines = ["tanh"]
[checks]
inertia = 0.003164
kv = 2.0
lam = 15.0
certificate = false
[robustness]
sweep = "SWEEP"
"""
    recipe = tmp_path / "rob.toml"
    recipe.write_text(body.replace("SWEEP", str(res.folder.relative_to(tmp_path))))
    out = build_report(recipe, out_dir=tmp_path / "out", formats=("html",))
    html = out.html.read_text()
    section = html[html.index('<section id="robustness"'):html.index('<section id="reproducibility"')]
    assert section.count("<svg") == 2 and "fig-robustness" in section
    bad = tmp_path / "bad.toml"
    bad.write_text(body.replace("SWEEP", "nowhere"))
    with pytest.raises(ConfigError, match=r"\[robustness\].sweep"):
        load_recipe(bad)
