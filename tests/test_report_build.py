"""Build one quick report per module and check it: contents against the typed results,
self-containment, escaping, the CLI, atomic output, and rendering in headless Chromium and
through pdftoppm (skipped outside CI when those programs are missing; failed in CI)."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.cli import main
from fsnn_toolbox.errors import MissingExtraError
from fsnn_toolbox.report import build_report, load_recipe
from tests._support import require

XSS = "<script>alert(1)</script>"

QUICK = """
[report]
name = "quick"
title = "Quick report <i>&</i> \\"quotes\\""
description = "Short horizons for the tests."
seed = 3

[data]
scenario = "paper_exact"
duration = 6.0

[fit]
target = "friction"
inputs = ["q_d_dot"]
n_harmonics = 3
form = "tensor"
valid_fraction = 0.25
delta_epochs = 3
baselines = ["coulomb", "viscous"]

[checks]
inertia = 0.003164
kv = 2.0
lam = 15.0
e_max = 0.05

[closed_loop]
duration = 3.0
moments = [0.5, 1.5, 3.0]
window = 2.0

[[closed_loop.run]]
scenario = "paper_pd"
label = "PD alone"

[[closed_loop.run]]
scenario = "paper_n2"
label = "PD + FSNN, 17 neurons"

[[closed_loop.run]]
scenario = "paper_n2"
label = "Regressor"
overrides = { "name" = "reg", "controller.kind" = "regressor", "controller.inputs" = [] }

[[closed_loop.run]]
scenario = "paper_exact"
label = "Exact"
"""


def _xss_recipe(folder: Path) -> Path:
    """A CSV whose velocity column is named like a script tag, and a hostile title."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(600) * 0.01
    v = 0.8 * np.sin(2.0 * t)
    f = 1.5 * np.tanh(v / 0.05) + 0.3 * v
    rows = "\n".join(f"{a!r},{b!r},{c!r}" for a, b, c in zip(t.tolist(), v.tolist(), f.tolist()))
    (folder / "xss.csv").write_text(f't,"{XSS}",f\n{rows}\n', encoding="utf-8")
    recipe = folder / "xss.toml"
    recipe.write_text(f"""
[report]
name = "xss"
title = "{XSS} title"
description = "</style><img src=x onerror=alert(2)>"

[data]
path = "xss.csv"
time = "t"

[fit]
target = "f"
inputs = ["{XSS}"]
n_harmonics = 3
form = "tensor"
delta_epochs = 2
baselines = ["tanh"]

[checks]
inertia = 0.003164
kv = 2.0
lam = 15.0
certificate = false
""", encoding="utf-8")
    return recipe


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    folder = tmp_path_factory.mktemp("report")
    recipe = folder / "quick.toml"
    recipe.write_text(QUICK, encoding="utf-8")
    lines: list[str] = []
    out = build_report(recipe, out_dir=folder / "out", formats=("html", "pdf"),
                       progress=lines.append, command="fsnn report quick.toml")
    out.progress_lines = lines  # type: ignore[attr-defined]
    return out


@pytest.fixture(scope="module")
def xss(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    folder = tmp_path_factory.mktemp("xss")
    return build_report(_xss_recipe(folder), out_dir=folder / "out", formats=("html",))


@pytest.fixture(scope="module")
def html(quick) -> str:  # noqa: ANN001
    return quick.html.read_text(encoding="utf-8")


# ------------------------------------------------------------------------ contents
@pytest.mark.slow
def test_files_written_atomically(quick) -> None:  # noqa: ANN001
    assert quick.html.name == "quick.html" and quick.pdf.name == "quick.pdf"
    files = sorted(p.name for p in quick.html.parent.iterdir())
    assert files == ["quick.html", "quick.pdf"]  # no temporary leftovers
    assert quick.pdf.read_bytes().startswith(b"%PDF-")
    assert quick.html.stat().st_size < 3_000_000
    assert any(line.startswith("figures: closed loop") for line in quick.progress_lines)


def test_html_is_self_contained(html: str) -> None:
    low = html.lower()
    assert "<script" not in low
    assert "<link" not in low and "@import" not in low
    for attr in re.findall(r'(?:src|href)\s*=\s*"([^"]*)"', html):
        assert attr.startswith(("#", "data:")), attr
    for url in re.findall(r"url\(([^)]*)\)", html):
        assert url.strip("'\" ").startswith(("#", "data:")), url
    assert not re.search(r"(?:src|href)\s*=\s*['\"]?\s*(?:https?:)?//", low)


def test_every_section_and_figure(quick, html: str) -> None:  # noqa: ANN001
    for sec in ("verdict", "data", "fit", "learning-rate", "gains", "closed-loop", "comparison",
                "reproducibility"):
        assert f'id="{sec}"' in html
    ids = [f.id for f in quick.figures]
    assert len(ids) == len(set(ids))
    for fid in ids:
        assert html.count(f'<figure id="{fid}">') == 1
    expected = {"fig-data-signals", "fig-data-friction", "fig-fit-time", "fig-fit-residuals",
                "fig-fit-acf", "fig-fit-delta", "fig-fit-baselines", "fig-gains",
                "fig-cl-reference", "fig-cl-error", "fig-cl-weights",
                "fig-run2-torque", "fig-run2-friction", "fig-run2-moments",
                "fig-run3-torque", "fig-run3-friction", "fig-run4-torque", "fig-run4-friction"}
    assert expected <= set(ids)
    assert html.count('<svg class="plot"') == len(ids)
    # svg element ids are prefixed per figure, so no two figures share one
    svg_ids = re.findall(r'<(?!figure)[a-z]+ [^>]*\bid="([^"]+)"', html)
    assert len(svg_ids) == len(set(svg_ids))


def test_recipe_strings_escaped(html: str) -> None:
    assert "Quick report &lt;i&gt;&amp;&lt;/i&gt; &#34;quotes&#34;" in html
    assert "<i>&</i>" not in html


def test_verdict_table_is_the_typed_results(quick, html: str) -> None:  # noqa: ANN001
    st = quick.study
    design = [r for r in st.verdict_rows if r.section == "design"]
    assert [r.name for r in design] == [c.name for c in st.gains.checks]
    assert [r.passed for r in design] == [c.passed for c in st.gains.checks]
    assert st.passed == all(r.passed for r in st.verdict_rows)
    assert f"<strong>{st.verdict}</strong>" in html
    n_fail = sum(not r.passed for r in st.verdict_rows)
    assert html.count('<td class="res">FAIL</td>') == n_fail
    # the design check used eps_N = max |residual| of the fit
    res = st.fit.y - st.fit.y_hat
    assert st.eps.eps_bound == pytest.approx(float(np.max(np.abs(res))))
    assert st.gains.e_bound == pytest.approx(st.eps.eps_bound / (2.0 * 15.0))


def test_learning_rate_table(quick) -> None:  # noqa: ANN001
    rows = {r["name"]: r for r in quick.study.lr_rows}
    b = quick.study.fit.delta.model.lr_bounds_
    assert rows["eta_max_sample"]["value"] == pytest.approx(2.0 / b.sup_phi_norm_sq)
    assert rows["learning_rate"]["value"] == pytest.approx(0.25 * rows["eta_max_sample"]["value"])
    assert rows["eta_max_mean"]["value"] == pytest.approx(2.0 / b.lambda_max)
    assert [r["name"] for r in quick.study.lr_rows if r["used"]] == ["eta_max_sample", "learning_rate"]


def test_coulomb_baseline_recovers_the_plant(quick) -> None:  # noqa: ANN001
    bl = {b.name: b for b in quick.study.baselines}
    assert bl["coulomb"].params["fc"] == pytest.approx(10.0, rel=0.02)
    # the FSNN's data is the plant's friction: the Coulomb baseline is close to exact there
    assert bl["coulomb"].rmse_estimation < bl["viscous"].rmse_estimation


def test_moments_reproduce_the_logged_network_output(quick) -> None:  # noqa: ANN001
    rp = next(r for r in quick.study.runs if r.kind == "pd_fsnn")
    res = rp.result
    assert [m[0] for m in rp.moments] == pytest.approx([0.5, 1.5, 3.0])
    # the last moment is the end of the run, inside the window: W(t_end)^T phi(x(t_end))
    # re-evaluated from the logged weights equals the kernel's logged FSNN torque
    t_end, _v, out = rp.moments[-1]
    assert t_end == pytest.approx(res.t[-1])
    assert out[-1] == pytest.approx(res["tau_fsnn"][-1], rel=1e-6, abs=1e-9)
    k = int(np.argmin(np.abs(res.t - 1.5)))
    w = res.weights_history[k]
    assert float(np.linalg.norm(w)) == pytest.approx(res["w_norm"][k], rel=1e-9)


def test_comparison_metrics_against_the_simulator(quick) -> None:  # noqa: ANN001
    for rp in quick.study.runs:
        s = rp.result.summary
        assert rp.result.status == "ok"
        assert rp.metrics["rms_e_last"] == pytest.approx(s["rms_e_last"], rel=0.05)
        assert rp.metrics["max_e"] == pytest.approx(s["max_abs_e"], rel=1e-9)
        tau = rp.result["tau"]
        assert rp.metrics["rms_tau"] == pytest.approx(math.sqrt(float(np.mean(tau ** 2))))
    pd = next(r for r in quick.study.runs if r.kind == "inverse_dynamics" or r.label == "PD alone")
    exact = next(r for r in quick.study.runs if r.kind == "exact")
    assert exact.metrics["rms_e_last"] < pd.metrics["rms_e_last"]


def test_to_dict_is_json(quick) -> None:  # noqa: ANN001
    from fsnn_toolbox.cli._common import to_jsonable

    d = to_jsonable(quick.to_dict())
    json.dumps(d, allow_nan=False)
    assert set(d) >= {"html", "pdf", "verdict", "checks", "seconds"}
    assert d["verdict"] in ("PASS", "FAIL")


# ------------------------------------------------------------------------- escaping
def test_column_named_like_a_script_is_escaped(xss) -> None:  # noqa: ANN001
    text = xss.html.read_text(encoding="utf-8")
    assert "<script" not in text.lower()
    assert "onerror=alert(2)>" not in text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in text
    # in the tables and in the figures' axis labels (matplotlib writes SVG text escaped)
    assert text.count("&lt;script&gt;alert(1)&lt;/script&gt;") >= 3
    assert xss.pdf is None


# ------------------------------------------------------------------------------ CLI
def test_cli_json_and_missing_weasyprint(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    recipe = _xss_recipe(tmp_path / "r")
    out = tmp_path / "o"
    rc = main(["report", str(recipe), "--out", str(out), "--format", "html", "--json", "--quiet"])
    d = json.loads(capsys.readouterr().out)
    assert d["html"] == str(out / "xss.html") and d["pdf"] is None
    assert d["verdict"] in ("PASS", "FAIL") and isinstance(d["seconds"], float)
    assert rc == (0 if d["verdict"] == "PASS" else 3)
    assert all({"name", "value", "limit", "passed"} <= set(c) for c in d["checks"])

    from fsnn_toolbox.report import render

    def no_weasyprint():  # noqa: ANN202
        raise MissingExtraError(render.PDF_INSTALL_HINT)

    monkeypatch.setattr(render, "_weasyprint", no_weasyprint)
    (out / "xss.html").unlink()
    assert main(["report", str(recipe), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == ("fsnn report: error: PDF output needs WeasyPrint: "
                           "pip install 'fsnn_toolbox[pdf]'")
    assert (out / "xss.html").is_file() and not (out / "xss.pdf").exists()


def test_cli_bad_recipe_and_format(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[report]\nname = "x"\n[data]\npath = "x.csv"\n[fit]\ntarget = "f"\n'
                   'inputs = ["v"]\n[checks]\ninertia = 1.0\nkv = 1.0\nlam = 1.0\n', encoding="utf-8")
    assert main(["report", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[data].path 'x.csv': no such file" in err
    recipe = _xss_recipe(tmp_path / "r")
    assert main(["report", str(recipe), "--format", "docx", "--out", str(tmp_path / "o")]) == 2
    assert "--format must be a comma-separated subset of html, pdf" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_failed_build_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from fsnn_toolbox.report import render

    recipe = _xss_recipe(tmp_path / "r")
    out = tmp_path / "o"
    out.mkdir()
    (out / "xss.html").write_text("previous", encoding="utf-8")

    def broken(*a, **k):  # noqa: ANN002, ANN003, ANN202
        raise RuntimeError("template exploded")

    monkeypatch.setattr(render, "html_to_pdf", broken)
    with pytest.raises(RuntimeError, match="template exploded"):
        build_report(recipe, out_dir=out, formats=("html", "pdf"))
    assert sorted(p.name for p in out.iterdir()) == ["xss.html"]
    assert (out / "xss.html").read_text(encoding="utf-8") == "previous"


def test_default_out_dir_is_next_to_the_recipe(tmp_path: Path) -> None:
    from fsnn_toolbox.report import default_out_dir

    assert default_out_dir(tmp_path / "reports" / "a.toml") == (tmp_path / "reports" / "out").resolve()
    assert load_recipe(_xss_recipe(tmp_path / "r")).name == "xss"


# --------------------------------------------------------------- browser and PDF pages
def _program(*names: str) -> str:
    for n in names:
        p = shutil.which(n)
        if p:
            return p
    require(False, names[0], "apt-get install chromium poppler-utils")
    raise AssertionError("unreachable")


def _chromium(page: Path, tmp: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    exe = _program("chromium", "chromium-browser", "google-chrome")
    args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--disable-extensions", f"--user-data-dir={tmp / 'profile'}",
            # any network request would go to a closed port and fail
            "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>",
            "--enable-logging=stderr", "--v=0", *extra, page.resolve().as_uri()]
    return subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=tmp)


def _not_blank(png: Path, min_std: float = 5.0) -> float:
    from PIL import Image, ImageStat

    with Image.open(png) as im:
        std = ImageStat.Stat(im.convert("L")).stddev[0]
    assert std > min_std, f"{png.name} looks blank (pixel std {std:.2f})"
    return std


@pytest.mark.browser
def test_chromium_renders_every_figure(quick, tmp_path: Path) -> None:  # noqa: ANN001
    proc = _chromium(quick.html, tmp_path, "--dump-dom")
    assert proc.returncode == 0, proc.stderr[-2000:]
    dom = proc.stdout
    assert dom.count('<svg class="plot"') == len(quick.figures)
    for f in quick.figures:
        assert f'id="{f.id}"' in dom
    assert "<script" not in dom.lower()
    console = [ln for ln in proc.stderr.splitlines() if "CONSOLE" in ln]
    assert console == [], console
    assert "ERR_PROXY_CONNECTION_FAILED" not in proc.stderr


@pytest.mark.browser
@pytest.mark.slow
def test_chromium_screenshot_not_blank(quick, tmp_path: Path) -> None:  # noqa: ANN001
    shot = tmp_path / "shot.png"
    proc = _chromium(quick.html, tmp_path, f"--screenshot={shot}", "--window-size=1280,2200",
                     "--hide-scrollbars")
    assert proc.returncode == 0 and shot.is_file(), proc.stderr[-2000:]
    _not_blank(shot, min_std=20.0)
    from PIL import Image

    with Image.open(shot) as im:
        rgb = np.asarray(im.convert("RGB"), dtype=int)
    # the verdict box is coloured (green or red), so the page really rendered its CSS
    assert np.any(np.abs(rgb[..., 0] - rgb[..., 1]) > 60)


@pytest.mark.browser
def test_chromium_shows_escaped_column_name(xss, tmp_path: Path) -> None:  # noqa: ANN001
    proc = _chromium(xss.html, tmp_path, "--dump-dom")
    assert proc.returncode == 0
    assert "<script" not in proc.stdout.lower()
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in proc.stdout
    assert not [ln for ln in proc.stderr.splitlines() if "CONSOLE" in ln]


@pytest.mark.browser
def test_pdf_pages(quick, tmp_path: Path) -> None:  # noqa: ANN001
    pdftoppm = _program("pdftoppm")
    proc = subprocess.run([pdftoppm, "-r", "30", "-png", str(quick.pdf), str(tmp_path / "p")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    pages = sorted(tmp_path.glob("p-*.png"))
    # the verdict page plus one page break per numbered section at least
    assert len(pages) >= 6
    info = subprocess.run([shutil.which("pdfinfo") or "pdfinfo", str(quick.pdf)],
                          capture_output=True, text=True, timeout=60)
    if info.returncode == 0:
        n = int(re.search(r"Pages:\s+(\d+)", info.stdout).group(1))  # type: ignore[union-attr]
        assert n == len(pages)
    for p in pages[:-1]:
        _not_blank(p)
    _not_blank(pages[-1], min_std=1.0)  # the last page may hold only a section's tail


@pytest.mark.parametrize("strict", [[], ["--strict"]])
def test_cli_exits_3_on_a_failed_check(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                       strict: list[str]) -> None:
    recipe = _xss_recipe(tmp_path / "r")
    recipe.write_text(recipe.read_text(encoding="utf-8") + "e_max = 1e-9\n", encoding="utf-8")
    out = tmp_path / "o"
    assert main(["report", str(recipe), "--out", str(out), "--format", "html", "--quiet",
                 *strict]) == 3
    cap = capsys.readouterr()
    assert "verdict FAIL" in cap.out and f"HTML: {out / 'xss.html'}" in cap.out
    assert "FAIL tracking_spec" in cap.out
    err = cap.err.strip()
    assert err.count("\n") == 0 and err.startswith("fsnn report: check failed: ")
    assert "tracking_spec" in err
    assert (out / "xss.html").is_file()  # the report is written whatever the verdict
