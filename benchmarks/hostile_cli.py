"""Hostile inputs on every ``fsnn`` command: how many meet the bad-input contract.

Runs each case in process (``fsnn_toolbox.cli.main``) under a 60 s alarm and checks: exit
status 0, 2 or 3 (never 1, never an escaping exception); with 2, exactly one stderr line;
nothing hangs; an input is never modified; with 2, no new file appears in the work folder.
Prints one line per failure and the counts per command.  Nothing here touches a real
device node other than reading /dev/zero and /dev/urandom (capped) and writing /dev/full.

    PYTHONPATH=$PWD python benchmarks/hostile_cli.py            # every case
    PYTHONPATH=$PWD python benchmarks/hostile_cli.py --round3   # issue 25's cases only
    PYTHONPATH=$PWD python benchmarks/hostile_cli.py --new      # this round's new surfaces only
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import itertools
import json
import os
import signal
import sys
import tempfile
import threading
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LOG = "t,q,tau\n" + "\n".join(f"{i * 0.01:.2f},{(i % 7) * 0.1:.1f},{(i % 5) * 0.3:.1f}" for i in range(60)) + "\n"
SCENARIO = ((ROOT / "tests" / "test_hardening_badinput.py").read_text().split('GOOD_SCENARIO = """', 1)[1]
            .split('"""', 1)[0].replace("duration = 0.5", "duration = 0.2").replace("step = 1e-4", "step = 1e-3"))

BAD_NUMBERS = ["nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "1e-320", "x", "", "1" * 40, "0x10", "1e999"]


class Timeout(Exception):
    pass


def _alarm(signum, frame):  # noqa: ANN001
    raise Timeout


def files(d: Path) -> dict[str, str]:
    (d / "log.csv").write_text(LOG)
    (d / "s.toml").write_text(SCENARIO)
    (d / "empty.csv").write_text("")
    (d / "bin.csv").write_bytes(b"\x00\x01\x02t,q\n")
    (d / "latin1.csv").write_bytes("t,q,tau\n1,2,\xe9\n".encode("latin-1"))
    (d / "hdr_only.csv").write_text("t,q,tau\n")
    (d / "crlf_stray.csv").write_text("t,q,tau\n1,2\r,3\n")
    (d / "deep.json").write_text("[" * 50_000 + "]" * 50_000)
    (d / "deep.toml").write_text("x = " + "[" * 3000 + "]" * 3000)
    (d / "notoml.toml").write_text("[[[")
    (d / "nan.json").write_text('{"schema_version": NaN}')
    (d / "list.json").write_text("[1,2]")
    (d / "sub").mkdir(exist_ok=True)
    os.mkfifo(d / "fifo")
    from fsnn_toolbox.cli import main

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["fit", str(d / "log.csv"), "--target", "tau", "--input", "q", "--harmonics", "1",
                     "-o", str(d / "m.json")]) == 0
    return {"log": str(d / "log.csv"), "m": str(d / "m.json"), "s": str(d / "s.toml")}


def cases(d: Path) -> list[tuple[str, list[str]]]:
    f = {"d": str(d), **{k: str(d / v) for k, v in (("log", "log.csv"), ("m", "m.json"), ("s", "s.toml"))}}
    bad_inputs = [str(d / n) for n in ("missing.csv", "sub", "empty.csv", "bin.csv", "latin1.csv", "hdr_only.csv",
                                        "crlf_stray.csv", "fifo", "deep.json", "deep.toml", "notoml.toml",
                                        "nan.json", "list.json")] + ["/dev/zero", "/dev/urandom", "/proc/self/mem"]
    bad_outputs = [str(d / "sub"), str(d / "log.csv" / "x"), "/dev/full", str(d / "fifo"), f["log"], f["m"], f["s"],
                   str(d / ("x" * 300)), "/proc/x", ""]
    out: list[tuple[str, list[str]]] = []
    fit = ["--target", "tau", "--input", "q", "--harmonics", "1"]
    # inputs
    for p in bad_inputs:
        out += [("fit", ["fit", p, *fit, "-o", f"{d}/o.json"]),
                ("predict", ["predict", p, f["log"], "-o", f"{d}/o.csv"]),
                ("predict", ["predict", f["m"], p, "-o", f"{d}/o.csv"]),
                ("lr", ["lr", "--inputs", "1", "--harmonics", "2", "--data", p, "--input", "q"]),
                ("simulate", ["simulate", p, "--out", f"{d}/o"]),
                ("check-gains", ["check-gains", "--inertia", "0.003", "--kv", "2", "--lambda", "15", "--model", p,
                                 "--data", f["log"]]),
                ("report", ["report", p, "--out", f"{d}/o"]),
                ("sweep", ["sweep", p, "--out", f"{d}/o"]),
                ("export", ["export", p, "--out", f"{d}/o"]),
                ("export", ["export", "--scenario", p, "--out", f"{d}/o"])]
    # outputs
    for o in bad_outputs:
        out += [("fit", ["fit", f["log"], *fit, "-o", o]),
                ("predict", ["predict", f["m"], f["log"], "-o", o]),
                ("simulate", ["simulate", f["s"], "--out", o]),
                ("export", ["export", f["m"], "--out", o]),
                *([("paper", ["paper", "--out", o])] if o else []),
                ("sweep", ["sweep", str(ROOT / "reports/sweeps/quick_grid.toml"), "--out", o]),
                ("report", ["report", str(ROOT / "reports/brake_wheel.toml"), "--out", o, "--format", "html"])]
    # numbers
    for opt, v in itertools.product(["--harmonics", "--epochs", "--seed", "--decimate", "--edge", "--ridge",
                                     "--valid-fraction", "--learning-rate", "--learning-rate-fraction",
                                     "--exclude-below", "--cutoff"], BAD_NUMBERS):
        extra = ["--method", "delta"] if opt in ("--epochs", "--seed", "--learning-rate") else []
        extra += ["--time", "t", "--position", "q"] if opt in ("--cutoff", "--edge") else []
        out.append(("fit", ["fit", f["log"], "--target", "tau", "--input", "q", *extra, opt, v, "-o", f"{d}/o.json"]))
    for opt, v in itertools.product(["--inputs", "--harmonics", "--jump", "--fraction", "--sample-time"], BAD_NUMBERS):
        base = {"--inputs": "1", "--harmonics": "2"}
        argv = ["lr"] + [x for k, val in base.items() if k != opt for x in (k, val)] + [opt, v]
        if opt == "--sample-time":
            argv += ["--inertia", "0.003", "--kv", "2", "--lambda", "15"]
        out.append(("lr", argv))
    gains = {"--inertia": "0.003", "--kv": "2", "--lambda": "15", "--eps-bound": "1"}
    for opt, v in itertools.product([*gains, "--damping", "--e-max", "--sample-time", "--adaptation-gain",
                                     "--torque-limit", "--static-friction", "--disturbance-bound"], BAD_NUMBERS):
        argv = ["check-gains"] + [x for k, val in gains.items() if k != opt for x in (k, val)] + [opt, v,
                                                                                                  "--no-certificate"]
        if opt == "--sample-time":
            argv += ["--adaptation-gain", "1"]
        out.append(("check-gains", argv))
    for opt, v in itertools.product(["--adaptation-gain", "--sigma", "--w-max", "--learning-period"], BAD_NUMBERS[:8]):
        out.append(("export", ["export", f["m"], "--out", f"{d}/o", "--online-law", "sigma", opt, v]))
    for v in ["1", "-1", "x", "99999999999999999999999", "1e5"]:
        out.append(("sweep", ["sweep", str(ROOT / "reports/sweeps/quick_grid.toml"), "--out", f"{d}/o",
                              "--workers", v, "--connect-timeout", "0", "--scheduler", "tcp://127.0.0.1:1"]))
    # scenario values
    for key, v in itertools.product(["plant.inertia", "controller.kv", "time.step", "time.duration",
                                     "time.log_interval", "reference.amplitude", "friction.fc"],
                                    ["-1", "0", "1e308", "nan", "inf", '"x"', "true", "[]", "1e-300"]):
        table, k = key.split(".")
        text = SCENARIO.replace(f"\n{k} = ", f"\n{k} = {v}\n_old_{k} = ", 1) if f"\n{k} = " in SCENARIO else SCENARIO
        text = "\n".join(line for line in text.splitlines() if not line.startswith("_old_"))
        p = d / f"sc_{table}_{k}_{abs(hash(v))}.toml"
        p.write_text(text)
        out.append(("simulate", ["simulate", str(p)]))
    for name in ["../x", ".h", "a/b", "", "x" * 200, "a\\u0000b", "..", "ok\\n"]:
        p = d / f"name_{abs(hash(name))}.toml"
        p.write_text(SCENARIO.replace('name = "s"', f'name = "{name}"'))
        out.append(("simulate", ["simulate", str(p), "--out", f"{d}/o"]))
    return out


def _rehash(doc: dict) -> dict:
    from fsnn_toolbox.model.modelfile import _digest

    doc["content_sha256"] = _digest(doc)
    return doc


def _sc_log(d: Path, name: str, tables: str) -> str:
    """A scenario file whose tables are ``tables`` plus a short pd loop."""
    p = d / f"{name}.toml"
    p.write_text(f"[plant]\ninertia = 1.0\n{tables}\n[time]\nduration = 0.5\nstep = 0.001\n")
    return str(p)


def round3_files(d: Path) -> None:
    """Inputs of the issue-25 cases (logged signals, replay, hunting, outputs)."""
    import numpy as np

    k = np.arange(1200)
    rows = "\n".join(f"{float(a)!r},{float(b)!r},{float(c)!r}" for a, b, c in
                     zip(k * 1e-3, np.sin(k * 1e-3), (k // 100) % 2 * 5.0))
    (d / "sig.csv").write_text("t_s,qd_m,d_N\n" + rows + "\n")
    (d / "sig_ms.csv").write_text("t_ms,qd_m,d_N\n" + "\n".join(
        f"{float(a)!r},{float(b)!r},1.0" for a, b in zip(k * 1.0, np.sin(k * 1e-3))) + "\n")
    (d / "gap.csv").write_text("t_s,qd_m,d_N\n" + "\n".join(
        f"{float(a)!r},1.0,1.0" for a in np.r_[k[:100] * 1e-3, 1e7 + k[:100] * 1e-3]) + "\n")
    (d / "cut.csv").write_text("t_s,qd_m,d_N\n" + rows + "\n1.2,0.5\n")
    (d / "cut_mid.csv").write_text("t_s,qd_m,d_N\n0,0,0\n0.001,0.5\n" + rows + "\n")
    os.symlink(d / "loop_a.csv", d / "loop_b.csv")
    os.symlink(d / "loop_b.csv", d / "loop_a.csv")
    os.mkfifo(d / "sig_fifo")
    m = json.loads((d / "m.json").read_text())
    big = dict(m, weights=[1e308] * len(m["weights"]))
    (d / "m_big.json").write_text(json.dumps(_rehash(big)))
    spec_list = json.loads((d / "m.json").read_text())
    spec_list["data"]["spec"] = [1, 2]
    (d / "m_spec_list.json").write_text(json.dumps(_rehash(spec_list)))
    spec_str = json.loads((d / "m.json").read_text())
    spec_str["data"] = "x"
    (d / "m_data_str.json").write_text(json.dumps(_rehash(spec_str)))


def round3_cases(d: Path) -> list[tuple[str, list[str]]]:
    """The issue-25 hostile cases: logged signals, replay, hunting, outputs, options."""
    f = {k: str(d / v) for k, v in (("log", "log.csv"), ("m", "m.json"), ("sig", "sig.csv"))}
    ref = 'kind = "log"\nfile = "{f}"\ntime = "{t}"\ncolumn = "qd_m"'
    dist = 'kind = "log"\nfile = "{f}"\ntime = "{t}"\ncolumn = "d_N"'
    casc = '[controller]\nkind = "cascade"\nkp = 10.0\nkv = 5.0'
    pd = '[controller]\nkind = "pd"\nkv = 1.0\nlam = 1.0'
    out: list[tuple[str, list[str]]] = []
    for src, t in (("sig.csv", "t_s"), ("sig_ms.csv", "t_ms"), ("gap.csv", "t_s"), ("cut.csv", "t_s"),
                   ("cut_mid.csv", "t_s"), ("loop_a.csv", "t_s"), ("sig_fifo", "t_s"), ("missing.csv", "t_s"),
                   ("sub", "t_s")):
        fp = str(d / src)
        for kind, tables in (("ref", f"[reference]\n{ref.format(f=fp, t=t)}\n{casc}"),
                             ("dist", f"[disturbance]\n{dist.format(f=fp, t=t)}\n{pd}"),
                             ("dist_offset", f"[disturbance]\n{dist.format(f=fp, t=t)}\noffset = 3.0\ngain = 2.0\n{pd}"),
                             ("replay", f"[reference]\n{ref.format(f=f['sig'], t='t_s')}\n{casc}\n[replay]\n"
                                        f'file = "{fp}"\ntime = "{t}"\nforce = "d_N"')):
            name = f"r3_{kind}_{src.replace('.', '_')}"
            out.append(("simulate", ["simulate", _sc_log(d, name, tables), "--out", f"{d}/o"]))
    # replay options
    for extra in ('skip = 100.0', 'includes_disturbance = "yes"', 'includes_disturbance = true',
                  'skip = -1.0', 'position = "qd_m"\nincludes_disturbance = false'):
        tables = f"[reference]\n{ref.format(f=f['sig'], t='t_s')}\n{casc}\n[replay]\nforce = \"d_N\"\n{extra}"
        out.append(("simulate", ["simulate", _sc_log(d, f"r3_rp_{abs(hash(extra))}", tables)]))
    # signal keys that do nothing, offsets on every kind
    for tables in (f"[reference]\n{ref.format(f=f['sig'], t='t_s')}\nacceleration = \"d_N\"\n{casc}",
                   f"[disturbance]\n{dist.format(f=f['sig'], t='t_s')}\ncutoff = 10.0\n{pd}",
                   f"[reference]\nkind = \"none\"\noffset = 0.5\n{casc}",
                   f"[reference]\nkind = \"ramp\"\nrate = 0.1\ngain = 2.0\noffset = 1.0\n{casc}",
                   f"[reference]\nkind = \"sine\"\namplitude = 1.0\nfrequency = 1.0\n{casc}\nkd = 1.0",
                   "[reference]\nkind = \"step\"\nvalue = 1.0\n[controller]\nkind = \"pid\"\nkp = 1.0\nkd = 1.0\n"
                   "ki = 1.0\nkv = 3.0"):
        out.append(("simulate", ["simulate", _sc_log(d, f"r3_sig_{abs(hash(tables))}", tables)]))
    # outputs onto the files a scenario reads
    (d / "o_in").mkdir(exist_ok=True)
    (d / "o_in" / "r3_clash.csv").write_text((d / "sig.csv").read_text())
    clash = str(d / "o_in" / "r3_clash.csv")
    out.append(("simulate", ["simulate", _sc_log(d, "r3_clash", f"[reference]\n{ref.format(f=clash, t='t_s')}\n{casc}"),
                             "--out", str(d / "o_in")]))
    out.append(("simulate", ["simulate", _sc_log(d, "r3_lw", f"[reference]\n{ref.format(f=f['sig'], t='t_s')}\n{casc}"),
                             "--log-weights"]))
    out.append(("simulate", ["simulate", _sc_log(d, "r3_lw2", f"[reference]\n{ref.format(f=f['sig'], t='t_s')}\n{casc}"),
                             "--log-weights", "--out", f"{d}/o"]))
    out.append(("simulate", ["simulate", _sc_log(d, "r3_oe", pd), "--out", ""]))
    # models: huge weights, a spec that is not a table, a data block that is a string
    for mf in ("m_big.json", "m_spec_list.json", "m_data_str.json"):
        out += [("predict", ["predict", str(d / mf), f["log"], "-o", f"{d}/o.csv"]),
                ("predict", ["predict", str(d / mf), f["log"], "--json"]),
                ("compare", ["compare", str(d / mf), f["log"], "--mode", "prediction"])]
    out += [("predict", ["predict", f["m"], f["log"], "-o", ""]),
            ("predict", ["predict", f["m"], str(d / "loop_a.csv"), "-o", f"{d}/o.csv"]),
            ("fit", ["fit", str(d / "loop_a.csv"), "--target", "tau", "--input", "q", "-o", f"{d}/o.json"]),
            ("fit", ["fit", f["log"], "--target", "tau", "--input", "q", "--oe-window", "2", "-o", f"{d}/o.json"]),
            ("fit", ["fit", f["log"], "--target", "tau", "--input", "q", "--criterion", "simulation",
                     "--oe-window", "1e308", "-o", f"{d}/o.json"]),
            ("fit", ["fit", str(d / "cut.csv"), "--target", "d_N", "--input", "qd_m", "-o", f"{d}/o.json"]),
            ("fit", ["fit", str(d / "cut_mid.csv"), "--target", "d_N", "--input", "qd_m", "-o", f"{d}/o.json"]),
            ("fit", ["fit", str(d / "sig_ms.csv"), "--target", "d_N", "--input", "velocity", "--time", "t_ms",
                     "--position", "qd_m", "-o", f"{d}/o.json"]),
            ("fit", ["fit", f["log"], "--target", "tau", "--input", "q", "-o", str(d / ("y" * 251 + ".json"))]),
            ("compare", ["compare", f["m"], f["log"], "--substeps", "1000000000"]),
            ("compare", ["compare", f["m"], f["log"], "--substeps", "99999999999999999999999"]),
            ("compare", ["compare", f["m"], f["log"], "--mode", "prediction", "--drive", "tau"]),
            ("compare", ["compare", f["m"], f["log"], "-o", f"{d}/o.svg", "--plot", f"{d}/o.svg"]),
            ("compare", ["compare", f["m"], f["log"], "-o", ""]),
            ("hunting", ["hunting", "hunting_lugre_pid", "--model", str(d / "m_big.json"), "--predict-only"]),
            ("hunting", ["hunting", "hunting_lugre_pid", "--model", str(d / "missing.json"), "--predict-only"]),
            ("hunting", ["hunting", "hunting_lugre_pid", "--model", str(d / "sig_fifo"), "--predict-only"]),
            ("hunting", ["hunting", "hunting_lugre_pid", "--duration", "1e308", "--predict-only"])]
    return out


UR = ROOT / "datasets" / "ur10e"


def new_surface_files(d: Path) -> None:
    """Inputs of the adversarial pass over this round's surfaces: robot specs, resampling."""
    import shutil

    rows = (UR / "ur-20_02_12-40sec_12harm.csv").read_text().splitlines()[:800]
    (d / "ur_a.csv").write_text("\n".join(rows) + "\n")
    (d / "ur_b.csv").write_text("\n".join(rows[800 // 2:]) + "\n")
    gap = [r.split(",") for r in rows]
    for r in gap[400:]:
        r[0] = repr(float(r[0]) + 1e7)
    (d / "ur_gap.csv").write_text("\n".join(",".join(r) for r in gap) + "\n")
    (d / "ur_cut.csv").write_text("\n".join(rows) + "\n" + ",".join(rows[-1].split(",")[:20]) + "\n")
    (d / "ur_cutmid.csv").write_text("\n".join(rows[:5] + [",".join(rows[5].split(",")[:20])] + rows[6:]) + "\n")
    back = [r.split(",") for r in rows]
    back[300][0] = back[10][0]
    (d / "ur_back.csv").write_text("\n".join(",".join(r) for r in back) + "\n")
    nan = [r.split(",") for r in rows]
    nan[200][3] = "nan"
    (d / "ur_nan.csv").write_text("\n".join(",".join(r) for r in nan) + "\n")
    (d / "ur_text.csv").write_text("\n".join(rows[:3] + ["a,b,c"] + rows[4:]) + "\n")
    shutil.copy(UR / "ur10e.urdf", d / "ur10e.urdf")
    (d / "bad.urdf").write_text("<robot name='x'><link name='a'/></robot>")
    (d / "garbage.urdf").write_text("not xml at all <<<")
    # a robot model to compare with (fitted once on the short runs)
    from fsnn_toolbox.cli import main as _main

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        _main(["robot", "fit", _robot_spec(d, "rb_fit_once"), "-o", str(d / "rm.json"), "--quiet"])


def _robot_spec(d: Path, name: str, robot: str = "", log: str = "", friction: str = "", runs: str = "") -> str:
    text = (f'[robot]\nname = "r"\nurdf = "ur10e.urdf"\ndrive_gains = [10.0, 10.6956, 8.4566, 9.0029, 9.48, 10.1232]\n'
            f'flange = "tool0"\n{robot}\n'
            f'[log]\nformat = "csv"\nheader = false\ntime = 1\nposition = [2, 3, 4, 5, 6, 7]\n'
            f'velocity = [8, 9, 10, 11, 12, 13]\ncurrent = [14, 15, 16, 17, 18, 19]\nresample = true\n{log}\n'
            f'[friction]\nmodel = "fsnn"\nn_harmonics = [2]\njump = "sign"\n{friction}\n'
            + (runs or '[[run]]\nfile = "ur_a.csv"\n[[run]]\nfile = "ur_b.csv"\n'))
    p = d / f"{name}.toml"
    p.write_text(text)
    return str(p)


def _replace(text: str, key: str, value: str) -> str:
    import re

    return re.sub(rf"(?m)^{re.escape(key)} = .*$", f"{key} = {value}", text, count=1)


def new_surface_cases(d: Path) -> list[tuple[str, list[str]]]:
    """Robot specs (arm, drives, layout, friction, runs), resampling, shape constraints."""
    out: list[tuple[str, list[str]]] = []
    o = f"{d}/o.json"
    base = Path(_robot_spec(d, "rb_good")).read_text()
    edits = [("urdf", '"missing.urdf"'), ("urdf", '"sub"'), ("urdf", '"bad.urdf"'), ("urdf", '"garbage.urdf"'),
             ("urdf", '"fifo"'), ("urdf", "3"),
             ("drive_gains", "[1.0, 2.0]"), ("drive_gains", "[nan, 1, 1, 1, 1, 1]"),
             ("drive_gains", "[-1.0, 1, 1, 1, 1, 1]"), ("drive_gains", '["a", 1, 1, 1, 1, 1]'),
             ("drive_gains", "[1e308, 1e308, 1e308, 1e308, 1e308, 1e308]"), ("drive_gains", "[0, 0, 0, 0, 0, 0]"),
             ("flange", '"nope"'), ("name", '"../x"'),
             ("format", '"xlsx"'), ("header", "true"), ("header", '"no"'), ("time", "99"), ("time", "0"),
             ("time", "-1"), ("time", "1.5"), ("time", '"t"'), ("position", "[2, 3]"), ("position", "[]"),
             ("position", "[2, 3, 4, 5, 6, 99]"), ("current", "[2, 3, 4, 5, 6, 7]"),
             ("velocity", "[1, 1, 1, 1, 1, 1]"), ("resample", '"yes"'), ("resample", "0"), ("resample", "-1e-3"),
             ("resample", "1e-300"), ("resample", "nan"), ("resample", "1e308"), ("resample", "false"),
             ("model", '"lugre"'), ("n_harmonics", "[]"), ("n_harmonics", "[0]"), ("n_harmonics", "[100000]"),
             ("n_harmonics", "[1e9]"), ("n_harmonics", '"x"'), ("jump", '"x"'), ("jump", '"none"')]
    for key, value in edits:
        p = d / f"rb_{key}_{abs(hash(value))}.toml"
        p.write_text(_replace(base, key, value))
        out.append(("robot", ["robot", "fit", str(p), "-o", o]))
    for extra in ("ridge = [-1.0]", "ridge = [nan]", "stick_velocity = -1.0", "stick_velocity = 1e308",
                  "bogus = 1", "cutoff = 1e9", "edge = -3", "edge = 100000"):
        table = "[friction]" if extra.split(" ")[0] in ("ridge", "stick_velocity", "bogus") else "[log]"
        p = d / f"rb_x_{abs(hash(extra))}.toml"
        p.write_text(base.replace(f"{table}\n", f"{table}\n{extra}\n", 1))
        out.append(("robot", ["robot", "fit", str(p), "-o", o]))
    for runs in ("", '[[run]]\nfile = "missing.csv"\n', '[[run]]\nfile = "sub"\n', '[[run]]\nfile = "empty.csv"\n',
                 '[[run]]\nfile = "bin.csv"\n', '[[run]]\nfile = "fifo"\n', '[[run]]\nfile = "ur_gap.csv"\n',
                 '[[run]]\nfile = "ur_cut.csv"\n', '[[run]]\nfile = "ur_cutmid.csv"\n',
                 '[[run]]\nfile = "ur_back.csv"\n', '[[run]]\nfile = "ur_nan.csv"\n', '[[run]]\nfile = "ur_text.csv"\n',
                 '[[run]]\nfile = "ur_a.csv"\npayload_mass = -1.0\n', '[[run]]\nfile = "ur_a.csv"\npayload_mass = nan\n',
                 '[[run]]\nfile = "ur_a.csv"\npayload_com = [0, 0]\n', '[[run]]\nfile = "hdr_only.csv"\n',
                 '[[run]]\nfile = "loop_a.csv"\n'):
        name = f"rb_run_{abs(hash(runs))}"
        p = Path(_robot_spec(d, name))
        text = p.read_text()
        text = text[:text.index("[[run]]")] + runs if runs else text[:text.index("[[run]]")]
        p.write_text(text)
        out.append(("robot", ["robot", "fit", str(p), "-o", o]))
    good = str(d / "rb_good.toml")
    for bad_o in (good, str(d / "ur10e.urdf"), str(d / "ur_a.csv"), "", str(d / "sub"), "/dev/full"):
        out.append(("robot", ["robot", "fit", good, "-o", bad_o]))
    for extra in ("physical = true", "physical = 1", "physical = true\nridge = [1e-300]"):
        p = d / f"rb_phys_{abs(hash(extra))}.toml"
        p.write_text(base.replace("[friction]\n", f"[friction]\n{extra}\n", 1))
        out.append(("robot", ["robot", "fit", str(p), "-o", o]))
    # robot compare on a fitted robot model: payloads, windows, outputs
    rm = str(d / "rm.json")
    ua = str(d / "ur_a.csv")
    for extra in (["--simulate", "0"], ["--simulate", "-1"], ["--simulate", "x"], ["--simulate", "1000000000"],
                  ["--simulate", "2", "--window", "0"], ["--simulate", "2", "--window", "nan"],
                  ["--simulate", "2", "--window", "1e308"], ["--window", "0.2"], ["--payload", "-1"],
                  ["--payload", "nan"], ["--payload", "1e308"], ["-o", ""], ["-o", ua], ["-o", rm],
                  ["-o", f"{d}/o.csv", "--plot", f"{d}/o.csv"], ["--plot", f"{d}/o.txt"]):
        out.append(("robot", ["robot", "compare", rm, ua, *extra]))
    for log in (str(d / "ur_gap.csv"), str(d / "ur_cut.csv"), str(d / "ur_cutmid.csv"), str(d / "empty.csv"),
                str(d / "fifo"), str(d / "log.csv")):
        out.append(("robot", ["robot", "compare", rm, log]))
    out += [("robot", ["robot", "compare", str(d / "m.json"), str(d / "ur_a.csv")]),
            ("robot", ["robot", "compare", str(d / "missing.json"), str(d / "ur_a.csv")]),
            ("robot", ["robot", "export", str(d / "m.json"), "--out", f"{d}/o"])]
    # shape constraints, smoothness, selection on the single-axis fit
    log = str(d / "log.csv")
    fit = ["fit", log, "--target", "tau", "--input", "q", "--harmonics", "2", "-o", o]
    for extra in (["--shape", "nonsense"], ["--shape", ""], ["--shape", "physical,physical"],
                  ["--shape", "physical", "--input", "t"], ["--shape", "physical", "--method", "delta"],
                  ["--smoothness", "-1"], ["--smoothness", "nan"], ["--smoothness", "1e308"],
                  ["--select"], ["--select", "--valid-fraction", "0.99"], ["--validate", str(d / "empty.csv")],
                  ["--validate", log], ["--validate", str(d / "fifo")], ["--validate", o]):
        out.append(("fit", [*fit, *extra]))
    return out


def run_case(argv: list[str], d: Path, protect: dict[str, str]) -> str | None:
    from fsnn_toolbox.cli import main

    before = {p.name for p in d.iterdir()}
    # the files this command reads (an output onto any other file may replace it)
    protect = {k: v for k, v in protect.items()
               if any(a == v and (i == 0 or argv[i - 1] not in ("-o", "--out")) for i, a in enumerate(argv))}
    digests = {k: hashlib.sha256(Path(v).read_bytes()).hexdigest() for k, v in protect.items()}
    err, outb = io.StringIO(), io.StringIO()
    signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(60)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(outb):
            code = main(argv)
    except Timeout:
        return "HANG"
    except SystemExit as exc:
        code = exc.code
    except BaseException as exc:  # noqa: BLE001
        return f"TRACEBACK {type(exc).__name__}: {str(exc)[:150]}"
    finally:
        signal.alarm(0)
    lines = [x for x in err.getvalue().splitlines() if x.strip()]
    for k, v in protect.items():
        if hashlib.sha256(Path(v).read_bytes()).hexdigest() != digests[k]:
            return f"MODIFIED INPUT {k}"
    if os.path.isfile("/dev/full"):
        return "REPLACED /dev/full by a regular file"
    if code not in (0, 2, 3):
        return f"EXIT {code}: {lines[-1][:150] if lines else ''}"
    if code == 2:
        if len(lines) != 1:
            return f"LINES {len(lines)}: {' | '.join(lines)[:200]}"
        new = {p.name for p in d.iterdir()} - before
        if new:
            return f"WROTE {sorted(new)} on error: {lines[0][:120]}"
    if code == 0 and "--json" in argv:
        json.loads(outb.getvalue())
    return None


def main() -> None:
    import resource

    # a hostile case that escapes every limit must not take the shared machine down with it
    resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))
    os.environ.setdefault("FSNN_MEMORY_LIMIT", str(1 << 30))
    os.environ.setdefault("FSNN_STREAM_TIMEOUT", "1")
    os.environ.setdefault("FSNN_MAX_STREAM_BYTES", "2000000")
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        protect = files(d)
        round3_files(d)
        new_surface_files(d)
        protect["sig"] = str(d / "sig.csv")
        protect["ur_a"] = str(d / "ur_a.csv")
        protect["rb_good"] = str(d / "rb_good.toml")
        protect["urdf"] = str(d / "ur10e.urdf")
        if (d / "rm.json").exists():
            protect["rm"] = str(d / "rm.json")
        tried: Counter[str] = Counter()
        held: Counter[str] = Counter()
        only = {a for a in sys.argv[1:] if a in ("--round3", "--new")}
        todo: list[tuple[str, list[str]]] = [] if only else cases(d)
        if not only or "--round3" in only:
            todo += [(f"{c} (r3)", a) for c, a in round3_cases(d)]
        if not only or "--new" in only:
            todo += [(f"{c} (new)", a) for c, a in new_surface_cases(d)]
        for cmd, argv in todo:
            tried[cmd] += 1
            # a writer for the FIFO input cases so that a stream can also succeed
            if str(d / "fifo") in argv and argv[argv.index(str(d / "fifo")) - 1] not in ("-o", "--out"):
                threading.Thread(target=lambda: (d / "fifo").write_text(LOG), daemon=True).start()
            if "sig_fifo" in " ".join(argv) and "replay" not in " ".join(argv) and "_dist_" in " ".join(argv):
                # a writer for one of the FIFO log cases (the others meet silence)
                threading.Thread(target=lambda: (d / "sig_fifo").write_text((d / "sig.csv").read_text()),
                                 daemon=True).start()
            bad = run_case(argv, d, protect)
            for p in d.glob("o*"):
                if p.is_dir():
                    import shutil

                    shutil.rmtree(p)
                else:
                    p.unlink()
            if bad is None:
                held[cmd] += 1
            else:
                print(f"FAIL {cmd}: {' '.join(argv)[:200]}\n     {bad}")
        for cmd in sorted(tried):
            print(f"{cmd:<12} tried {tried[cmd]:>4}  held {held[cmd]:>4}")
        print(f"{'total':<12} tried {sum(tried.values()):>4}  held {sum(held.values()):>4}")


if __name__ == "__main__":
    sys.exit(main())
