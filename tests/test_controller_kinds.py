"""Controller kinds are registered (:class:`~fsnn_toolbox.sim.controllers.ControllerKind`):
one velocity-feedback gain per kind that the simulator's a-priori figures and the kernel's
control law agree on, and the facts (adaptive, FSNN, integral, r-loop, exportable) asked
of the kind rather than of name lists."""

from __future__ import annotations

import numpy as np
import pytest

from fsnn_toolbox.errors import ResourceLimitError
from fsnn_toolbox.sim import _kernels as K
from fsnn_toolbox.sim import layout as L
from fsnn_toolbox.sim.controllers import (
    CONTROLLER_KIND_SPECS,
    CONTROLLER_KINDS,
    ControllerKind,
    register_controller,
)
from fsnn_toolbox.sim.scenario import load_scenario
from fsnn_toolbox.sim.simulator import check_run_size, pack_scenario, sampled_loop_factor

FSNN = {"inputs": ["q_d", "q_d_dot"], "n_harmonics": 1}
TABLES = {
    "open_loop": {"kind": "open_loop"},
    "pd": {"kind": "pd", "kv": 2.0, "lam": 15.0},
    "inverse_dynamics": {"kind": "inverse_dynamics", "kv": 2.0, "lam": 15.0, "inertia_estimate": 0.004},
    "pd_fsnn": {"kind": "pd_fsnn", "kv": 2.0, "lam": 15.0, **FSNN},
    "regressor": {"kind": "regressor", "kv": 2.0, "lam": 15.0, "theta0": [0.005, 0.0, 1.0]},
    "exact": {"kind": "exact", "kv": 2.0, "lam": 15.0},
    "spring": {"kind": "spring", "kp": 30.0, "kd": 1.5},
    "cascade": {"kind": "cascade", "kp": 5.0, "kv": 2.0, "gain": 3.0},
    "cascade_fsnn": {"kind": "cascade_fsnn", "kp": 5.0, "kv": 2.0, "gain": 3.0, **FSNN},
    "pid": {"kind": "pid", "kp": 30.0, "kd": 1.5, "ki": 2.0},
}


def _scenario(kind: str, **extra: object):
    return load_scenario("paper_n2").with_overrides({"controller": TABLES[kind], **extra})


def test_codes_are_the_kernels() -> None:
    assert tuple(sorted(CONTROLLER_KINDS, key=CONTROLLER_KINDS.__getitem__)) == L.CK_NAMES
    assert set(TABLES) == set(CONTROLLER_KIND_SPECS)
    with pytest.raises(TypeError, match="taken"):
        register_controller(ControllerKind("pd", 99, lambda c, J: 0.0, lambda c: 0.0))


@pytest.mark.parametrize("kind", sorted(TABLES))
def test_the_kernels_velocity_gain_is_the_kinds(kind: str) -> None:
    """``control_law``'s ``k`` at an instant (its Python twin) equals the kind's
    ``velocity_gain`` (the regressor's with ``theta_J`` at the a-priori value)."""
    sc = _scenario(kind)
    pk = pack_scenario(sc)
    J = sc.plant.inertia
    ctrl = sc.controller
    w = pk.w0.copy()
    if kind == "regressor":
        w[0] = max(ctrl.theta0[0], J)
    nw = max(w.size, 1)
    from fsnn_toolbox.model.kernels import basis_kernel_args

    bargs = basis_kernel_args(pk.basis)
    work = np.zeros(max(int(bargs[-1]), 1))
    out = np.zeros(L.N_CL)
    K.control_law.py_func(pk.ckind, pk.cp, pk.pp, pk.fkind, pk.fp, 0.01, 0.02, 0.0, 0.0,
                          np.array([0.02, 0.1, 0.0]), pk.xsel, np.zeros(max(pk.xsel.size, 1)),
                          *bargs[:-1], work, w, np.zeros(nw), out)
    expected = 0.0 if kind == "open_loop" else ctrl.velocity_gain(J)
    assert out[L.CL_K] == pytest.approx(expected, rel=1e-15, abs=0.0)
    # the sampled loop factor takes the same gain
    ss = _scenario(kind, **{"time.mode": "sampled", "time.sample_period": 1e-3})
    f = sampled_loop_factor(ss)
    assert f == pytest.approx((ctrl.velocity_gain(J) + sc.plant.damping) * 1e-3 / J, rel=1e-15)


def test_regressor_gain_is_one_formula() -> None:
    """Before: the sampled loop factor took J_hat (unused by the regressor), the sub-step
    count max(theta0_J, J), the kernel theta_J; now the a-priori figures take one."""
    sc = _scenario("regressor", **{"controller.inertia_estimate": 0.1, "time.mode": "sampled",
                                   "time.sample_period": 1e-3})
    J = sc.plant.inertia
    k = 2.0 + max(0.005, J) * 15.0
    assert sc.controller.velocity_gain(J) == k
    assert sampled_loop_factor(sc) == pytest.approx(k * 1e-3 / J, rel=1e-15)


def test_facts() -> None:
    adaptive = {n for n in TABLES if _scenario(n).controller.is_adaptive}
    assert adaptive == {"pd_fsnn", "cascade_fsnn", "regressor"}
    assert not _scenario("pd_fsnn", **{"controller.frozen": True}).controller.is_adaptive
    assert {n for n in TABLES if _scenario(n).controller.has_integral} == {"pid"}
    assert _scenario("cascade", **{"controller.ki": 1.0}).controller.has_integral


def test_the_neuron_steps_guard_counts_every_fsnn_controller(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FSNN_MAX_NEURON_STEPS", "1e3")
    for kind in ("pd_fsnn", "cascade_fsnn"):
        with pytest.raises(ResourceLimitError, match="neuron-steps"):
            check_run_size([_scenario(kind)])
    check_run_size([_scenario("cascade")])  # no FSNN: no neuron count


def test_the_loops_scratch_block_is_named_without_overlap() -> None:
    spans = sorted([(L.SCR_RS, 3), (L.SCR_DS, 3), (L.SCR_COUT, L.N_CL), (L.SCR_X, 3),
                    (L.SCR_CL, L.N_CL), (L.SCR_XI, 1)])
    for (a, n), (b, _) in zip(spans, spans[1:]):
        assert a + n <= b
    assert spans[-1][0] + spans[-1][1] <= L.N_SCR_FIXED
    assert K.scratch_size.py_func(4, 3, 2) == 4 + 3 + 2 + L.N_SCR_FIXED + 5 * 3 + L.SCR_TMP
