"""The forward model of an identified axis (issue 13): closed-form stick-slip cases, the
plain-Python twin as oracle, and the failures it reports."""

from __future__ import annotations

import numpy as np
import pytest

from fsnn_toolbox.errors import ParameterError, SimulationError
from fsnn_toolbox.model.basis import FourierBasis
from fsnn_toolbox.sim.forward import ForwardModel, forward_roles

M, FC, V0, F = 2.0, 3.0, 5.0, 1.0  # kg, N, m/s, N (|F| < FC: it stops, then sticks)
T_STOP = V0 * M / (FC - F)  # 5 s
Q_STOP = V0**2 * M / (2 * (FC - F))  # 12.5 m


def _coulomb_exact():
    return ForwardModel(M, (FC, -FC), (0.0, 0.0), name="coulomb")


def _coulomb_fsnn(stribeck=False):
    """The same Coulomb friction as an FSNN: zero Fourier weights, a jump neuron of weight FC."""
    kind = "stribeck" if stribeck else "sign"
    b = FourierBasis((2,), ((-10.0, 10.0),), (0.3,), "product", ("velocity",), (0,), kind,
                     (1e-9,) if stribeck else ())
    w = np.zeros(b.n_neurons)
    w[-1] = FC
    return ForwardModel(M, (0.0, 0.0), (0.0, 0.0), b, w, ("velocity",), name="fsnn")


@pytest.mark.parametrize("make", [_coulomb_exact, _coulomb_fsnn])
def test_mass_with_coulomb_friction_stops_where_and_when_closed_form_says(make):
    t = np.arange(0.0, 8.0 + 1e-9, 0.01)
    r = make().simulate(t, np.full_like(t, F), 0.0, V0)
    moving = t < T_STOP - 1e-9
    # before the stop: q = V0 t - (FC - F) t^2 / (2 M)
    acc = (FC - F) / M
    np.testing.assert_allclose(r.position[moving], V0 * t[moving] - 0.5 * acc * t[moving] ** 2, atol=1e-9)
    assert np.all(r.velocity[moving] > 0)
    # after: stuck at the stop position, because |F| < FC
    np.testing.assert_allclose(r.position[~moving], Q_STOP, atol=1e-9)
    assert np.all(np.abs(r.velocity[~moving]) < 1e-12) and np.all(r.velocity[~moving][1:] == 0.0)


def test_stop_inside_a_sample_interval_is_located():
    t = np.array([0.0, 4.97, 5.0 + 0.013, 6.0])  # the stop at 5 s falls inside the 2nd interval
    for fm in (_coulomb_exact(), _coulomb_fsnn()):
        r = fm.simulate(t, np.full_like(t, F), 0.0, V0)
        assert r.velocity[2] == 0.0 and r.position[2] == pytest.approx(Q_STOP, abs=1e-9)


def test_breakaway_only_outside_the_static_band():
    fm = ForwardModel(M, (2.0, -5.0), (0.0, 0.0))  # F(0+) = 2, F(0-) = -5
    assert fm.static_band() == (-5.0, 2.0)
    t = np.linspace(0, 1, 101)
    for u in (-4.9, 0.0, 1.9):
        r = fm.simulate(t, np.full_like(t, u), 0.3, 0.0)
        assert np.all(r.position == 0.3) and np.all(r.velocity == 0.0)
    r = fm.simulate(t, np.full_like(t, 3.0), 0.0, 0.0)  # leaves in + with a = (3 - 2) / M
    np.testing.assert_allclose(r.position, 0.5 * (1.0 / M) * t**2, atol=1e-12)
    r = fm.simulate(t, np.full_like(t, -6.0), 0.0, 0.0)  # leaves in - with a = (-6 + 5) / M
    np.testing.assert_allclose(r.position, -0.5 * (1.0 / M) * t**2, atol=1e-12)


def test_viscous_exact_against_closed_form():
    b = 4.0
    fm = ForwardModel(M, (0.0, 0.0), (b, b))
    t = np.linspace(0, 2, 201)
    u = 8.0
    r = fm.simulate(t, np.full_like(t, u), 0.0, 0.0)
    vinf, k = u / b, b / M
    np.testing.assert_allclose(r.velocity, vinf * (1 - np.exp(-k * t)), rtol=1e-12, atol=1e-14)


def test_fsnn_rk4_path_matches_exact_path_with_smooth_friction():
    """A Fourier friction that is smooth: RK4 sub-steps converge to a fine reference."""
    b = FourierBasis((3,), ((-2.0, 2.0),), (0.7,), "product", ("velocity",), (0,), "sign")
    rng = np.random.default_rng(1)
    w = rng.normal(scale=0.3, size=b.n_neurons)
    w[-1] = 0.5
    fm = ForwardModel(1.0, (0.0, 0.0), (1.0, 1.0), b, w, ("velocity",))
    t = np.linspace(0, 6, 601)
    u = 2.0 * np.sin(2 * t)
    coarse = fm.simulate(t, u, 0.0, 0.0, substeps=1)
    fine = fm.simulate(t, u, 0.0, 0.0, substeps=64)
    assert np.max(np.abs(coarse.position - fine.position)) < 1e-3
    twin = fm.simulate(t, u, 0.0, 0.0, substeps=1, python=True)  # the plain-Python twin
    np.testing.assert_allclose(twin.position, coarse.position, rtol=0, atol=1e-12)


def test_windows_equal_separate_runs():
    fm = _coulomb_exact()
    t = np.linspace(0, 4, 401)
    u = 4.0 * np.sin(3 * t)
    starts, stops = np.array([0, 150, 300]), np.array([150, 300, 401])
    q0, v0 = np.array([0.0, 1.0, -1.0]), np.array([0.5, 0.0, -2.0])
    qw, status = fm.simulate_windows(t, u, starts, stops, q0, v0)
    assert np.all(status == 0)
    for a, b, x0, y0 in zip(starts, stops, q0, v0):
        np.testing.assert_array_equal(qw[a:b], fm.simulate(t[a:b], u[a:b], x0, y0).position)


def test_unstable_plant_is_reported_not_returned():
    fm = ForwardModel(1.0, (0.0, 0.0), (-50.0, -50.0), name="negative damping")
    t = np.linspace(0, 2, 201)
    with pytest.raises(SimulationError, match="negative damping"):
        fm.simulate(t, np.ones_like(t), 0.0, 1.0, velocity_limit=1e6)
    r = fm.simulate(t, np.ones_like(t), 0.0, 1.0, raise_on_error=False)
    assert r.status == 2 and np.isnan(r.position[-1])


@pytest.mark.parametrize("mass", [0.0, -1.0, float("nan")])
def test_non_physical_mass_refused(mass):
    with pytest.raises(ParameterError, match="mass"):
        ForwardModel(mass)


def test_bad_grid_refused():
    fm = _coulomb_exact()
    with pytest.raises(ParameterError):
        fm.simulate([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 0.0, 0.0)
    with pytest.raises(ParameterError):
        fm.simulate([0.0, 1.0], [0.0, np.nan], 0.0, 0.0)


def test_roles():
    units = {"velocity": "m/s", "acceleration": "m/s^2", "omega_rad_s": "rad/s", "q_rad": "rad", "x": ""}
    assert forward_roles(["velocity", "acceleration", "omega_rad_s", "q_rad", "x"], units,
                         position="q_rad") == {"velocity": "velocity", "acceleration": "acceleration",
                                               "omega_rad_s": "velocity", "q_rad": "position"}


@pytest.mark.slow
def test_compiled_kernel_equals_the_plain_python_code():
    """The oracle: the same source run with numba disabled (every inner function in Python)."""
    import json
    import os
    import subprocess
    import sys

    code = (
        "import json, numpy as np\n"
        "from tests.test_sim_forward import _coulomb_fsnn, _coulomb_exact\n"
        "t = np.linspace(0, 3, 121); u = 4.0 * np.sin(2.5 * t)\n"
        "out = [m().simulate(t, u, 0.0, 1.0, substeps=2).position.tolist() for m in (_coulomb_fsnn, _coulomb_exact)]\n"
        "print(json.dumps(out))\n"
    )
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": os.pathsep.join([root, *sys.path])}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=root)
    assert p.returncode == 0, p.stderr
    plain = json.loads(p.stdout)
    t = np.linspace(0, 3, 121)
    u = 4.0 * np.sin(2.5 * t)
    for m, ref in zip((_coulomb_fsnn, _coulomb_exact), plain):
        np.testing.assert_allclose(m().simulate(t, u, 0.0, 1.0, substeps=2).position, ref, rtol=0, atol=1e-12)
