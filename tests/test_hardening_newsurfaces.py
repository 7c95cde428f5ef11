"""Issue 25 part 6, the adversarial pass over this round's surfaces: robot specs, resampling,
fit --validate."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fsnn_toolbox.data.resample import check_grid_size, resample_uniform
from fsnn_toolbox.errors import ResourceLimitError
from tests._support import require_module

ROOT = Path(__file__).resolve().parents[1]
UR = ROOT / "datasets" / "ur10e"


def _fsnn(*args: str, cwd=None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", *args], capture_output=True, text=True,
                          timeout=600, env=env, cwd=cwd)


def test_resampling_a_log_with_a_huge_gap_is_refused_before_allocating():
    t = np.r_[np.arange(100) * 1e-3, 1e7 + np.arange(100) * 1e-3]
    with pytest.raises(ResourceLimitError, match="largest gap is .* after row 100"):
        resample_uniform(t, np.ones((200, 3)))
    with pytest.raises(ResourceLimitError, match="at a step of 1e-300 s"):
        resample_uniform(np.arange(10.0), np.ones(10), 1e-300)
    assert check_grid_size(np.arange(10) * 1e-3, 1e-3, "x") == 10


def _spec(tmp_path: Path, gains: str = "[10.0, 10.6956, 8.4566, 9.0029, 9.48, 10.1232]",
          urdf: str = "ur10e.urdf") -> Path:
    rows = (UR / "ur-20_02_12-40sec_12harm.csv").read_text().splitlines()[:600]
    (tmp_path / "a.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "ur10e.urdf").write_text((UR / "ur10e.urdf").read_text())
    p = tmp_path / "r.toml"
    p.write_text(f'[robot]\nname = "r"\nurdf = "{urdf}"\ndrive_gains = {gains}\nflange = "tool0"\n'
                 '[log]\nformat = "csv"\nheader = false\ntime = 1\nposition = [2, 3, 4, 5, 6, 7]\n'
                 'velocity = [8, 9, 10, 11, 12, 13]\ncurrent = [14, 15, 16, 17, 18, 19]\n'
                 '[friction]\nn_harmonics = [2]\n[[run]]\nfile = "a.csv"\n')
    return p


def test_robot_fit_with_overflowing_drive_gains_is_bad_input(tmp_path):
    require_module("pinocchio", "robot")
    spec = _spec(tmp_path, gains="[1e308, 1e308, 1e308, 1e308, 1e308, 1e308]")
    r = _fsnn("robot", "fit", str(spec), "-o", str(tmp_path / "m.json"))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "a.csv: line" in lines[0] and "is not finite" in lines[0]
    assert not (tmp_path / "m.json").exists()


def test_a_urdf_that_does_not_parse_is_one_line(tmp_path):
    require_module("pinocchio", "robot")
    spec = _spec(tmp_path, urdf="g.urdf")
    (tmp_path / "g.urdf").write_text("not xml <<<")
    r = _fsnn("robot", "fit", str(spec), "-o", str(tmp_path / "m.json"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "g.urdf: the URDF does not parse" in lines[0], r.stderr


def test_fit_validate_on_a_bad_log_writes_no_model(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("t,q,tau\n" + "\n".join(f"{i * 0.01:.2f},{np.sin(i * 0.1):.4f},{np.cos(i * 0.1):.4f}"
                                           for i in range(200)) + "\n")
    (tmp_path / "empty.csv").write_text("")
    r = _fsnn("fit", str(log), "--target", "tau", "--input", "q", "--harmonics", "2", "-o",
              str(tmp_path / "m.json"), "--validate", str(tmp_path / "empty.csv"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "m.json").exists()


@pytest.fixture(scope="module")
def robot_model(tmp_path_factory):
    require_module("pinocchio", "robot")
    d = tmp_path_factory.mktemp("robot")
    spec = _spec(d)
    r = _fsnn("robot", "fit", str(spec), "-o", str(d / "m.json"), "--quiet")
    assert r.returncode == 0, r.stderr
    return d


@pytest.mark.slow
@pytest.mark.parametrize("extra, needle", [
    (["--simulate", "1000000000"], "more than the"),
    (["--simulate", "2", "--window", "1e308"], "is longer than"),
])
def test_robot_compare_windows_are_bounded_by_the_log(robot_model, extra, needle):
    d = robot_model
    r = _fsnn("robot", "compare", str(d / "m.json"), str(d / "a.csv"), *extra)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
