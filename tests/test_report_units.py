"""The report's units follow the log (issue 13 part 1) and its fit section carries the residual
analysis and the simulation error (parts 2 and 3): quick variants of the shipped EMPS
(translational) and brake-wheel (rotational) recipes with no unit table (the column names
alone tell), and a scenario log whose names tell nothing (every unit "unknown unit")."""

from __future__ import annotations

import html as html_lib
import re
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.report import build_report

REPO = Path(__file__).resolve().parents[1]

EMPS = f"""
[report]
name = "emps_units"
title = "EMPS units"

[data]
path = "{(REPO / 'datasets' / 'DATA_EMPS.csv').as_posix()}"
time = "t_s"
position = "qm_m"
cutoff = 100.0
edge = 49
decimate = 10

[fit]
target = "force_N"
inputs = ["velocity"]
linear = ["acceleration"]
n_harmonics = 3
form = "tensor"
jump = ["velocity"]
jump_kind = "sign"
valid_fraction = 0.2
delta_epochs = 2
baselines = ["coulomb"]

[checks]
inertia = 95.1089
kv = 8557.0
lam = 160.18
e_max = 0.001
certificate = false
"""

BRAKE = f"""
[report]
name = "brake_units"
title = "Brake wheel units"

[data]
path = "{(REPO / 'datasets' / 'brake_wheel.csv').as_posix()}"
time = "t_s"
position = "q_rad"

[fit]
target = "tau_Nm"
inputs = ["velocity"]
linear = ["acceleration"]
n_harmonics = 3
form = "tensor"
jump = ["velocity"]
valid_fraction = 0.2
delta_epochs = 2
baselines = ["coulomb"]

[checks]
inertia = 0.003164
damping = 0.002
kv = 1.5
lam = 20.0
e_max = 0.05
certificate = false
"""

UNKNOWN = """
[report]
name = "unknown_units"
title = "No units in the column names"

[data]
scenario = "paper_exact"
duration = 4.0

[fit]
target = "friction"
inputs = ["q_d_dot"]
n_harmonics = 3
form = "tensor"
valid_fraction = 0.25
delta_epochs = 2
baselines = ["coulomb"]

[checks]
inertia = 0.003164
kv = 2.0
lam = 15.0
e_max = 0.05
certificate = false
"""

ROTATIONAL = ("N m", "kg m", "/rad", "rad/s", "[rad]")
TRANSLATIONAL = ("N s/m", "[m/s]", "m/s^2", " kg,", "[m]")


def _build(text: str, folder: Path):  # noqa: ANN202
    folder.mkdir(parents=True, exist_ok=True)
    recipe = folder / "recipe.toml"
    recipe.write_text(text, encoding="utf-8")
    return build_report(recipe, out_dir=folder / "out", formats=("html",))


def _section(html: str, sid: str) -> str:
    """The text of one section, figures included (SVG text elements kept as text)."""
    m = re.search(rf'<section id="{sid}"[^>]*>(.*?)</section>', html, flags=re.S)
    assert m, sid
    body = m.group(1)
    labels = " ".join(re.findall(r"<text[^>]*>([^<]*)</text>", body))  # SVG with text as text
    body = re.sub(r"<svg.*?</svg>", " ", body, flags=re.S)
    return html_lib.unescape(re.sub(r"<[^>]+>", " ", body) + " " + labels)


def _legit_rad(text: str) -> str:
    """Drop what is rightly in rad whatever the axis: angular frequencies of the loop's poles
    and the phase of the Fourier basis."""
    text = text.replace("natural frequency [rad/s]", "")
    text = re.sub(r"ω_n = \S+ rad/s", "", text)
    return text.replace("rad (of phase)", "")


@pytest.fixture(scope="module")
def emps(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    return _build(EMPS, tmp_path_factory.mktemp("emps"))


@pytest.fixture(scope="module")
def brake(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    return _build(BRAKE, tmp_path_factory.mktemp("brake"))


@pytest.fixture(scope="module")
def unknown(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    return _build(UNKNOWN, tmp_path_factory.mktemp("unknown"))


@pytest.mark.slow
def test_emps_report_is_translational(emps) -> None:  # noqa: ANN001
    assert emps.study.fit.axis == "translational"
    html = emps.html.read_text(encoding="utf-8")
    fit, gains = _section(html, "fit"), _section(html, "gains")
    for sec in (fit, gains):
        for u in ROTATIONAL:
            assert u not in _legit_rad(sec), u
    assert "N s/m" in gains and " kg," in gains and "r [m/s]" in gains and "N/m" in gains
    # the identified mass, in kg, and the position error, in m
    assert re.search(r"linear coefficient of acceleration\s+[\d.]+ kg\s", fit)
    assert "qm_m [m]" in fit and "error [m]" in fit and "velocity [m/s]" in fit
    cover = _section(html.replace("<header", '<section id="cover"').replace("</header>", "</section>"),
                     "cover")
    assert "N s/m" in cover and "kg m" not in cover and "N m" not in cover
    for row in emps.study.verdict_rows:
        assert not any(u in row.unit for u in ROTATIONAL), row


@pytest.mark.slow
def test_brake_wheel_report_is_rotational(brake) -> None:  # noqa: ANN001
    assert brake.study.fit.axis == "rotational"
    html = brake.html.read_text(encoding="utf-8")
    fit, gains = _section(html, "fit"), _section(html, "gains")
    assert "N m s/rad" in gains and "kg m^2" in gains and "r [rad/s]" in gains
    assert "N m/rad" in gains
    assert "q_rad [rad]" in fit
    assert re.search(r"linear coefficient of acceleration\s+[\d.]+ kg m\^2\s", fit)
    for sec in (fit, gains):
        for u in TRANSLATIONAL:
            assert u not in sec, u


def test_unknown_units_are_never_guessed(unknown) -> None:  # noqa: ANN001
    assert unknown.study.fit.axis is None
    html = unknown.html.read_text(encoding="utf-8")
    gains = _legit_rad(_section(html, "gains"))
    assert "unknown unit" in gains
    for u in (*ROTATIONAL, *TRANSLATIONAL):
        assert u not in gains, u
    assert unknown.study.to_dict()["units"]["inertia"] is None


def test_residual_analysis_and_simulation_error_in_the_fit(emps) -> None:  # noqa: ANN001
    ids = [f.id for f in emps.figures]
    for fid in ("fig-fit-resid", "fig-fit-compare", "fig-fit-compare-resid"):
        assert fid in ids
    html = emps.html.read_text(encoding="utf-8")
    fit = _section(html, "fit")
    idn = emps.study.ident
    assert idn.resid is not None and idn.resid.verdict() in fit
    assert idn.resid.ccf is not None and idn.resid.input_name == "velocity"
    # the shown simulation error is the measured position against the simulated one
    c = idn.compare
    fr = c.frame
    err = np.asarray(fr["qm_m"]) - np.asarray(fr["simulated_position"])
    assert c.metrics.rmse == pytest.approx(float(np.sqrt(np.mean(err ** 2))), rel=1e-9)
    assert c.n_rows == 24841 and c.units["output"] == "m"
    assert f"RMSE {c.metrics.rmse:.4g}".replace("-", "−") in fit
    # a simulation that tracks the log: a broken forward model (or a wrong drive) would not
    assert c.metrics.fit_percent > 50.0  # 71 % with 3 harmonics; 95 % with the recipe's 5
    d = emps.study.to_dict()
    assert d["simulation_error"]["rmse"] == pytest.approx(c.metrics.rmse)
    assert d["resid"]["white"] is idn.resid.white


def test_no_simulation_without_a_position(unknown) -> None:  # noqa: ANN001
    ids = [f.id for f in unknown.figures]
    assert "fig-fit-resid" in ids and "fig-fit-compare" not in ids
    assert unknown.study.ident.compare is None
    note = unknown.study.ident.compare_note
    assert note.startswith("not simulated") and note in _section(unknown.html.read_text(encoding="utf-8"), "fit")
