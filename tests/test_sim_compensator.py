"""The FSNN compensator block in a user's own python-control loop against ``fsnn simulate``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fsnn_toolbox.errors import ParameterError
from fsnn_toolbox.sim import load_scenario
from fsnn_toolbox.sim.compensator import compensator_nlsys, fsnn_compensator
from fsnn_toolbox.sim.pcontrol import plant_nlsys
from tests._support import fsnn

ct = pytest.importorskip("control")

ROOT = Path(__file__).resolve().parents[1]

SCENARIO = """
name = "comp"
[plant]
inertia = 0.003164
damping = 0.001
[friction]
model = "{friction}"
fc = 3.0
{friction_extra}
[reference]
kind = "sine"
amplitude = 0.5
frequency = 1.0
[controller]
kind = "pd_fsnn"
kv = 2.0
lam = 15.0
inputs = ["q_d", "q_d_dot"]
n_harmonics = 2
[law]
learning_rate_fraction = 0.25
learning_period = 0.01
{law_extra}
[time]
duration = {duration}
step = 1e-4
mode = "{mode}"
{time_extra}
log_interval = 1e-4
"""


def user_loop(J_hat: float, B_hat: float, kv: float, lam: float, comp, dt: float | None, plant):
    """A python-control user's loop: their reference, their PD with inverse dynamics, the
    toolbox's compensator block, a summing junction and the plant."""
    kw = {} if dt is None else {"dt": dt}

    def ref(t, x, u, p):
        return np.array([0.5 * np.sin(t), 0.5 * np.cos(t), -0.5 * np.sin(t)])

    reference = ct.nlsys(None, ref, inputs=0, outputs=["q_d", "q_d_dot", "q_d_ddot"], name="ref", **kw)

    def pd(t, x, u, p):
        q, qd, q_d, q_d_dot, q_d_ddot = u
        e, ed = q_d - q, q_d_dot - qd
        r = ed + lam * e
        return np.array([J_hat * (q_d_ddot + lam * ed) + B_hat * (q_d_dot + lam * e) + kv * r, r])

    pdc = ct.nlsys(None, pd, inputs=["q", "q_dot", "q_d", "q_d_dot", "q_d_ddot"],
                   outputs=["tau_pd", "r"], name="pd", **kw)
    total = ct.summing_junction(["tau_pd", "tau_fsnn"], "tau", name="sum", **kw)
    zero = ct.nlsys(None, lambda t, x, u, p: np.array([0.0]), inputs=0, outputs=["d"], name="dist", **kw)
    return ct.interconnect([reference, pdc, comp, total, plant, zero], inputs=0,
                           outlist=["plant.q", "fsnn.tau_fsnn", "sum.tau"], outputs=["q", "tau_fsnn", "tau"])


def _cli_simulate(tmp_path: Path, text: str) -> pd.DataFrame:
    path = tmp_path / "comp.toml"
    path.write_text(text, encoding="utf-8")
    proc = fsnn("simulate", path, "--out", tmp_path / "out", cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return pd.read_csv(tmp_path / "out" / "comp.csv")


@pytest.mark.slow
def test_sampled_compensator_in_a_user_loop_equals_fsnn_simulate(tmp_path):
    text = SCENARIO.format(friction="coulomb", friction_extra="", law_extra="", duration=0.5,
                           mode="sampled", time_extra="sample_period = 1e-4")
    cli = _cli_simulate(tmp_path, text)
    path = tmp_path / "comp.toml"
    sc = load_scenario(path)
    dt = 1e-4
    comp = compensator_nlsys(sc, dt=dt)
    assert comp.input_labels == ["q_d", "q_d_dot", "r"] and comp.output_labels == ["tau_fsnn"]
    assert comp.nstates == 17 and comp.state_labels[0] == "W[0]"
    sys_ = user_loop(0.003164, 0.001, 2.0, 15.0, comp, dt, plant_nlsys(sc, dt=dt))
    t = cli["t"].to_numpy()
    resp = ct.input_output_response(sys_, t, 0.0, np.zeros(sys_.nstates))
    for k, name in enumerate(("q", "tau_fsnn", "tau")):
        ref = cli[name].to_numpy()
        assert np.max(np.abs(resp.outputs[k] - ref)) <= 1e-9 * (1 + np.max(np.abs(ref))), name
    w = resp.states[:17, -1]  # the compensator comes before the plant in the interconnect
    assert np.linalg.norm(w) == pytest.approx(cli["w_norm"].iloc[-1], rel=1e-9)
    assert np.linalg.norm(w) > 1.0  # it learned something
    # and the check can fail: another adaptation gain gives another run
    comp2 = fsnn_compensator(load_scenario(path).controller.build_basis(sc.reference.bounds()), 1.0, dt=dt)
    resp2 = ct.input_output_response(user_loop(0.003164, 0.001, 2.0, 15.0, comp2, dt, plant_nlsys(sc, dt=dt)),
                                     t, 0.0, np.zeros(sys_.nstates))
    assert np.max(np.abs(resp2.outputs[1] - cli["tau_fsnn"].to_numpy())) > 1e-3


@pytest.mark.slow
def test_continuous_compensator_with_the_error_inputs_matches_fsnn_simulate(tmp_path):
    text = SCENARIO.format(friction="tanh", friction_extra="vt = 0.1", law_extra="sigma = 0.05",
                           duration=3.0, mode="rk4", time_extra="")
    cli = _cli_simulate(tmp_path, text)
    sc = load_scenario(tmp_path / "comp.toml")
    comp = compensator_nlsys(sc, error_signal="e")
    assert comp.input_labels == ["q_d", "q_d_dot", "e", "e_dot"]

    # the user's PD hands e and e_dot to the compensator instead of r
    def pd(t, x, u, p):
        q, qd, q_d, q_d_dot, q_d_ddot = u
        e, ed = q_d - q, q_d_dot - qd
        return np.array([0.003164 * (q_d_ddot + 15 * ed) + 0.001 * (q_d_dot + 15 * e) + 2 * (ed + 15 * e), e, ed])

    ref = ct.nlsys(None, lambda t, x, u, p: np.array([0.5 * np.sin(t), 0.5 * np.cos(t), -0.5 * np.sin(t)]),
                   inputs=0, outputs=["q_d", "q_d_dot", "q_d_ddot"], name="ref")
    pdc = ct.nlsys(None, pd, inputs=["q", "q_dot", "q_d", "q_d_dot", "q_d_ddot"],
                   outputs=["tau_pd", "e", "e_dot"], name="pd")
    total = ct.summing_junction(["tau_pd", "tau_fsnn"], "tau", name="sum")
    zero = ct.nlsys(None, lambda t, x, u, p: np.array([0.0]), inputs=0, outputs=["d"], name="dist")
    sys_ = ct.interconnect([ref, pdc, comp, total, plant_nlsys(sc), zero], inputs=0,
                           outlist=["plant.q", "fsnn.tau_fsnn"], outputs=["q", "tau_fsnn"])
    t = cli["t"].to_numpy()[::10]
    resp = ct.input_output_response(sys_, t, 0.0, np.zeros(sys_.nstates), solve_ivp_method="LSODA",
                                    solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})
    q_ref = cli["q"].to_numpy()[::10]
    tf_ref = cli["tau_fsnn"].to_numpy()[::10]
    assert np.max(np.abs(resp.outputs[0] - q_ref)) < 1e-6
    assert np.max(np.abs(resp.outputs[1] - tf_ref)) < 1e-3
    assert np.max(np.abs(tf_ref)) > 0.5


def test_compensator_refuses_bad_arguments():
    sc = load_scenario("paper_n2")
    basis = sc.controller.build_basis(sc.reference.bounds())
    with pytest.raises(ParameterError, match="error_signal"):
        fsnn_compensator(basis, 1.0, error_signal="x")
    with pytest.raises(ParameterError, match="lam"):
        fsnn_compensator(basis, 1.0, error_signal="e")
    with pytest.raises(ParameterError, match="3 adaptation gains for 17"):
        fsnn_compensator(basis, [1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="clashes"):
        fsnn_compensator(basis, 1.0, inputs=["r", "q_d_dot"])
    with pytest.raises(ParameterError, match="pd_fsnn"):
        compensator_nlsys(load_scenario("paper_pd"))
