"""The shipped synthetic brake-wheel log is reproducible and physically consistent."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1] / "datasets"


def test_brake_wheel_log_regenerates_bit_for_bit(tmp_path):
    spec = importlib.util.spec_from_file_location("make_brake_wheel", ROOT / "make_brake_wheel.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.make(tmp_path)
    assert out.read_bytes() == (ROOT / "brake_wheel.csv").read_bytes()


def _module():  # noqa: ANN202
    spec = importlib.util.spec_from_file_location("make_brake_wheel", ROOT / "make_brake_wheel.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_brake_wheel_sensor_model_is_the_stated_one(tmp_path):
    """The shipped log reads a quantised encoder and a noisy torque; --ideal is noise-free."""
    mod = _module()
    p = json.loads((ROOT / "brake_wheel_params.json").read_text())
    sens = p["sensor"]
    assert sens["encoder_counts_per_rev"] >= 10_000
    d = pd.read_csv(ROOT / "brake_wheel.csv")
    dq = 2 * np.pi / sens["encoder_counts_per_rev"]
    counts = d.q_rad.to_numpy() / dq
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6      # every position a whole count
    ideal = pd.read_csv(mod.make(tmp_path, mod.params(ideal=True)))
    assert "sensor" not in json.loads((tmp_path / "brake_wheel_params.json").read_text())
    # same plant run: the ideal log's torque is the applied one, the shipped one adds the noise
    noise = d.tau_Nm.to_numpy() - ideal.tau_Nm.to_numpy()
    assert abs(np.std(noise) / sens["torque_noise_std_Nm"] - 1) < 0.03
    assert abs(np.corrcoef(noise[1:], noise[:-1])[0, 1]) < 0.03   # white
    err = d.q_rad.to_numpy() - ideal.q_rad.to_numpy()
    assert np.max(np.abs(err)) <= dq / 2 + 1e-8 and np.std(err) > dq / 10
    np.testing.assert_array_equal(d.friction_true_Nm, ideal.friction_true_Nm)
    with pytest.raises(ValueError, match="counts_per_rev"):
        mod.params(counts_per_rev=0)


def test_brake_wheel_log_content():
    d = pd.read_csv(ROOT / "brake_wheel.csv")
    assert list(d.columns) == ["t_s", "q_rad", "omega_rad_s", "tau_Nm", "friction_true_Nm"]
    p = json.loads((ROOT / "brake_wheel_params.json").read_text())
    assert np.allclose(np.diff(d.t_s), 1e-3)
    assert 20 <= d.t_s.iloc[-1] <= 30
    # the velocity sweeps both signs, and the wheel sticks at times
    assert d.omega_rad_s.min() < -1 and d.omega_rad_s.max() > 1
    assert 0.05 < p["stats"]["fraction_of_samples_stuck"] < 0.5
    # away from stick the friction follows the Stribeck curve of the parameters
    f = p["friction"]
    v = np.gradient(d.q_rad.to_numpy(), 1e-3)
    fast = np.abs(v) > 0.3
    curve = (f["fc"] + (f["fs"] - f["fc"]) * np.exp(-np.abs(v / f["vs"]) ** f["delta"])) * np.sign(v) + f["fv"] * v
    assert np.median(np.abs(curve[fast] - d.friction_true_Nm[fast])) < 0.01
