"""The plant conserves what physics says it must, and the paper's eq. 1 does not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.model import plant
from pipeline.model.plant import plant_vector
from pipeline.sim.runner import drop
from tests.conftest import with_overrides


def _integrate(p, volts, dt, n, x0):
    """Drive the plant open-loop with a voltage schedule; return states and motor power."""
    x = np.array(x0, dtype=float)
    xs, power = [x.copy()], []
    for k in range(n):
        v1, v2 = volts(k * dt)
        t1, t2 = plant.wheel_torques(x[2], x[3], v1, v2, 1.0, 1.0, p)
        power.append(t1 * x[2] + t2 * x[3])
        plant.step(x, v1, v2, 1.0, 1.0, p, dt)
        xs.append(x.copy())
    return np.array(xs), np.array(power)


def _volts(t):
    # a schedule that accelerates and brakes both wheels, different on each
    return 6.0 * math.sin(3.0 * t) + 2.0, -8.0 * math.cos(5.0 * t)


@pytest.fixture(scope="module")
def frictionless():
    return with_overrides("friction.Cv=0", "friction.Cc=0")


def test_energy_changes_only_by_the_motors_work(frictionless):
    """Lagrange, friction off: E(t) - E(0) equals the work T1 ad + T2 bd done on the wheels."""
    p = plant_vector(frictionless, model="lagrange")
    dt, n = 1e-3, 3000
    xs, power = _integrate(p, _volts, dt, n, (0.3, 0.0, 0.0, 0.0))
    energy = plant.mechanical_energy(xs, frictionless)
    # The work integral from power sampled at step starts (voltages piecewise constant
    # over a step, wheel speed not): the left-rectangle rule errs by dt/2 |P'| per
    # unit time, so compare with the trapezoid on the endpoint power instead and bound
    # its error by the trapezoid rule's T dt^2 max|P''| / 12.
    end_power = np.array([sum(np.array(plant.wheel_torques(xs[k + 1, 2], xs[k + 1, 3], *_volts(k * dt),
                                                            1.0, 1.0, p)) * xs[k + 1, 2:4])
                          for k in range(n)])
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power + end_power) * dt)])
    p2 = np.abs(np.diff(power, 2)).max() / dt**2
    bound = n * dt * dt**2 * p2 / 12 + 1e-12
    residual = np.abs(energy - energy[0] - work).max()
    assert np.abs(work).max() > 1e3 * bound, "the test must exercise real motor work"
    assert residual < bound


def _momentum_without_gravity(params, model):
    """Three seconds of the motors driving the frictionless plant with gravity off: the states and
    the total angular momentum ``I_eq thd + J1 ad + J2 bd`` along them."""
    p = plant_vector(params, model=model)
    p[plant.G] = 0.0
    xs, _ = _integrate(p, _volts, 1e-3, 3000, (0.3, 0.2, 5.0, -3.0))
    return xs, plant.angular_momentum(xs, params)


def test_angular_momentum_conserved_in_lagrange(frictionless):
    """Gravity and friction off: I_eq thd + J1 ad + J2 bd is constant whatever the motors do."""
    xs, L = _momentum_without_gravity(frictionless, "lagrange")
    scale = np.abs(frictionless.plant.J1 * xs[:, 2]).max()
    # RK4 preserves linear invariants exactly; only floating-point rounding remains.
    assert np.abs(L - L[0]).max() <= 1e-12 * max(scale, 1.0) * len(L)


def test_paper_reading_violates_angular_momentum(frictionless):
    """The erratum: eq. 1 as printed creates angular momentum from internal torques."""
    xs, L = _momentum_without_gravity(frictionless, "paper")
    wheel_momentum = np.abs(frictionless.plant.J1 * xs[:, 2]).max()
    assert np.abs(L - L[0]).max() > 1.0 * wheel_momentum


def test_paper_reading_amplifies_the_actuator_about_twelvefold(params):
    """docs/model.md section 2: the two motors' stall torques reach the rod ~12x larger in eq. 1."""
    lag, pap = plant_vector(params, model="lagrange"), plant_vector(params, model="paper")
    stall = params.motor.stall_torque
    rod_lag = (lag[plant.K1] + lag[plant.K2]) * stall
    rod_pap = (pap[plant.K1] + pap[plant.K2]) * stall
    assert rod_lag == pytest.approx(0.143, abs=5e-4)   # docs/model.md section 2.4: 0.143 N m
    assert rod_pap == pytest.approx(1.77, abs=5e-3)    # docs/model.md section 2.4: 1.77 N m
    assert rod_pap > params.plant.G > rod_lag


@pytest.mark.parametrize("wheels", ["free", "locked"])
def test_drop_from_90_deg_comes_to_rest_in_the_dead_band_and_stays(params, wheels):
    res = drop(params, 90.0, duration=40.0, wheels=wheels)
    dead_band = math.asin(params.friction.Cc / params.plant.G)   # |sin(theta - pi)| <= Cc / G
    moving = np.flatnonzero(np.diff(res.theta) != 0.0)
    t_rest = res.t[moving[-1] + 1]
    assert abs(math.sin(res.theta[-1] - math.pi)) <= params.friction.Cc / params.plant.G
    assert abs(res.theta[-1] - math.pi) <= dead_band
    # docs/model.md section 3: a correct stick zone rests in about 10 s; a leaky one creeps to ~36 s.
    assert t_rest < 15.0
    # the step after the last move finds the rate below one step's change and holds it at 0
    assert np.all(res.theta_dot[moving[-1] + 2:] == 0.0)
    assert abs(res.theta_dot[moving[-1] + 1]) < (params.friction.Cc + params.plant.G) * 1e-3 / params.plant.I_arm


def test_stuck_rod_breaks_away_when_torque_exceeds_coulomb(params):
    """At rest beyond the dead band gravity exceeds Cc and the rod must slide."""
    res = drop(params, 170.0, duration=0.5)   # 10 deg from hanging: G sin(10 deg) = 0.034 > Cc
    assert abs(res.theta[-1] - res.theta[0]) > math.radians(1.0)


@pytest.mark.parametrize("model", ["lagrange", "paper"])
def test_the_plant_the_controller_and_the_estimator_read_eq1_alike(model):
    # one reading of eq. 1 (Plant.wheel_inertias, Plant.rod_constants) for the simulated plant, the
    # controller's design model and the estimator's known input
    from pipeline.control import controller as C
    from pipeline.estimate.models import rod_inertias
    from pipeline.model.linear import rod_constants

    params = with_overrides(f"sim.model={model}")
    pl = params.plant
    pv, c = plant_vector(params), C.control_vector(params, "pd")
    f1, f2, i_rod = rod_inertias(params)
    assert (pv[plant.K1], pv[plant.K2]) == (c[C.C1] / pl.J1, c[C.C2] / pl.J2) == (f1, f2)
    assert (pv[plant.I_ROD], pv[plant.K1], pv[plant.K2]) == rod_constants(params)
    # the estimator's I_eq - c1 - c2 is the plant's I_rod (m_p l^2/12 for paper) to float64 rounding
    assert i_rod == pytest.approx(pv[plant.I_ROD], rel=1e-14)
    want = (pl.m1 * pl.r1**2 / 2 + pl.m1 * pl.l**2 / 4 if model == "paper" else pl.m1 * pl.r1**2 / 2)
    assert c[C.C1] == pytest.approx(want, rel=1e-15)   # J1, or Io1 = J1 + m1 l^2/4 (docs/model.md 2.2)
