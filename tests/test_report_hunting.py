"""The report's hunting section (issue 19): recipe key, content, and a built report."""

from __future__ import annotations

from pathlib import Path

import pytest

from fsnn_toolbox.errors import ConfigError
from fsnn_toolbox.report import build_report, load_recipe
from fsnn_toolbox.sim import load_scenario
from tests.test_report_build import QUICK


def test_hunting_section_sets_the_predictions_beside_the_simulation():
    from fsnn_toolbox.report.hunting import hunting_section

    sec = hunting_section(load_scenario("hunting_lugre_pid"))
    sim, df, sw = sec["table"]
    assert sim["hunting"] is True and sim["amplitude"] == pytest.approx(0.0639, rel=0.02)
    assert df["hunting"] is False and sw["hunting"] is True
    assert "does not agree" in sec["html"] and "<svg" in sec["html"]
    quiet = hunting_section(load_scenario("hunting_lugre_pid").with_overrides({"controller.ki": 0.0}))
    assert quiet["table"][0]["hunting"] is False and "Expect no hunting" in quiet["html"]
    assert "agrees with the simulation" in quiet["html"]


def test_the_hunting_figures_and_html_do_not_simulate(monkeypatch):
    """The section's simulation is the study's (hunting_study); drawing and rendering only read it."""
    from markupsafe import Markup

    import fsnn_toolbox.sim as sim
    import fsnn_toolbox.sim.hunting as sim_hunting
    from fsnn_toolbox.report.hunting import hunting_figures, hunting_html, hunting_study

    hs = hunting_study(load_scenario("hunting_lugre_pid"))

    def refuse(*_a, **_k):
        raise AssertionError("simulated while rendering")

    monkeypatch.setattr(sim, "simulate", refuse)
    monkeypatch.setattr(sim_hunting, "hunting", refuse)
    figs = hunting_figures(hs)
    assert [f.id for f in figs] == ["fig-hunting-trajectory"] and figs[0].section == "hunting"
    html = hunting_html(hs, {f.id: {"id": f.id, "svg": Markup(f.svg), "caption": f.caption} for f in figs})
    assert "<svg" in html and "does not agree" in html


def test_hunting_rows_join_the_verdict_where_asked_and_can_say_no():
    from fsnn_toolbox.report.hunting import hunting_rows, hunting_study

    hs = hunting_study(load_scenario("hunting_lugre_pid"))
    amp = hs.check.simulation.amplitude
    assert hunting_rows(hs) == []  # the recipe asks nothing: a section only
    yes, = hunting_rows(hs, expect="hunting")
    assert yes.name == "hunting" and yes.passed and yes.value == 1.0 and "hunts" in yes.detail
    no, = hunting_rows(hs, expect="no_hunting")
    assert not no.passed and no.relation == "<="
    ok, bad = (hunting_rows(hs, max_amplitude=m)[0] for m in (2 * amp, 0.5 * amp))
    assert ok.passed and not bad.passed and bad.value == pytest.approx(amp)
    quiet = hunting_study(load_scenario("hunting_lugre_pid").with_overrides({"controller.ki": 0.0}))
    q_no, q_amp = hunting_rows(quiet, expect="no_hunting", max_amplitude=1e-9)
    assert q_no.passed and q_amp.passed and q_amp.value == 0.0
    assert not hunting_rows(quiet, expect="hunting")[0].passed


def test_recipe_hunting_key_is_checked(tmp_path: Path):
    p = tmp_path / "r.toml"
    p.write_text(QUICK + '\n[hunting]\nscenario = "nowhere_scenario"\n')
    with pytest.raises(ConfigError, match=r"\[hunting\]\.scenario"):
        load_recipe(p)
    p.write_text(QUICK + '\n[hunting]\nscenario = "hunting_lugre_pid"\nmodel = "missing.json"\n')
    with pytest.raises(ConfigError, match=r"\[hunting\]\.model"):
        load_recipe(p)
    p.write_text(QUICK + '\n[hunting]\nscenario = "hunting_lugre_pid"\nspeed = 1\n')
    with pytest.raises(ConfigError, match="speed"):
        load_recipe(p)
    p.write_text(QUICK + '\n[hunting]\nscenario = "hunting_lugre_pid"\nexpect = "sometimes"\n')
    with pytest.raises(ConfigError, match=r"\[hunting\]\.expect"):
        load_recipe(p)
    p.write_text(QUICK + '\n[hunting]\nscenario = "hunting_lugre_pid"\nmax_amplitude = -1\n')
    with pytest.raises(ConfigError, match=r"\[hunting\]\.max_amplitude"):
        load_recipe(p)
    p.write_text(QUICK + '\n[hunting]\nscenario = "hunting_lugre_pid"\nexpect = "hunting"\nmax_amplitude = 0.1\n')
    r = load_recipe(p)
    assert (r.hunting_expect, r.hunting_max_amplitude) == ("hunting", 0.1)


@pytest.mark.slow
def test_report_with_a_hunting_section(tmp_path: Path):
    text = QUICK.split("[[closed_loop.run]]")[0] + '[[closed_loop.run]]\nscenario = "paper_pd"\n'
    p = tmp_path / "r.toml"
    p.write_text(text + '\n[hunting]\nscenario = "hunting_lugre_pid"\nexpect = "no_hunting"\n')
    out = build_report(p, out_dir=tmp_path / "out", formats=("html",))
    assert out.html is not None
    html = out.html.read_text()
    assert 'id="hunting"' in html and "Hunting: hunting_lugre_pid" in html
    row = next(r for r in out.study.verdict_rows if r.name == "hunting")
    assert not row.passed and out.study.verdict == "FAIL"  # it hunts: the expectation says no
    assert sum(f.section == "hunting" for f in out.figures) == 1
