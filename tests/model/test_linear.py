"""The linearisation about upright (pipeline/model/linear.py) and the exported python-control plant
(pipeline/model/iosys.py): the plant's own Jacobian, and responses the simulator reproduces at small
angles within what the neglected nonlinearity allows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from pipeline.model import iosys, plant
from pipeline.model.linear import iosys_params, iosys_source, linearise, zoh
from pipeline.model.plant import plant_vector
from pipeline.sim.runner import drop
from pipeline.precision import rounded
from tests.conftest import with_overrides

# Coulomb friction has no slope at rest and the linearisation leaves it out (docs/model.md
# section 12): every comparison with the simulator runs without it.
NO_COULOMB = ("friction.Cc=0", "friction.Cq=0")


def _rhs(x, v, p, d):
    return np.array(plant.rhs(x[0], x[1], x[2], x[3], v[0], v[1], d[0], d[1], p, False))


@pytest.mark.parametrize("model", ["lagrange", "paper"])
@pytest.mark.parametrize("driven", [(1.0, 1.0), (1.0, 0.0), (0.0, 0.0)])
def test_the_linearisation_is_the_plants_jacobian(model, driven):
    """Central differences of the simulator's own right-hand side (plant.rhs) about upright.

    The step h = 1e-6 in each coordinate: the differences' error is h^2 / 6 times a third
    derivative, below 1e-9 of the entries here; 1e-7 relative leaves room for rounding.
    """
    prm = with_overrides(*NO_COULOMB, "motor.b=7e-5", f"sim.model={model}")
    lin = linearise(prm, driven=driven)
    p = plant_vector(prm, model=model)
    h = 1e-6
    jac_x = np.column_stack([(_rhs(h * e, np.zeros(2), p, driven) - _rhs(-h * e, np.zeros(2), p, driven)) / (2 * h)
                             for e in np.eye(4)])
    jac_v = np.column_stack([(_rhs(np.zeros(4), h * e, p, driven) - _rhs(np.zeros(4), -h * e, p, driven)) / (2 * h)
                             for e in np.eye(2)])
    scale = np.abs(lin.A).max()
    np.testing.assert_allclose(lin.A, jac_x, rtol=1e-7, atol=1e-7 * scale)
    np.testing.assert_allclose(lin.B, jac_v, rtol=1e-7, atol=1e-7 * np.abs(lin.B).max())
    # upright is unstable: one pole in the right half-plane; with both motors open only the bearings
    # (b / J ~ 0.1 1/s) couple the wheels, and it is the bare rod's within 1% (the paper's reading
    # multiplies the bearings' reaction on its light rod by Io / J, about 12)
    assert np.sum(lin.poles.real > 0) == 1
    if driven == (0.0, 0.0) and model == "lagrange":   # I_rod s^2 + Cv s - G = 0: the bare rod's pole, viscous friction included
        i_rod = lin.constants["I_rod"]
        cv = prm.friction.Cv / i_rod
        assert max(lin.poles.real) == pytest.approx((-cv + math.sqrt(cv**2 + 4 * prm.plant.G / i_rod)) / 2, rel=0.01)


def test_the_exported_update_is_the_simulators_right_hand_side(params):
    """iosys.update (what the exported module integrates) against plant.rhs on sliding states."""
    rng = np.random.default_rng(3)
    prm = with_overrides("friction.Cq=0.002", "motor.b=7e-5")
    values = iosys_params(prm)
    p = plant_vector(prm)
    for _ in range(50):
        x = rng.normal(0, [0.5, 2.0, 200.0, 200.0])
        v = rng.uniform(-11.0, 11.0, 2)          # inside the clamp: both sides see the same volts
        got = iosys.update(0.0, x, v, values)
        np.testing.assert_allclose(got, _rhs(x, v, p, (1.0, 1.0)), rtol=1e-12, atol=1e-12 * np.abs(got).max())
    clamped = iosys.update(0.0, np.zeros(4), np.array([30.0, -30.0]), values)
    np.testing.assert_allclose(clamped, _rhs(np.zeros(4), np.array([12.0, -12.0]), p, (1.0, 1.0)), rtol=1e-12)


def nonlinearity_bound(phi: np.ndarray, theta: np.ndarray, g_over_i: float, dt: float) -> np.ndarray:
    """How far the neglected ``G (sin theta - theta)`` can move the angle, at each step of ``dt``.

    The simulated and the linear state differ by ``e' = A e + e_d (G / I_rod) (sin theta - theta)``
    along the simulated ``theta`` (the only nonlinearity left), ``e_d`` a unit rod acceleration
    (``thd'`` and, opposite, both wheels' ``w'``); with ``|sin theta - theta| <= |theta|^3 / 6``,
    ``|e_theta(t)| <= int_0^t |g(t - s)| (G / I_rod) |theta(s)|^3 / 6 ds``, ``g`` the angle's
    response to a unit impulse of rod acceleration through ``phi`` (one step's transition matrix).
    """
    e = np.array([0.0, 1.0, -1.0, -1.0])
    g = np.empty(theta.size)
    for k in range(theta.size):
        g[k] = e[0]
        e = phi @ e
    forcing = g_over_i * np.abs(theta) ** 3 / 6
    return np.convolve(np.abs(g), forcing)[:theta.size] * dt


def _rk4_allowance(A, dt, n, amplitude):
    """RK4's error over ``n`` steps of ``dt``: ``(|lambda| dt)^5 / 120`` per step of the amplitude."""
    lam = max(abs(np.linalg.eigvals(A)))
    return n * (lam * dt) ** 5 / 120 * amplitude


@pytest.mark.parametrize("theta0_deg", [0.5, 1.0])
def test_the_free_fall_from_upright_matches_exp_At(theta0_deg):
    """The impulse-like response: the rod let go near upright, motors open (the compiled loop, law off).

    Linear: ``x(t) = expm(A t) x0`` with both motors an open circuit. The departure is the
    neglected ``sin(theta) - theta`` alone (Coulomb friction off), bounded through the linear
    system itself; RK4 at 1 ms adds ``(lambda dt)^5 / 120`` per step, far below it.
    """
    prm = with_overrides(*NO_COULOMB, "motor.b=7e-5")
    dt = prm.sim.dt
    res = drop(prm, theta0_deg, duration=1.0)
    lin = linearise(prm, driven=(0.0, 0.0))
    x0 = np.array([math.radians(theta0_deg), 0.0, 0.0, 0.0])
    phi = expm(lin.A * dt)
    ref = [x0]
    for _ in range(res.t.size - 1):
        ref.append(phi @ ref[-1])
    err = np.abs(res.theta - np.array(ref)[:, 0])
    bound = nonlinearity_bound(phi, res.theta, prm.plant.G / lin.constants["I_rod"], dt) \
        + _rk4_allowance(lin.A, dt, res.t.size, np.abs(res.theta).max())
    assert np.abs(res.theta).max() > 6 * x0[0]          # it did fall: the unstable pole was exercised
    assert np.all(err <= bound + 1e-15)
    assert err[-1] > 0.5 * bound[-1]                    # and the bound is close: the cubic term is all there is


def test_the_free_fall_departs_from_the_linear_model_as_the_cube_of_the_amplitude():
    """Doubling the start angle doubles the linear response and multiplies the departure by 8."""
    prm = with_overrides(*NO_COULOMB)
    lin = linearise(prm, driven=(0.0, 0.0))
    errs = []
    for th0 in (0.5, 1.0):
        res = drop(prm, th0, duration=1.0)
        x0 = np.array([math.radians(th0), 0, 0, 0])
        errs.append(abs(res.theta[-1] - (expm(lin.A * res.t[-1]) @ x0)[0]))
    # leading order theta^3; the next order (theta^5) moves the ratio by a few per cent at 10 deg
    assert errs[1] / errs[0] == pytest.approx(8.0, rel=0.1)


def test_a_voltage_step_matches_the_zero_order_hold_response():
    """The step response: both motors stepped (3 V, -1.5 V) from upright, the simulator's RK4 step.

    Linear: the exact zero-order-hold discretisation at dt (the volts are held over each step
    in both). Bounded as the free fall; the wheels' speeds are compared too (their error
    comes from the rod's, through the same neglected torque).
    """
    prm = with_overrides(*NO_COULOMB, "motor.b=7e-5")
    lin = linearise(prm)
    p = plant_vector(prm)
    dt, n = prm.sim.dt, 600
    v = np.array([3.0, -1.5])
    x = np.array([math.radians(0.5), 0.0, 0.0, 0.0])
    Ad, Bd = zoh(lin.A, lin.B, dt)
    xl = x.copy()
    sim, ref = [x.copy()], [xl.copy()]
    for _ in range(n):
        plant.step(x, v[0], v[1], 1.0, 1.0, p, dt)
        xl = Ad @ xl + Bd @ v
        sim.append(x.copy())
        ref.append(xl.copy())
    sim, ref = np.array(sim), np.array(ref)
    theta_max = np.abs(sim[:, 0]).max()
    bound = nonlinearity_bound(Ad, sim[:, 0], prm.plant.G / lin.constants["I_rod"], dt) \
        + _rk4_allowance(lin.A, dt, n, theta_max)
    err = np.abs(sim[:, 0] - ref[:, 0])
    assert theta_max > math.radians(3.0)               # the step pushed the rod well away
    assert np.all(err <= bound + 1e-15)
    assert err[-1] > 0.5 * bound[-1]
    # the wheels spun up as the linear model says: within the same bound scaled by their gain
    w_scale = np.abs(ref[:, 2]).max() / np.abs(ref[:, 0]).max()
    assert np.abs(sim[:, 2] - ref[:, 2]).max() <= w_scale * bound[-1] + 1e-9 * np.abs(ref[:, 2]).max()


def test_the_exported_module_is_valid_python_with_its_values_as_literals(tmp_path, params):
    """Text from a file (a path with quotes and a newline) stays a string in the module: never code."""
    import importlib.util

    lin = linearise(params).to_dict()
    hostile = "data/x'\"\n__import__('os').system('false')#.json"
    src = iosys_source(iosys_params(params), {k: lin[k] for k in ("A", "B", "C", "D")},
                       {"fits": {"friction": {"file": hostile}}, "nan": float("nan")})
    path = tmp_path / "exported.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("exported", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.PROVENANCE["fits"]["friction"]["file"] == hostile and mod.PROVENANCE["nan"] is None
    # the module holds every number at the project's written precision (pipeline.precision.rounded)
    assert mod.PARAMS == rounded(iosys_params(params))
    np.testing.assert_array_equal(mod.LINEAR["A"], rounded(lin["A"]))
