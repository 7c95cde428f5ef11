"""The robot report: a recipe with a ``[robot]`` table -> one HTML (and PDF) report of an arm.

::

    [report]
    name = "ur10e"
    title = "UR10e: friction of every joint"

    [robot]
    spec = "../datasets/ur10e/ur10e.toml"       # the robot spec: URDF, layout, fit runs
    [[robot.validation]]
    file = "../datasets/ur10e/ur-20_02_10-20sec_7harm.csv"
    [[robot.validation]]
    file = "../datasets/ur10e/ur-20_01_31-load.csv"
    payload_mass = 2.805

    [robot.checks]
    max_rel_err_percent = 35.0    # each joint's FSNN torque error on each validation run
    baseline_tolerance = 0.05     # FSNN at most 5 % (relative) worse than the linear IDIM, per joint
    max_simulation_rms = 0.05     # rad: position RMS over a short simulated window, per joint

The verdict has per-joint checks, each of which can fail: the torque error on every
validation run, the FSNN against the linear-friction baseline, the friction curve dissipative
over the fitted velocities (``f(v) v >= 0`` outside the stick band), and the forward-dynamics
drift over a short window driven by the logged torque. FAIL exits 3.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from .._config import Dialect, Table, validate
from ..errors import ConfigError, SimulationError

__all__ = ["RobotRecipeFile", "RobotCheckRow", "RobotReport", "is_robot_recipe", "build_robot_report",
           "robot_report_files"]


class _Report(Table):
    name: Annotated[str | None, Field(description="a file stem")] = None
    title: Annotated[str | None, Field(description="a title")] = None


class _Validation(Table):
    file: Annotated[str, Field(description="a log (relative to the recipe)")]
    payload_mass: Annotated[float, Field(description="a mass >= 0, kg", ge=0)] = 0.0


class _Checks(Table):
    max_rel_err_percent: Annotated[float, Field(description="a percentage > 0", gt=0)] = 35.0
    baseline_tolerance: Annotated[float, Field(description="a fraction >= 0", ge=0)] = 0.05
    max_simulation_rms: Annotated[float, Field(description="an angle > 0, rad", gt=0)] = 0.05
    simulation_window: Annotated[float, Field(description="a duration > 0, s", gt=0)] = 0.5


class _Robot(Table):
    spec: Annotated[str, Field(description="a robot spec TOML (relative to the recipe)")]
    validation: Annotated[list[_Validation], Field(description="a non-empty array of tables", min_length=1)]
    checks: _Checks | None = None


class RobotRecipeFile(Table):
    """A robot recipe."""

    report: _Report | None = None
    robot: _Robot


@dataclass(frozen=True)
class RobotCheckRow:
    """One verdict row: ``value relation limit`` for one joint."""

    joint: str
    name: str
    value: float
    limit: float
    relation: str
    unit: str
    detail: str

    @property
    def passed(self) -> bool:
        """Whether the check holds (a NaN value fails)."""
        if not math.isfinite(self.value):
            return False
        return self.value <= self.limit if self.relation == "<=" else self.value >= self.limit

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {"joint": self.joint, "name": self.name, "value": self.value, "limit": self.limit,
                "relation": self.relation, "unit": self.unit, "passed": self.passed, "detail": self.detail}


@dataclass
class RobotReport:
    """What :func:`build_robot_report` wrote and decided."""

    name: str
    html: Path | None
    pdf: Path | None
    rows: list[RobotCheckRow] = field(default_factory=list)
    validation: list[dict[str, Any]] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """All checks passed."""
        return all(r.passed for r in self.rows)

    @property
    def verdict(self) -> str:
        """``PASS`` or ``FAIL``."""
        return "PASS" if self.passed else "FAIL"

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``html``, ``pdf``, ``verdict``, ``checks``, ``validation``)."""
        return {"html": None if self.html is None else str(self.html), "pdf": None if self.pdf is None else str(self.pdf),
                "verdict": self.verdict, "checks": [r.to_dict() for r in self.rows], "validation": self.validation}


def is_robot_recipe(doc: Any) -> bool:
    """Whether a parsed recipe is a robot recipe (it has a ``[robot]`` table)."""
    return isinstance(doc, dict) and "robot" in doc


def _checks(model: Any, preds: list[Any], logs_fit: list[Any], ck: _Checks) -> list[RobotCheckRow]:
    from ..robot.simulate import simulate_window

    rows: list[RobotCheckRow] = []
    names = model.joint_names
    for p in preds:
        f = p.figures()
        for j, jn in enumerate(names):
            fs, lin = f["fsnn"]["rel_err_percent"][j], f["linear"]["rel_err_percent"][j]
            rows.append(RobotCheckRow(jn, "torque error", fs, ck.max_rel_err_percent, "<=", "%",
                                      f"{p.log.label}: 100 ||tau_hat - tau|| / ||tau||, FSNN"))
            rows.append(RobotCheckRow(jn, "against the linear IDIM", fs / lin if lin > 0 else math.nan,
                                      1.0 + ck.baseline_tolerance, "<=", "ratio",
                                      f"{p.log.label}: FSNN error / linear-friction error ({lin:.2f} %)"))
    fit = model.fits["fsnn"]
    for j, jn in enumerate(names):
        v = np.concatenate([lg.v[:, j] for lg in logs_fit])
        fr = fit.friction[j]
        grid = np.linspace(v.min(), v.max(), 2001)
        grid = grid[np.abs(grid) >= max(fr.stick_velocity, 1e-9)]
        worst = float(np.min(model.friction_curve(j, grid) * np.sign(grid))) if grid.size else math.nan
        rows.append(RobotCheckRow(jn, "dissipative friction", worst, 0.0, ">=", "N m",
                                  "min over the fitted velocities of f(v) sign(v) outside the stick band"))
    p0 = preds[0]
    n = max(2, int(round(ck.simulation_window * p0.log.fs)))
    start = p0.log.n_samples // 3
    try:
        sim = simulate_window(model, p0.log, start, n, kind="fsnn", substeps=5)
        rms = sim["rms_rad"]
        why = ""
    except SimulationError as exc:  # a non-physical mass matrix is a failed check, not a crash
        rms, why = [math.nan] * len(names), f" ({exc})"
    for j, jn in enumerate(names):
        rows.append(RobotCheckRow(jn, "simulated position drift", float(rms[j]), ck.max_simulation_rms, "<=", "rad",
                                  f"{p0.log.label}: RMS over {n} samples from sample {start}, driven by the "
                                  f"logged torque{why}"))
    return rows



def _resolve(recipe: str | os.PathLike[str], doc: dict[str, Any]) -> tuple[Any, Path, list[tuple[Path, float]], str]:
    """The validated recipe, its spec file, validation runs ``(path, payload)`` and report name."""
    src = str(recipe)
    base = Path(recipe).parent
    rf = validate(RobotRecipeFile, doc, Dialect(src))
    spec_path = base / rf.robot.spec
    if not spec_path.is_file():
        raise ConfigError(f"{src}: robot.spec {rf.robot.spec!r}: no such file ({spec_path})")
    vals = []
    for i, v in enumerate(rf.robot.validation):
        p = base / v.file
        if not p.is_file():
            raise ConfigError(f"{src}: robot.validation.{i}.file {v.file!r}: no such file ({p})")
        vals.append((p, v.payload_mass))
    name = (rf.report.name if rf.report and rf.report.name else Path(recipe).stem)
    return rf, spec_path, vals, name


def robot_report_files(recipe: str | os.PathLike[str], doc: dict[str, Any], *,
                       out_dir: str | os.PathLike[str] | None) -> tuple[list[tuple[str, Path]], list[tuple[str, Path]]]:
    """The files a robot report reads and writes, before anything is fitted (for an output check).

    Parameters
    ----------
    recipe : path-like
        The recipe file.
    doc : dict
        The parsed recipe.
    out_dir : path-like, optional
        Output folder (default ``out/`` beside the recipe).

    Returns
    -------
    outputs : list of (label, Path)
        ``NAME.html`` and ``NAME.pdf`` in the output folder, labelled ``--out``.
    inputs : list of (label, Path)
        The recipe, the robot spec, its URDF and fit runs, and the validation runs.

    Raises
    ------
    ConfigError
        A bad recipe or spec, or a missing file (naming the key).
    """
    from ..robot import load_robot_spec
    from .render import default_out_dir

    _rf, spec_path, vals, name = _resolve(recipe, doc)
    spec = load_robot_spec(spec_path)
    out = Path(out_dir) if out_dir is not None else default_out_dir(recipe)
    outputs = [("--out", out / f"{name}.{ext}") for ext in ("html", "pdf")]
    inputs: list[tuple[str, Path]] = [("RECIPE.toml", Path(recipe)), ("robot.spec", spec_path),
                                      ("robot.urdf", spec.urdf)]
    inputs += [(f"run.{i}.file", r.path) for i, r in enumerate(spec.runs)]
    inputs += [(f"robot.validation.{i}.file", p) for i, (p, _m) in enumerate(vals)]
    return outputs, inputs

def build_robot_report(recipe: str | os.PathLike[str], doc: dict[str, Any], *, out_dir: str | os.PathLike[str] | None,
                       formats: list[str], progress: Any = None) -> RobotReport:
    """Fit the arm of a robot recipe, validate it, and write its report.

    Parameters
    ----------
    recipe : path-like
        The recipe file (relative paths resolve against its folder).
    doc : dict
        The parsed recipe.
    out_dir : path-like, optional
        Output folder (default ``out/`` beside the recipe).
    formats : list of str
        ``html`` and/or ``pdf``.
    progress : callable, optional
        Called with one line per stage.

    Returns
    -------
    RobotReport
    """
    from markupsafe import Markup

    from .._files import write_bytes_atomic, write_text_atomic
    from .._version import __version__
    from ..robot import fit_robot, load_robot_spec
    from .base import env, fmt, svg_from_figure
    from .render import default_out_dir, html_to_pdf
    from .robot import friction_figure, prediction_figure, pyplot

    src = str(recipe)
    rf, spec_path, vals, name = _resolve(recipe, doc)
    say = progress or (lambda _m: None)
    title = (rf.report.title if rf.report and rf.report.title else f"{name}: friction of every joint")
    ck = rf.robot.checks or _Checks.model_validate({})
    fmts = [f.strip().lower() for f in formats if f.strip()]
    if not set(fmts) <= {"html", "pdf"}:
        raise ConfigError(f"--format must name html and/or pdf, got {formats}")
    spec = load_robot_spec(spec_path)
    say("fit")
    model = fit_robot(spec)
    logs_fit = [model.read_log(r.path, payload_mass=r.payload_mass, payload_com=r.payload_com) for r in spec.runs]
    say("validation runs")
    preds = [model.predict(model.read_log(p, payload_mass=m)) for p, m in vals]
    say("checks")
    rows = _checks(model, preds, logs_fit, ck)
    say("figures")
    plt = pyplot()
    fig = friction_figure(model, logs_fit)
    friction_fig = {"id": "fig-friction", "svg": Markup(svg_from_figure(fig, "fig-friction", "friction curves")),
                    "caption": "Each joint's friction: FSNN and linear baseline against the fit runs' torque "
                               "less the identified rigid-body torque."}
    plt.close(fig)
    pred_figs = []
    for i, p in enumerate(preds):
        fig = prediction_figure(model, p)
        pred_figs.append({"id": f"fig-pred{i}", "svg": Markup(svg_from_figure(fig, f"fig-pred{i}", p.log.label)),
                          "caption": f"{p.log.label} (payload {p.log.payload_mass:g} kg), not used by the fit."})
        plt.close(fig)
    nj = len(model.joint_names)
    run_head = ["run", "role", "payload [kg]", *[f"{j} FSNN / linear [%]" for j in model.joint_names]]
    run_rows = []
    for r in model.fit_runs:
        run_rows.append([r["log"], "fit", fmt(r["payload_mass"]),
                         *[f"{a:.2f} / {b:.2f}" for a, b in zip(r["rel_err_percent"], r["baseline_rel_err_percent"])]])
    validation = []
    for p in preds:
        f = p.figures()
        run_rows.append([p.log.label, "validation", fmt(p.log.payload_mass),
                         *[f"{a:.2f} / {b:.2f}" for a, b in zip(f["fsnn"]["rel_err_percent"],
                                                               f["linear"]["rel_err_percent"])]])
        validation.append(p.to_dict())
    lin_w = model.friction_weights("linear")
    friction_rows = [[jn, str(model.fits["fsnn"].n_harmonics), fmt(lin_w[j][0]), fmt(lin_w[j][1]), fmt(lin_w[j][2])]
                     for j, jn in enumerate(model.joint_names)]
    base_rows = [[b["name"], fmt(b["value"]), fmt(b["std"]),
                  "" if b["rel_std_percent"] is None else f"{b['rel_std_percent']:.1f}", b["definition"]]
                 for b in model.base_table()]
    fs = model.fits["fsnn"]
    protocol = (f"Fit on {', '.join(r.label for r in spec.runs)}: {model.n_base} base parameters (pivoted QR on the "
                f"rigid-body regressor of {spec.urdf.name} with rotor inertias), each joint's friction in the same "
                f"weighted least squares; FSNN harmonics {fs.n_harmonics} and ridge {fs.ridge:g} chosen by "
                f"{spec.friction.folds}-fold blocked cross-validation on the fit runs only"
                + (f", shape '{spec.friction.shape}'" if spec.friction.shape else "")
                + ". The validation runs are scored once. Figures: 100 ||tau_hat - tau|| / ||tau|| per joint "
                "against the logged torque.")
    html = env().get_template("robot.html.j2").render(
        version=__version__, name=name, title=title, passed=all(r.passed for r in rows), rows=rows,
        lead=f"{nj} joints; FSNN friction per joint beside the linear viscous + Coulomb + offset IDIM baseline.",
        protocol=protocol, run_head=run_head, run_rows=run_rows, friction_fig=friction_fig,
        friction_note=f"Stick band: |v| < {spec.friction.stick_velocity:g} rad/s gives no friction term.",
        friction_rows=friction_rows, prediction_figs=pred_figs,
        base_note="Each base parameter is the standard parameter named plus the grouped ones it absorbs "
                  "(definition); standard deviations of the weighted least squares.",
        base_rows=base_rows, command=f"fsnn report {src}")
    out = Path(out_dir) if out_dir is not None else default_out_dir(recipe)
    out.mkdir(parents=True, exist_ok=True)
    html_path = pdf_path = None
    if "html" in fmts:
        html_path = out / f"{name}.html"
        write_text_atomic(html_path, html)
    if "pdf" in fmts:
        say("pdf")
        pdf_path = out / f"{name}.pdf"
        write_bytes_atomic(pdf_path, html_to_pdf(html))
    return RobotReport(name, html_path, pdf_path, rows, validation)
