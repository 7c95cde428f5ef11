"""The named layout of the kernel's packed arrays (fsnn_toolbox.sim.layout) agrees with
what packs and reads them."""

from __future__ import annotations

import numpy as np

from fsnn_toolbox.sim import layout as L
from fsnn_toolbox.sim import load_scenario
from fsnn_toolbox.sim.controllers import CONTROLLER_KINDS
from fsnn_toolbox.sim.simulator import SIGNAL_NAMES, pack_scenario


def _check(prefix: str, names: tuple[str, ...]) -> None:
    """Every ``PREFIX_NAME`` constant is the index of ``name`` in ``names``, and every name has one."""
    consts = {k[len(prefix):].lower(): v for k, v in vars(L).items()
              if k.startswith(prefix) and isinstance(v, int) and not k.startswith("N_")}
    assert sorted(consts.values()) == list(range(len(names))), prefix
    for key, i in consts.items():
        assert names[i].lower() == key, (prefix, key, names[i])


def test_every_index_constant_names_its_entry() -> None:
    _check("PP_", L.PP_NAMES)
    _check("CP_", L.CP_NAMES)
    _check("LAW_", L.LAW_NAMES)
    _check("TB_", L.TB_NAMES)
    _check("TF_", L.TF_NAMES)
    _check("FX_", L.FX_NAMES)
    _check("ACC_", L.ACC_NAMES)
    _check("ST_", L.STATUS_NAMES)
    _check("MODE_", L.MODE_NAMES)
    _check("CK_", L.CK_NAMES)
    _check("CL_", L.CL_NAMES)
    consts = {k[4:].lower(): v for k, v in vars(L).items() if k.startswith("LOG_") and k != "LOG_INTEGRAL"}
    assert consts == {n: i for i, n in enumerate(L.SIGNAL_NAMES)}
    assert L.LOG_INTEGRAL == len(SIGNAL_NAMES)
    assert L.N_ACC == len(L.ACC_NAMES) and L.N_CL == len(L.CL_NAMES)


def test_check_helper_says_no() -> None:
    import pytest

    with pytest.raises(AssertionError):
        _check("PP_", ("J", "tau_max", "B", "v_blowup"))


def test_controller_kinds_and_signals_agree() -> None:
    assert {n: i for i, n in enumerate(L.CK_NAMES)} == CONTROLLER_KINDS
    assert tuple(SIGNAL_NAMES) == L.SIGNAL_NAMES


def test_packed_scenario_reads_by_name() -> None:
    sc = load_scenario("paper_n2")
    pk = pack_scenario(sc)
    pp = L.fields(pk.pp, L.PP_NAMES)
    assert pp["J"] == sc.plant.inertia and pp["B"] == sc.plant.damping
    cp = L.fields(pk.cp, L.CP_NAMES)
    assert cp["kv"] == sc.controller.kv and cp["lam"] == sc.controller.lam
    assert L.fields(pk.lawp, L.LAW_NAMES)["sigma"] == sc.law.sigma
    tb = L.fields(pk.tb, L.TB_NAMES)
    assert tb["n_steps"] == sc.time.n_steps and tb["log_every"] == sc.time.log_every
    assert L.MODE_NAMES[int(pk.tb[L.TB_MODE])] == sc.time.mode
    assert pk.tf[L.TF_H] == sc.time.step
    assert np.array_equal(pk.x0, [sc.initial[n] for n in L.X_NAMES])
