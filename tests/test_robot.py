"""Robot stage (issue 26): regressor against Pinocchio's RNEA, IDIM on synthetic arms with known
friction, the spec and log rules, the CLI and its bad-input table."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from tests._support import REQUIRE_ALL, have_module  # noqa: E402

if not have_module("pinocchio") and REQUIRE_ALL:
    raise RuntimeError("FSNN_REQUIRE_ALL=1 but Pinocchio is not installed: pip install 'fsnn_toolbox[robot]'")
pin = pytest.importorskip("pinocchio", reason="robot identification needs Pinocchio: pip install 'fsnn_toolbox[robot]'")

from fsnn_toolbox.cli import main  # noqa: E402
from fsnn_toolbox.data.rows import TruncatedRowWarning, complete_rows  # noqa: E402
from fsnn_toolbox.errors import ConfigError, DatasetError  # noqa: E402
from fsnn_toolbox.robot import Arm, fit_robot, load_robot_model, load_robot_spec  # noqa: E402

DATA = Path(__file__).parent / "data"
URDF = DATA / "two_link.urdf"
GAINS = (2.0, 1.5)
ARMATURE = (0.05, 0.02)
LINEAR = ((1.5, 2.0, 0.3), (0.8, 1.0, -0.2))   # viscous N m s/rad, Coulomb N m, offset N m


def _friction(v: np.ndarray, j: int, kind: str) -> np.ndarray:
    b, fc, c = LINEAR[j]
    f = b * v + fc * np.sign(v) + c
    if kind == "stribeck":  # breakaway 2.5 Fc decaying over 0.15 rad/s, and a quadratic drag
        f = f + 1.5 * fc * np.sign(v) * np.exp(-(v / 0.15) ** 2) - 1.2 * b * v * np.abs(v)
    return f


def _write_run(path: Path, seed: int, *, kind: str = "linear", payload: float = 0.0, n: int = 3000,
               cut_last: bool = False, payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
    """A jittered headerless log: t, q1, q2, v1, v2, current1, current2."""
    rng = np.random.default_rng(seed)
    model = pin.buildModelFromUrdf(str(URDF))
    if payload:
        fid = model.getFrameId("flange")
        fr = model.frames[fid]
        model.appendBodyToJoint(fr.parentJoint, pin.Inertia(payload, np.array(payload_com), np.zeros((3, 3))),
                                fr.placement)
    data = model.createData()
    t = 0.01 * np.arange(n) + rng.uniform(-0.002, 0.002, n)
    t[0] = 0.0
    amp = rng.uniform(0.4, 0.9, (2, 3))
    fr_ = rng.uniform(0.15, 0.6, (2, 3))
    ph = rng.uniform(0, 2 * np.pi, (2, 3))
    w = 2 * np.pi * fr_
    q = np.stack([(amp[j] * np.sin(w[j] * t[:, None] + ph[j])).sum(1) for j in range(2)], 1)
    v = np.stack([(amp[j] * w[j] * np.cos(w[j] * t[:, None] + ph[j])).sum(1) for j in range(2)], 1)
    a = np.stack([(-amp[j] * w[j] ** 2 * np.sin(w[j] * t[:, None] + ph[j])).sum(1) for j in range(2)], 1)
    tau = np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(n)])
    tau += a * np.array(ARMATURE) + np.stack([_friction(v[:, j], j, kind) for j in range(2)], 1)
    cur = tau / np.array(GAINS) + rng.normal(0, 0.01, tau.shape)
    rows = np.column_stack([t + 100.0, q, v, cur])
    lines = [",".join(f"{x:.6f}" for x in r) for r in rows]
    if cut_last:
        lines[-1] = ",".join(lines[-1].split(",")[:4])
    path.write_text("\n".join(lines) + "\n")


def _spec(folder: Path, runs: list[tuple[str, float]], *, extra: str = "", robot_extra: str = 'flange = "flange"',
          urdf: str | None = None) -> Path:
    text = f"""[robot]
name = "two"
urdf = "{urdf or URDF}"
drive_gains = [{GAINS[0]}, {GAINS[1]}]
{robot_extra}
[log]
format = "csv"
header = false
time = 1
position = [2, 3]
velocity = [4, 5]
current = [6, 7]
{extra}
"""
    for f, m in runs:
        text += f'[[run]]\nfile = "{f}"\n' + (f"payload_mass = {m}\n" if m else "")
    p = folder / "two.toml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def linear_arm(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    d = tmp_path_factory.mktemp("arm")
    _write_run(d / "a.csv", 1)
    _write_run(d / "b.csv", 2, payload=0.7)
    _write_run(d / "c.csv", 3)
    spec = load_robot_spec(_spec(d, [("a.csv", 0.0), ("b.csv", 0.7)],
                                 extra="[friction]\nn_harmonics = [2, 3]\nridge = [1e-8, 1e-6]\nstick_velocity = 0.0"))
    return d, fit_robot(spec)


def test_regressor_times_urdf_parameters_is_rnea() -> None:
    """The regressor (per sample, Pinocchio) with the URDF's standard parameters reproduces
    RNEA, and the payload term reproduces RNEA of the arm with the mass appended."""
    arm = Arm.from_urdf(URDF, flange="flange")
    rng = np.random.default_rng(0)
    q, v, a = (rng.normal(size=(5, 2)) for _ in range(3))
    Y = arm.regressor(q, v, a)
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    tau = np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(5)])
    np.testing.assert_allclose(Y @ arm.nominal_params(), tau, rtol=1e-10, atol=1e-10)
    fr = model.frames[model.getFrameId("flange")]
    model.appendBodyToJoint(fr.parentJoint, pin.Inertia(0.9, np.zeros(3), np.zeros((3, 3))), fr.placement)
    data = model.createData()
    tau_l = np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(5)])
    np.testing.assert_allclose(Y @ (arm.nominal_params() + arm.payload_params(0.9)), tau_l, rtol=1e-10, atol=1e-10)


def test_base_parameters_count_and_grouping(linear_arm: tuple[Path, object]) -> None:
    """A planar 2R arm about parallel axes has 8 base parameters with both rotor inertias
    (textbook: 4 per link minus the 2 that gravity and the axis make collinear): the grouping
    reproduces the full regressor's torque."""
    _, model = linear_arm
    arm = model.arm  # type: ignore[attr-defined]
    base = model.base  # type: ignore[attr-defined]
    rng = np.random.default_rng(5)
    q, v, a = (rng.normal(size=(50, 2)) for _ in range(3))
    Y = arm.regressor(q, v, a)
    W = np.concatenate([Y, np.stack([np.diag(r) for r in a])], axis=2)
    pi = np.concatenate([arm.nominal_params(), ARMATURE])
    beta = pi[list(base.index)] + base.grouping @ pi[list(base.dependent)]
    np.testing.assert_allclose(W[:, :, list(base.index)] @ beta, W @ pi, rtol=1e-8, atol=1e-8)
    assert len(base.index) == 7  # planar 2R about y: m-c terms and Iyy of each link, one armature merged


def test_linear_friction_and_torque_recovered(linear_arm: tuple[Path, object]) -> None:
    d, model = linear_arm
    fl = model.friction_weights("linear")  # type: ignore[attr-defined]
    for j in range(2):
        np.testing.assert_allclose(fl[j], LINEAR[j], rtol=0.05, atol=0.03)
    pred = model.predict(model.read_log(d / "c.csv"))  # type: ignore[attr-defined]
    f = pred.figures()
    assert max(f["linear"]["rel_err_percent"]) < 4.0
    assert max(f["fsnn"]["rel_err_percent"]) < 4.5
    # a payload left out is seen: the same run with 0.7 kg predicted without it is worse
    with_p = model.predict(model.read_log(d / "b.csv", payload_mass=0.7)).figures()  # type: ignore[attr-defined]
    without = model.predict(model.read_log(d / "b.csv")).figures()  # type: ignore[attr-defined]
    assert max(with_p["fsnn"]["rel_err_percent"]) < 4.5
    assert min(without["fsnn"]["rel_err_percent"]) > 2 * max(with_p["fsnn"]["rel_err_percent"])


@pytest.mark.slow
def test_fsnn_beats_linear_on_stribeck_friction(tmp_path: Path) -> None:
    """With breakaway friction and quadratic drag (not in the linear model) the FSNN predicts an
    unseen run better; with linear friction (above) it does not lose."""
    for i, s in enumerate((11, 12, 13)):
        _write_run(tmp_path / f"s{i}.csv", s, kind="stribeck")
    spec = load_robot_spec(_spec(tmp_path, [("s0.csv", 0.0), ("s1.csv", 0.0)],
                                 extra="[friction]\nn_harmonics = [3, 5, 8]\nstick_velocity = 0.0\n"
                                       "presliding = 0\nload = false"))
    model = fit_robot(spec)
    f = model.predict(model.read_log(tmp_path / "s2.csv")).figures()
    assert all(a < 0.7 * b for a, b in zip(f["fsnn"]["rel_err_percent"], f["linear"]["rel_err_percent"]))


def test_model_file_round_trip(linear_arm: tuple[Path, object], tmp_path: Path) -> None:
    d, model = linear_arm
    p = tmp_path / "m.json"
    model.save(p)  # type: ignore[attr-defined]
    back = load_robot_model(p)
    log = back.read_log(d / "c.csv")
    a = model.predict(log).tau  # type: ignore[attr-defined]
    b = back.predict(log).tau
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    doc = json.loads(p.read_text())
    assert doc["schema_version"] == 1 and "layout" in doc
    doc["schema_version"] = 99
    p.write_text(json.dumps(doc))
    with pytest.raises(Exception, match="schema_version 99"):
        load_robot_model(p)


def test_short_last_row_read_with_warning_short_middle_row_error(tmp_path: Path) -> None:
    assert complete_rows([3, 3, 3], 3, label="x.csv", first_line=1) == 3
    with pytest.warns(TruncatedRowWarning, match=r"x\.csv: line 3 "):
        assert complete_rows([3, 3, 1], 3, label="x.csv", first_line=1) == 2
    with pytest.raises(DatasetError, match=r"x\.csv: line 2 has 1 field"):
        complete_rows([3, 1, 3], 3, label="x.csv", first_line=1)
    _write_run(tmp_path / "cut.csv", 4, n=400, cut_last=True)
    arm_spec = load_robot_spec(_spec(tmp_path, [("cut.csv", 0.0)]))
    from fsnn_toolbox.robot import read_robot_log

    with pytest.warns(TruncatedRowWarning, match=r"cut\.csv: line 400 has 4 fields, expected 7"):
        read_robot_log(tmp_path / "cut.csv", arm_spec.layout, n_joints=2, drive_gains=GAINS)


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_fit_and_compare_json(linear_arm: tuple[Path, object], tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    d, _ = linear_arm
    spec = _spec(tmp_path, [(str(d / "a.csv"), 0.0)], extra="[friction]\nn_harmonics = 2\nridge = 1e-6")
    rc, out, err = _cli(capsys, "robot", "fit", str(spec), "-o", str(tmp_path / "m.json"), "--json")
    assert rc == 0, err
    fit = json.loads(out)
    assert fit["joints"] == ["j1", "j2"] and all("std" in b for b in fit["base_parameters"])
    # the CV's choices among the default pre-sliding / load candidates are reported
    assert isinstance(fit["presliding"], list) and isinstance(fit["load"], bool)
    rc, out, err = _cli(capsys, "robot", "compare", str(tmp_path / "m.json"), str(d / "c.csv"), "--json",
                        "-o", str(tmp_path / "p.csv"))
    assert rc == 0, err
    res = json.loads(out)
    assert set(res) >= {"joints", "rel_err_percent", "rms", "n_samples", "baseline"}
    assert len(res["rel_err_percent"]) == 2 and res["n_samples"] > 2000
    assert math.isfinite(res["baseline"]["rel_err_percent"][0])
    assert (tmp_path / "p.csv").read_text().startswith("log,t_s,j1_tau_Nm")


def _bad(capsys: pytest.CaptureFixture[str], spec: Path, tmp_path: Path, match: str) -> None:
    rc, out, err = _cli(capsys, "robot", "fit", str(spec), "-o", str(tmp_path / "never.json"))
    assert rc == 2, err
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert match in err, err
    assert not (tmp_path / "never.json").exists()


def test_bad_input_table(linear_arm: tuple[Path, object], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d, _ = linear_arm
    run = [(str(d / "a.csv"), 0.0)]
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot")
    _bad(capsys, _spec(tmp_path, run, urdf=str(broken)), tmp_path, "the URDF does not parse")
    # joint count: a six-joint layout on a two-joint URDF
    t = _spec(tmp_path, run).read_text().replace("position = [2, 3]", "position = [2, 3, 2, 3, 2, 3]") \
        .replace("velocity = [4, 5]\n", "").replace("current = [6, 7]", "current = [6, 7, 6, 7, 6, 7]") \
        .replace(f"drive_gains = [{GAINS[0]}, {GAINS[1]}]", "drive_gains = [1, 1, 1, 1, 1, 1]")
    (tmp_path / "six.toml").write_text(t)
    _bad(capsys, tmp_path / "six.toml", tmp_path, "6 position columns, the arm 2 joints")
    t = _spec(tmp_path, run).read_text().replace("current = [6, 7]", "current = [6, 40]")
    (tmp_path / "col.toml").write_text(t)
    _bad(capsys, tmp_path / "col.toml", tmp_path, "no column 40")
    noflange = tmp_path / "noflange.urdf"
    noflange.write_text(URDF.read_text().replace('"flange"', '"hand_link"'))
    _bad(capsys, _spec(tmp_path, [(str(d / "b.csv"), 0.7)], robot_extra="", urdf=str(noflange)), tmp_path,
         "a payload needs the flange frame it hangs on")
    _bad(capsys, _spec(tmp_path, [(str(d / "b.csv"), 0.7)], robot_extra='flange = "hand"'), tmp_path,
         "no frame 'hand'")


def test_the_issue_spec_form_is_accepted(tmp_path: Path, linear_arm: tuple[Path, object]) -> None:
    """The issue's spec (no flange key, a payload run) reads; the flange is found by name."""
    d, _ = linear_arm
    spec = load_robot_spec(_spec(tmp_path, [(str(d / "a.csv"), 0.0), (str(d / "b.csv"), 0.7)], robot_extra=""))
    assert spec.flange is None and spec.runs[1].payload_mass == 0.7
    assert Arm.from_urdf(spec.urdf).flange == "flange"


def test_spec_errors_name_the_key(tmp_path: Path) -> None:
    p = _spec(tmp_path, [("a.csv", 0.0)])
    with pytest.raises(ConfigError, match="run.0.file 'a.csv': no such file"):
        load_robot_spec(p)
    p.write_text(p.read_text().replace("time = 1", "time = 0"))
    with pytest.raises(ConfigError, match="1-based"):
        load_robot_spec(p)


def test_joint_compensator_export(linear_arm: tuple[Path, object], tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    d, model = linear_arm
    p = tmp_path / "m.json"
    model.save(p)  # type: ignore[attr-defined]
    est = model.joint_compensator("j2")  # type: ignore[attr-defined]
    v = np.linspace(-1.0, 1.0, 41)
    v = v[np.abs(v) > 0.05]
    np.testing.assert_allclose(est.predict(np.column_stack([v, v])), model.friction_curve(1, v),  # type: ignore[attr-defined]
                               atol=1e-9)
    rc, out, err = _cli(capsys, "robot", "export", str(p), "--joint", "j2", "--out", str(tmp_path / "c"), "--json")
    assert rc == 0, err
    assert (tmp_path / "c" / "j2_friction.c").is_file() and "j2_friction_predict" in out
    rc, out, err = _cli(capsys, "robot", "export", str(p), "--joint", "j9", "--out", str(tmp_path / "c"))
    assert rc == 2 and "no joint 'j9'" in err and err.count("\n") == 1


def test_physical_variant(linear_arm: tuple[Path, object], tmp_path: Path) -> None:
    """[fit] physical = true: every link's pseudo-inertia is positive semi-definite, the torque
    prediction stays as good as the base-parameter fit, its base grouping reproduces the full
    regressor on an unseen run, and the window simulation runs on Pinocchio's aba."""
    from fsnn_toolbox.robot.idim import RunRegressors
    from fsnn_toolbox.robot.physical import is_consistent
    from fsnn_toolbox.robot.simulate import simulate_window

    d, free = linear_arm
    spec = load_robot_spec(_spec(tmp_path, [(str(d / "a.csv"), 0.0), (str(d / "b.csv"), 0.7)],
                                 extra="[friction]\nn_harmonics = 2\nridge = 1e-6\nstick_velocity = 0.0\n"
                                       "[fit]\nphysical = true"))
    model = fit_robot(spec)
    assert model.physical
    for k in ("fsnn", "linear"):
        assert is_consistent(model.fits[k].standard[:20])
    log = model.read_log(d / "c.csv")
    f = model.predict(log).figures()
    g = free.predict(log).figures()  # type: ignore[attr-defined]
    assert max(f["linear"]["rel_err_percent"]) < 1.5 * max(g["linear"]["rel_err_percent"]) + 0.5
    rr = RunRegressors.build(model.arm, log)
    full = rr.W @ model.fits["linear"].standard
    basepart = rr.W[:, :, list(model.base.index)] @ model.fits["linear"].theta[:model.n_base]
    np.testing.assert_allclose(basepart, full, atol=1e-6 * np.abs(full).max())
    sim = simulate_window(model, log, 300, 50, kind="linear", substeps=5)
    assert sim["method"] == "aba" and max(sim["rms_rad"]) < 1.5e-2
    assert not is_consistent(np.array([1.0, 0, 0, 0, 0.1, 0, 0.1, 0, 0, 0.5]))  # Izz > Ixx + Iyy


def test_simulation_window_tracks_a_known_arm(linear_arm: tuple[Path, object]) -> None:
    """Driven by the logged torque from the logged state, the identified 2R arm stays within a
    about 10 mrad over 0.5 s; with the rotor inertias scaled by 4 (a wrong model) it does not."""
    from fsnn_toolbox.robot.simulate import simulate_window

    d, model = linear_arm
    log = model.read_log(d / "c.csv")  # type: ignore[attr-defined]
    good = simulate_window(model, log, 300, 50, kind="linear", substeps=5)
    assert max(good["rms_rad"]) < 1.5e-2
    bad_model = load_robot_model(_saved(model, d))
    fit = bad_model.fits["linear"]
    for i, name in enumerate(bad_model.base.names):
        fit.theta[i] *= 4.0 if name.endswith("Iyy") else 1.0
    bad = simulate_window(bad_model, log, 300, 50, kind="linear", substeps=5)
    assert max(bad["rms_rad"]) > 3 * max(good["rms_rad"])


def _saved(model: object, d: Path) -> Path:
    p = d / "sim_model.json"
    model.save(p)  # type: ignore[attr-defined]
    return p


@pytest.mark.slow
def test_shaped_friction_holds_its_shape(tmp_path: Path) -> None:
    """Under "dissipative,monotone_from=0.2" every joint's whole velocity curve (FSNN and
    viscous term) is dissipative and non-decreasing beyond 0.2 rad/s on a fine grid, where the
    unconstrained fit of the same data (8 harmonics, breakaway friction) is not."""
    for i, s in enumerate((21, 22)):
        _write_run(tmp_path / f"h{i}.csv", s, kind="stribeck", n=1500)
    # a Dahl element among the candidates: the shape acts on the steady curve with it
    base = "[friction]\nn_harmonics = 8\nridge = 1e-10\nstick_velocity = 0.0\npresliding = [0, 1e-3]\nload = false\n"
    free = fit_robot(load_robot_spec(_spec(tmp_path, [("h0.csv", 0.0), ("h1.csv", 0.0)], extra=base)))
    shaped = fit_robot(load_robot_spec(_spec(tmp_path, [("h0.csv", 0.0), ("h1.csv", 0.0)],
                                             extra=base + 'shape = "dissipative,monotone_from=0.2,bias"')))

    def worst(model: object) -> float:
        out = 0.0
        for j in range(2):
            lo, hi = model.fits["fsnn"].friction[j].basis.domain[0]  # type: ignore[attr-defined]
            v = np.linspace(lo, hi, 4001)
            f = model.friction_curve(j, v)  # type: ignore[attr-defined]
            d = np.diff(f)[(v[:-1] >= 0.2) | (v[1:] <= -0.2)]
            out = max(out, float(-d.min()), float(-(np.sign(v) * f)[np.abs(v) > 1e-3].min()))
        return out

    assert worst(shaped) < 1e-6
    assert worst(free) > 1e-3


def test_robot_report_pass_and_fail(linear_arm: tuple[Path, object], tmp_path: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    """fsnn report on a robot recipe writes the HTML with per-joint checks: PASS on the known
    arm, FAIL (exit 3, files still written) when the error limit is below what is reached."""
    d, _ = linear_arm
    spec = _spec(tmp_path, [(str(d / "a.csv"), 0.0)], extra="[friction]\nn_harmonics = 2\nridge = 1e-6")
    text = f"""[report]
name = "two_robot"
[robot]
spec = "{spec}"
[[robot.validation]]
file = "{d / 'c.csv'}"
[robot.checks]
max_rel_err_percent = LIMIT
baseline_tolerance = 1.0
max_simulation_rms = 0.05
"""
    (tmp_path / "r.toml").write_text(text.replace("LIMIT", "10.0"))
    rc, out, err = _cli(capsys, "report", str(tmp_path / "r.toml"), "--out", str(tmp_path / "o"),
                        "--format", "html", "--json")
    assert rc == 0, err
    res = json.loads(out)
    assert res["verdict"] == "PASS" and {c["joint"] for c in res["checks"]} == {"j1", "j2"}
    html = (tmp_path / "o" / "two_robot.html").read_text()
    assert "Friction of each joint" in html and "Base parameters" in html and "verdict pass" in html.lower()
    # the drift window spans the recipe's 0.5 s (the default simulation_window): 51 samples at 100 Hz
    assert "RMS over 51 samples (0.5 s)" in html
    (tmp_path / "r.toml").write_text(text.replace("LIMIT", "0.01"))
    rc, out, err = _cli(capsys, "report", str(tmp_path / "r.toml"), "--out", str(tmp_path / "o"),
                        "--format", "html")
    assert rc == 3 and "torque error" in err


def test_cli_compare_simulate(linear_arm: tuple[Path, object], tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    d, model = linear_arm
    model.save(tmp_path / "m.json")  # type: ignore[attr-defined]
    rc, out, err = _cli(capsys, "robot", "compare", str(tmp_path / "m.json"), str(d / "c.csv"), "--simulate", "2",
                        "--window", "0.3", "--json")
    assert rc == 0, err
    sim = json.loads(out)["runs"][0]["simulation"]
    assert sim["method"] == "regressor" and len(sim["starts"]) == 2
    assert max(sim["linear"]["rms_rad"]) < 0.02


def test_cli_compare_plot(linear_arm: tuple[Path, object], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d, model = linear_arm
    model.save(tmp_path / "m.json")  # type: ignore[attr-defined]
    rc, out, err = _cli(capsys, "robot", "compare", str(tmp_path / "m.json"), str(d / "c.csv"), "--plot",
                        str(tmp_path / "f.svg"))
    assert rc == 0, err
    assert "<svg" in (tmp_path / "f.svg").read_text()[:2000] and "rel_err_percent FSNN" in out
    rc, out, err = _cli(capsys, "robot", "compare", str(tmp_path / "m.json"), str(d / "c.csv"), "--plot",
                        str(tmp_path / "f.gif"))
    assert rc == 2 and ".svg, .png or .pdf" in err and not (tmp_path / "f.gif").exists()


def test_a_joint_that_never_moves_in_the_fit(tmp_path: Path) -> None:
    """Fitting on a run where joint 2 stands still works (its friction stays unidentified,
    not an error) and still predicts joint 1."""
    _write_run(tmp_path / "m.csv", 31, n=1500)
    rows = [r.split(",") for r in (tmp_path / "m.csv").read_text().splitlines()]
    for r in rows:
        r[2], r[4] = "0.3", "0.0"  # q2 fixed, its logged velocity 0; its current as it was
    (tmp_path / "still.csv").write_text("\n".join(",".join(r) for r in rows) + "\n")
    model = fit_robot(load_robot_spec(_spec(tmp_path, [("still.csv", 0.0)],
                                            extra="[friction]\nn_harmonics = 2\nridge = 1e-6")))
    f = model.predict(model.read_log(tmp_path / "still.csv")).figures()
    assert np.isfinite(f["fsnn"]["rel_err_percent"]).all()


def test_identified_payload_centre(tmp_path: Path) -> None:
    """A payload whose centre is 12 cm off the flange: taken as a point mass at the flange it
    leaves a torque error on an unseen loaded run; identified ([fit] payload = "identify") its
    first moment comes out near the truth (1.2 kg x (0.12, 0, 0.05) m) and the error halves."""
    com = (0.12, 0.0, 0.05)
    _write_run(tmp_path / "u.csv", 41)
    _write_run(tmp_path / "l.csv", 42, payload=1.2, payload_com=com)
    _write_run(tmp_path / "v.csv", 43, payload=1.2, payload_com=com)
    runs = [("u.csv", 0.0), ("l.csv", 1.2)]
    base = "[friction]\nn_harmonics = 2\nridge = 1e-8\nstick_velocity = 0.0\n"
    known = fit_robot(load_robot_spec(_spec(tmp_path, runs, extra=base)))
    ident = fit_robot(load_robot_spec(_spec(tmp_path, runs, extra=base + '[fit]\npayload = "identify"')))
    mc = ident.fits["linear"].payload_moment(1.2)
    assert mc is not None
    # the arm is planar about y: the first moment along y is not seen; the payload's own
    # inertia about the flange (1.2 kg x |c|^2 = 0.02 kg m^2) is not modelled and biases the rest
    np.testing.assert_allclose(mc[[0, 2]], [1.2 * com[0], 1.2 * com[2]], rtol=0.25)
    ek = known.predict(known.read_log(tmp_path / "v.csv", payload_mass=1.2)).figures()
    ei = ident.predict(ident.read_log(tmp_path / "v.csv", payload_mass=1.2)).figures()
    assert max(ei["linear"]["rel_err_percent"]) < 0.5 * max(ek["linear"]["rel_err_percent"])
    p = tmp_path / "m.json"
    ident.save(p)
    back = load_robot_model(p)
    assert back.fits["fsnn"].payload_masses == (1.2,)


def test_cli_compare_payload_per_log(linear_arm: tuple[Path, object], tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    d, model = linear_arm
    model.save(tmp_path / "m.json")  # type: ignore[attr-defined]
    rc, out, err = _cli(capsys, "robot", "compare", str(tmp_path / "m.json"), str(d / "c.csv"), str(d / "b.csv"),
                        "--payload", "0,0.7", "--json")
    assert rc == 0, err
    runs = json.loads(out)["runs"]
    assert [r["payload_mass"] for r in runs] == [0.0, 0.7] and max(runs[1]["rel_err_percent"]) < 4.5
    rc, out, err = _cli(capsys, "robot", "compare", str(tmp_path / "m.json"), str(d / "c.csv"), "--payload", "1,2")
    assert rc == 2 and "2 masses for 1 logs" in err


def _refused(capsys: pytest.CaptureFixture[str], match: str, *argv: str) -> None:
    rc, out, err = _cli(capsys, *argv)
    assert rc == 2, err
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert match in err, err


def test_robot_fit_never_overwrites_its_inputs(linear_arm: tuple[Path, object], tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """-o naming a run log or the URDF of the spec is refused before anything is fitted."""
    d, _ = linear_arm
    run = tmp_path / "a.csv"
    run.write_bytes((d / "a.csv").read_bytes())
    urdf = tmp_path / "two.urdf"
    urdf.write_bytes(URDF.read_bytes())
    spec = _spec(tmp_path, [("a.csv", 0.0)], urdf=str(urdf), extra="[friction]\nn_harmonics = 2\nridge = 1e-6")
    before = run.read_bytes(), urdf.read_bytes()
    _refused(capsys, "is the input run.0.file", "robot", "fit", str(spec), "-o", str(run))
    _refused(capsys, "is the input robot.urdf", "robot", "fit", str(spec), "-o", str(urdf))
    _refused(capsys, "is the input SPEC.toml", "robot", "fit", str(spec), "-o", str(spec))
    assert (run.read_bytes(), urdf.read_bytes()) == before


def test_robot_compare_and_export_never_overwrite_their_inputs(linear_arm: tuple[Path, object], tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    d, model = linear_arm
    m = tmp_path / "m.json"
    model.save(m)  # type: ignore[attr-defined]
    log = tmp_path / "c.csv"
    log.write_bytes((d / "c.csv").read_bytes())
    before = m.read_bytes(), log.read_bytes()
    _refused(capsys, "is the input MODEL.json", "robot", "compare", str(m), str(log), "-o", str(m))
    _refused(capsys, "is the input LOG", "robot", "compare", str(m), str(log), "-o", str(log))
    _refused(capsys, "is the input LOG", "robot", "compare", str(m), str(log), "--plot", str(tmp_path / "c.csv"))
    # export: --out "" and an output that is the model file itself
    _refused(capsys, "--out: an empty folder name", "robot", "export", str(m), "--joint", "j1", "--out", "")
    same = tmp_path / "j1_friction.c"
    same.write_bytes(m.read_bytes())
    _refused(capsys, "is the input MODEL.json", "robot", "export", str(same), "--joint", "j1",
             "--out", str(tmp_path))
    assert (m.read_bytes(), log.read_bytes(), same.read_bytes()) == (*before, before[0])


def test_robot_report_never_overwrites_its_inputs(linear_arm: tuple[Path, object], tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """The robot report's outputs are checked before the fit: --out "" is refused (it wrote
    into the current folder), and NAME.html equal to a validation log is refused."""
    d, _ = linear_arm
    out = tmp_path / "o"
    out.mkdir()
    val = out / "two_robot.html"
    val.write_bytes((d / "c.csv").read_bytes())
    spec = _spec(tmp_path, [(str(d / "a.csv"), 0.0)], extra="[friction]\nn_harmonics = 2\nridge = 1e-6")
    (tmp_path / "r.toml").write_text(f'[report]\nname = "two_robot"\n[robot]\nspec = "{spec}"\n'
                                     f'[[robot.validation]]\nfile = "{val}"\n')
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    _refused(capsys, "--out: an empty folder name", "report", str(tmp_path / "r.toml"), "--out", "",
             "--format", "html")
    assert list(cwd.iterdir()) == []
    before = val.read_bytes()
    _refused(capsys, "is the input robot.validation.0.file", "report", str(tmp_path / "r.toml"), "--out", str(out),
             "--format", "html")
    assert val.read_bytes() == before


def test_friction_model_key_is_refused(linear_arm: tuple[Path, object], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """[friction] model chose nothing (both models are always fitted): a spec with it is refused."""
    d, _ = linear_arm
    spec = _spec(tmp_path, [(str(d / "a.csv"), 0.0)], extra='[friction]\nmodel = "fsnn"\nn_harmonics = 2')
    _bad(capsys, spec, tmp_path, "friction.model")


def test_compare_window_needs_simulate(linear_arm: tuple[Path, object], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    d, model = linear_arm
    model.save(tmp_path / "m.json")  # type: ignore[attr-defined]
    _refused(capsys, "--window", "robot", "compare", str(tmp_path / "m.json"), str(d / "c.csv"), "--window", "0.3")


def test_simulated_windows_span_the_window(linear_arm: tuple[Path, object]) -> None:
    """A window of S seconds holds round(S fs) + 1 samples: it spans S, the duration reported."""
    from fsnn_toolbox.robot.simulate import simulate_windows

    d, model = linear_arm
    log = model.read_log(d / "c.csv")  # type: ignore[attr-defined]
    sim = simulate_windows(model, log, 2, 0.3)
    n = int(round(0.3 * log.fs)) + 1
    assert sim["starts"] == [0, log.n_samples - n]
    assert sim["window_s"] == pytest.approx((n - 1) / log.fs) and sim["window_s"] == pytest.approx(0.3, abs=0.5 / log.fs)


def test_study_report_guards_replay_and_validation_logs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A study recipe's [verdict].replay and [fit].validation_logs are inputs the report may not overwrite."""
    reports = Path(__file__).parent.parent / "reports"
    text = (reports / "brake_wheel.toml").read_text(encoding="utf-8")
    text = text.replace('"../datasets/', f'"{reports.parent / "datasets"}/').replace('"scenarios/', f'"{reports}/scenarios/')
    out = tmp_path / "o"
    out.mkdir()
    victim = out / "brake_wheel.html"
    victim.write_bytes((reports / "scenarios" / "brake_wheel_replay_fsnn.toml").read_bytes())
    before = victim.read_bytes()
    rec = tmp_path / "r.toml"
    for key, recipe in (("[verdict].replay", text.replace(f'replay = "{reports}/scenarios/brake_wheel_replay_fsnn.toml"',
                                                         f'replay = "{victim}"', 1)),
                        ("[fit].validation_logs", text.replace("[fit]\n", f'[fit]\nvalidation_logs = ["{victim}"]\n', 1))):
        rec.write_text(recipe, encoding="utf-8")
        rc, out_, err = _cli(capsys, "report", str(rec), "--out", str(out), "--format", "html")
        last = err.splitlines()[-1]  # a cold numba cache adds a "compiling kernels" notice before it
        assert rc == 2 and out_ == "" and f"is the input {key}" in last and "Traceback" not in err, err
    assert victim.read_bytes() == before


def test_presliding_state_is_the_dahl_model() -> None:
    """The Dahl state against its closed form: from rest, a displacement d gives
    1 - exp(-d/x0) however it is split into steps; at rest it holds; a reversal by d from +1
    gives -1 + 2 exp(-d/x0); the simulation's one-step update is the same recursion."""
    from fsnn_toolbox.robot.friction import JointFriction, presliding_state

    x0 = 1e-3
    q = np.concatenate([np.linspace(0, 2e-3, 7), np.full(5, 2e-3), 2e-3 - np.linspace(0, 1e-3, 4)[1:]])
    s = presliding_state(q, x0)
    assert s[6] == pytest.approx(1 - math.exp(-2.0), rel=1e-12)
    np.testing.assert_array_equal(s[6:11], s[6])
    s_top = presliding_state(np.linspace(0, 0.05, 11), x0)[-1]
    assert s_top == pytest.approx(1.0, abs=1e-12)
    back = presliding_state(np.concatenate([np.linspace(0, 0.05, 11), [0.05 - 1e-3]]), x0)[-1]
    assert back == pytest.approx(-1 + 2 * math.exp(-1.0), rel=1e-9)
    fr = JointFriction("fsnn", 0.0, None, 0, True, (x0, 3 * x0))
    c = np.zeros(2)
    for dq in np.diff(q):
        c = fr.advance(c, float(dq))
    np.testing.assert_allclose(c, [s[-1], presliding_state(q, 3 * x0)[-1]], rtol=1e-12)
    np.testing.assert_allclose(fr.initial_state(q), c, rtol=1e-12)


def _write_paused_run(path: Path, seed: int, *, memory: bool, n: int = 2500, load: float = 0.0) -> None:
    """A log whose joints stop and hold for a while between motions (a 2-link arm); friction
    b v + c plus either a Dahl state F_d s(q) (x0 = 2 mrad: the joint holds its last friction at
    rest) or a memoryless Coulomb step F_d sgn(v) beyond 0.01 rad/s (no friction at rest)."""
    rng = np.random.default_rng(seed)
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    dt, sub = 0.01, 20
    tf = dt / sub * np.arange(n * sub)
    per = rng.uniform(3.0, 4.0, 2)
    # progress rate: 0 for a third of each period (the hold), a smooth bump otherwise
    ph = ((tf[:, None] / per[None, :]) % 1.0)
    rate = np.where(ph < 2 / 3, np.sin(1.5 * np.pi * ph) ** 2, 0.0)
    u = np.cumsum(rate, axis=0) * dt / sub
    amp, w = rng.uniform(0.5, 0.9, 2), rng.uniform(1.5, 2.5, 2)
    qf = amp * np.sin(w * u)
    vf = np.gradient(qf, dt / sub, axis=0)
    af = np.gradient(vf, dt / sub, axis=0)
    q, v, a = qf[::sub], vf[::sub], af[::sub]
    tau = np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(n)]) + a * np.array(ARMATURE)
    from fsnn_toolbox.robot.friction import presliding_state

    rigid = tau.copy()
    for j, (b, fc, c) in enumerate(LINEAR):
        vs = np.where(np.abs(v[:, j]) < 0.01, 0.0, v[:, j])
        step = presliding_state(q[:, j], 2e-3) if memory else np.sign(vs)
        tau[:, j] += b * v[:, j] + c + (fc + load * np.abs(rigid[:, j])) * step
    cur = tau / np.array(GAINS) + rng.normal(0, 0.01, tau.shape)
    t = dt * np.arange(n)
    rows = np.column_stack([t + 100.0, q, v, cur])
    path.write_text("\n".join(",".join(f"{x:.7f}" for x in r) for r in rows) + "\n")


def _fit_paused(tmp_path: Path, seed: int, friction: str, **kw: object) -> tuple[object, object]:
    """Three paused runs (seeds ``seed``..``seed + 2``): fit on the first two with the
    ``[friction]`` lines given (3 harmonics, ridge 1e-6, stick band 0.01 rad/s beside them),
    return the model and the third run's log."""
    for i in range(3):
        _write_paused_run(tmp_path / f"p{i}.csv", seed + i, **kw)  # type: ignore[arg-type]
    spec = load_robot_spec(_spec(tmp_path, [("p0.csv", 0.0), ("p1.csv", 0.0)],
                                 extra=f"[friction]\nn_harmonics = [3]\nridge = [1e-6]\nstick_velocity = 0.01\n{friction}"))
    model = fit_robot(spec)
    return model, model.read_log(tmp_path / "p2.csv")


@pytest.mark.parametrize("memory", [True, False])
def test_presliding_chosen_by_cv_only_when_the_joint_holds_its_friction(tmp_path: Path, memory: bool) -> None:
    """A joint that keeps its last friction at rest: CV picks the pre-sliding state and the FSNN
    predicts an unseen run far better than the linear baseline (whose stick band gives no
    friction at rest).  Memoryless friction (none at rest): CV says no (x0 = 0)."""
    model, log = _fit_paused(tmp_path, 40, "presliding = [0, 2e-3]", memory=memory)
    fs = model.fits["fsnn"]  # type: ignore[attr-defined]
    f = model.predict(log).figures()  # type: ignore[attr-defined]
    assert not fs.load
    if memory:
        assert fs.presliding == (2e-3,)
        assert all(a < 0.5 * b for a, b in zip(f["fsnn"]["rel_err_percent"], f["linear"]["rel_err_percent"]))
    else:
        assert fs.presliding == ()


def test_load_dependent_friction_chosen_by_cv(tmp_path: Path) -> None:
    """Coulomb friction growing by 15 % of the transmitted rigid-body torque: CV picks the
    load-dependent term (on the data above, without it, it does not) and the FSNN predicts an
    unseen run more than 15 % better than the linear baseline on both joints."""
    model, log = _fit_paused(tmp_path, 50, "presliding = 0\nload = [false, true]", memory=False, load=0.15)
    assert model.fits["fsnn"].load  # type: ignore[attr-defined]
    f = model.predict(log).figures()  # type: ignore[attr-defined]
    assert all(a < 0.85 * b for a, b in zip(f["fsnn"]["rel_err_percent"], f["linear"]["rel_err_percent"]))


def test_simulation_carries_the_presliding_state(tmp_path: Path) -> None:
    """An arm whose joints hold their last friction at rest, fitted with the pre-sliding state
    and the load term: a window that starts while both joints hold tracks the log; the same
    model with its state restarted at 0 (what a memoryless simulation does) drifts further."""
    from fsnn_toolbox.robot.simulate import simulate_window

    model, log = _fit_paused(tmp_path, 60, "presliding = 2e-3\nload = true", memory=True)
    still = np.flatnonzero(np.all(np.abs(log.v) < 1e-3, axis=1))
    start = int(still[len(still) // 2])
    good = simulate_window(model, log, start, 80, kind="fsnn", substeps=5)
    assert max(good["rms_rad"]) < 1e-2
    import dataclasses

    fresh = dataclasses.replace(log, q=log.q[start:], v=log.v[start:], a=log.a[start:], t=log.t[start:],
                                tau=log.tau[start:], tau_filtered=log.tau_filtered[start:])
    reset = simulate_window(model, fresh, 0, 80, kind="fsnn", substeps=5)
    assert max(reset["rms_rad"]) > 2 * max(good["rms_rad"])
