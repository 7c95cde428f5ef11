"""Generate the synthetic brake-wheel log ``brake_wheel.csv`` (and its parameters).

A wheel (the paper's inertia) with a brake pad giving Stribeck + Coulomb + viscous
friction is driven by a sampled PD controller (1 kHz, zero-order hold) tracking a
three-tone multisine, so the velocity sweeps both signs and the wheel sticks at the
reversals.

The excitation is a *periodic odd* multisine: harmonics 1, 3 and 7 of ``2 pi / period_s``
(``period_s`` = 10 s), so the reference repeats every 10 s and its second half-period is the
first one's mirror image (``v(t + T/2) = -v(t)``: both directions are excited alike).  The
log (25 s) holds 2.5 periods; the estimation part a fit takes (the first 80 %, 20 s) holds
two whole periods, so it reaches every velocity the held-back part does (an FSNN is fitted
on a velocity domain, and clips outside it).  The earlier log's tones (0.8, 2.1, 4.7 rad/s,
incommensurate) reached 1.78 rad/s only after 20 s, outside the estimation part's domain.  The plant is integrated with the toolbox's exact stick-slip step.  The log
holds what a real drive would log, at 1 kHz for 25 s, through a stated sensor model:

* position from a quantised incremental encoder (``counts_per_rev`` counts per revolution,
  default 2^17 = 131072, a 17-bit servo encoder): ``q_log = round(q / dq) dq`` with
  ``dq = 2 pi / counts_per_rev`` (absolute angle, no other position noise);
* the torque measurement ``tau_Nm`` = the applied torque + white Gaussian noise of
  ``torque_noise_std_Nm`` (default 0.005 N m); the controller acts on the true signals,
  the noise is the sensor's only;
* a noisy velocity measurement ``omega_rad_s`` (true velocity + white noise);
* the true friction ``friction_true_Nm`` (what a synthetic log can offer and a real one
  cannot: the verdict's low-speed check uses it).

Fixed seeds (``seed`` for the velocity noise, ``sensor.seed`` for the torque noise):
rerunning gives the same file, bit for bit.  ``--ideal`` writes the noise-free variant
(true position rounded to 1e-8 rad, true torque), for tests that need exact signals.

Run: ``python datasets/make_brake_wheel.py [OUT_DIR] [--ideal] [--counts-per-rev N]
[--torque-noise STD] [--sensor-seed S] [--inertia J] [--fc FC] [--fs FS] [--vs VS] [--fv FV]
[--seed S] [--name NAME]`` (default: this folder, the shipped sensor and plant).
:func:`make` takes the same choices, and any of the plant's parameters (``overrides``),
for the tests' second log.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from fsnn_toolbox._files import write_text_atomic
from fsnn_toolbox.sim import (
    Controller,
    Plant,
    Scenario,
    Signal,
    Stribeck,
    TimeBase,
    WeightLaw,
    simulate,
)

SEED = 20240613
#: the reference's period, s, and its (odd) harmonics
PERIOD_S = 10.0
HARMONICS = (1, 3, 7)
PARAMS = {
    "description": "Synthetic brake wheel: J q'' + B q' + F(q') = tau, Stribeck friction "
                   "with stick-slip, sampled PD tracking a multisine (fsnn_toolbox sim stage)",
    "inertia_kg_m2": 0.003164,
    "damping_N_m_s_per_rad": 0.002,
    "friction": {"model": "stribeck", "fc": 0.8, "fs": 1.2, "vs": 0.05, "fv": 0.05, "delta": 2.0},
    "normal_force": 1.0,
    "reference": {"kind": "multisine", "amplitudes": [0.6, 0.3, 0.15],
                  "frequencies": [2.0 * math.pi * k / PERIOD_S for k in HARMONICS],
                  "phases": [0.0, 1.0, 2.0], "offset": 0.0},
    "excitation": {"period_s": PERIOD_S, "harmonics": list(HARMONICS),
                   "design": "periodic odd multisine (frequencies = harmonics * 2 pi / period_s, "
                             "rad/s): the estimation part (first 80 %) holds two whole periods, "
                             "so it spans every velocity the held-back part reaches"},
    "controller": {"kind": "pd", "kv": 1.5, "lam": 20.0, "sample_period_s": 0.001,
                   "hold": "zero-order"},
    "integration": {"step_s": 1e-4, "scheme": "exact stick-slip step between samples"},
    "duration_s": 25.0,
    "sample_rate_Hz": 1000.0,
    "velocity_noise_std_rad_s": 0.002,
    "seed": SEED,
    "sensor": {
        "encoder_counts_per_rev": 2 ** 17,
        "position": "q_rad = round(q / dq) * dq, dq = 2 pi / encoder_counts_per_rev (quantised "
                    "encoder, no other noise)",
        "torque_noise_std_Nm": 0.005,
        "torque": "tau_Nm = applied torque + N(0, torque_noise_std_Nm^2), white; the "
                  "controller acts on the true signals",
        "seed": 20261222,
    },
    "columns": {
        "t_s": "time, s",
        "q_rad": "position as the encoder reads it (quantised), rad",
        "omega_rad_s": "measured velocity = true velocity + N(0, noise_std^2), rad/s",
        "tau_Nm": "measured torque: applied torque (held over the following 1 ms) + sensor "
                  "noise, N m",
        "friction_true_Nm": "friction torque acting at the sample instant, N m",
    },
    "rounding": {"t_s": 3, "q_rad": 8, "omega_rad_s": 6, "tau_Nm": 7, "friction_true_Nm": 7},
}


def params(*, ideal: bool = False, counts_per_rev: int | None = None,
           torque_noise: float | None = None, sensor_seed: int | None = None,
           overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The parameters of one log: :data:`PARAMS` with the given sensor and plant changes.

    Parameters
    ----------
    ideal : bool
        The noise-free variant: no ``sensor`` (true position rounded to 1e-8 rad, true torque).
    counts_per_rev, torque_noise, sensor_seed
        Replace the sensor's encoder counts per revolution, torque noise std (N m) and seed.
    overrides : dict, optional
        Top-level keys replaced (``inertia_kg_m2``, ``friction``, ``duration_s``, ``seed``...).

    Returns
    -------
    dict
    """
    p = copy.deepcopy(PARAMS)
    for k, v in (overrides or {}).items():
        p[k] = copy.deepcopy(v)
    sens = p["sensor"]
    if counts_per_rev is not None:
        if int(counts_per_rev) != counts_per_rev or counts_per_rev < 1:
            raise ValueError(f"counts_per_rev must be an int >= 1, got {counts_per_rev!r}")
        sens["encoder_counts_per_rev"] = int(counts_per_rev)
    if torque_noise is not None:
        if not (math.isfinite(torque_noise) and torque_noise >= 0):
            raise ValueError(f"torque_noise must be a finite number >= 0, got {torque_noise!r}")
        sens["torque_noise_std_Nm"] = float(torque_noise)
    if sensor_seed is not None:
        sens["seed"] = int(sensor_seed)
    if ideal:
        p.pop("sensor")
        p["columns"]["q_rad"] = "position (true), rad"
        p["columns"]["tau_Nm"] = "applied torque (held over the following 1 ms), N m"
        p["description"] += "; noise-free variant (true position and torque)"
    return p


def make(out_dir: Path, p: dict[str, Any] | None = None, *, name: str = "brake_wheel") -> Path:
    """Simulate and write ``NAME.csv`` and ``NAME_params.json`` into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        Destination folder (created).
    p : dict, optional
        The parameters (:func:`params`; default the shipped log's).
    name : str
        File stem.

    Returns
    -------
    Path
        The CSV written.
    """
    p = params() if p is None else p
    fr = {k: v for k, v in p["friction"].items() if k != "model"}
    c = p["controller"]
    # start on the reference (no initial kick)
    q0, v0, _ = (float(x[0]) for x in Signal.from_dict(p["reference"]).evaluate(0.0))
    sc = Scenario(
        plant=Plant(p["inertia_kg_m2"], p["damping_N_m_s_per_rad"], Stribeck(**fr),
                    normal_force=p["normal_force"]),
        reference=Signal.from_dict(p["reference"]),
        controller=Controller(c["kind"], kv=c["kv"], lam=c["lam"]),
        law=WeightLaw(),
        time=TimeBase(p["duration_s"], p["integration"]["step_s"], mode="sampled",
                      sample_period=c["sample_period_s"], log_interval=c["sample_period_s"]),
        initial={"q": q0, "q_dot": v0, "z": 0.0},
        name="brake_wheel",
    )
    res = simulate(sc)
    rng = np.random.default_rng(p["seed"])
    omega = res["q_dot"] + rng.normal(0.0, p["velocity_noise_std_rad_s"], res.t.size)
    rnd = p["rounding"]
    q_log, tau_log = res["q"], res["tau"]
    sens = p.get("sensor")
    if sens is not None:
        dq = 2.0 * math.pi / sens["encoder_counts_per_rev"]
        q_log = np.round(res["q"] / dq) * dq
        tau_log = res["tau"] + np.random.default_rng(sens["seed"]).normal(
            0.0, sens["torque_noise_std_Nm"], res.t.size)
    cols = {
        "t_s": np.round(res.t, rnd["t_s"]),
        "q_rad": np.round(q_log, 12 if sens is not None else rnd["q_rad"]),
        "omega_rad_s": np.round(omega, rnd["omega_rad_s"]),
        "tau_Nm": np.round(tau_log, rnd["tau_Nm"]),
        "friction_true_Nm": np.round(res["friction"], rnd["friction_true_Nm"]),
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    csv = out_dir / f"{name}.csv"
    try:
        from fsnn_toolbox.data import write_log
    except ImportError:  # pragma: no cover - the data stage is absent
        write_log = None
    if write_log is not None:
        write_log(cols, csv)
    else:  # pragma: no cover
        lines = [",".join(cols)]
        lines += [",".join(repr(float(cols[k][i])) for k in cols) for i in range(res.t.size)]
        write_text_atomic(csv, "\n".join(lines) + "\n")
    stats = {
        "fraction_of_samples_stuck": float(np.mean(res["q_dot"] == 0.0)),
        "velocity_range_rad_s": [float(res["q_dot"].min()), float(res["q_dot"].max())],
        "rms_tracking_error_rad": float(np.sqrt(np.mean(res["e"] ** 2))),
    }
    write_text_atomic(out_dir / f"{name}_params.json",
                      json.dumps({**p, "stats": stats}, indent=2) + "\n")
    return csv


def main(argv: list[str] | None = None) -> int:
    """The command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description="Write the synthetic brake-wheel log.")
    ap.add_argument("out_dir", nargs="?", default=str(Path(__file__).resolve().parent))
    ap.add_argument("--ideal", action="store_true", help="the noise-free variant")
    ap.add_argument("--counts-per-rev", type=int, default=None)
    ap.add_argument("--torque-noise", type=float, default=None, help="N m (std)")
    ap.add_argument("--sensor-seed", type=int, default=None)
    ap.add_argument("--name", default="brake_wheel")
    ap.add_argument("--inertia", type=float, default=None, help="kg m^2")
    for k, what in (("fc", "Coulomb level"), ("fs", "static (breakaway) level"),
                    ("vs", "Stribeck velocity, rad/s"), ("fv", "viscous coefficient")):
        ap.add_argument(f"--{k}", type=float, default=None, help=f"friction {what}")
    ap.add_argument("--seed", type=int, default=None, help="seed of the velocity noise")
    a = ap.parse_args(argv)
    over: dict[str, Any] = {}
    if a.inertia is not None:
        over["inertia_kg_m2"] = a.inertia
    fr = {k: getattr(a, k) for k in ("fc", "fs", "vs", "fv") if getattr(a, k) is not None}
    if fr:
        over["friction"] = {**PARAMS["friction"], **fr}
    if a.seed is not None:
        over["seed"] = a.seed
    path = make(Path(a.out_dir), params(ideal=a.ideal, counts_per_rev=a.counts_per_rev,
                                        torque_noise=a.torque_noise, sensor_seed=a.sensor_seed,
                                        overrides=over),
                name=a.name)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
