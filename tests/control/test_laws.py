"""Closed-loop behaviour the theory predicts: PD's linear error dynamics, SMC sliding,
the sampled PD's rate limit, and one code path for single and batch runs.

The laws (pipeline/control/laws.py) in the loop of pipeline/control/controller.py; the
allocations between the wheels are in test_allocation.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pipeline.control.controller import control_vector, rate_limit_message
from pipeline.control.laws import friction_hat
from pipeline.model import plant
from pipeline.model.plant import plant_vector
from pipeline.sim import core
from pipeline.sim.runner import run_vector, simulate, simulate_batch
from tests.conftest import with_overrides


@pytest.mark.parametrize("cq", [0.0, 0.05])
def test_unsaturated_pd_follows_its_linear_error_dynamics(cq):
    """With exact model, back-EMF compensated and no pivot friction but drag, I_eq e'' + kd e' + kp e = 0.

    The law's T_fr_hat carries the quadratic drag Cq thd |thd| (docs/model.md section 5), so
    with ideal sensing it cancels the plant's drag: 0.05 N m s^2/rad^2 is about 4% of kd's
    torque at the swing's peak rate, and left out of the law it moves the angle six times
    the bound below.
    """
    prm = with_overrides("control.pd.kp=0.5", "control.pd.kd=0.1", "control.rate_hz=1000",
                         "control.voltage_law=full", "motor.pwm_quantise=false",
                         "friction.Cv=0", "friction.Cc=0", f"friction.Cq={cq}",
                         "sim.theta0_deg=2", "sim.duration=4")
    res = simulate(prm, "pd")
    assert np.abs(res.v_alpha).max() < prm.motor.v_max      # stays unsaturated
    i_eq, kp, kd = prm.plant.I_eq, 0.5, 0.1
    sol = solve_ivp(lambda t, y: [y[1], -(kd * y[1] + kp * y[0]) / i_eq], (0, 4),
                    [math.radians(2), 0.0], t_eval=res.t, rtol=1e-10, atol=1e-12)
    err = np.abs(res.theta - sol.y[0]).max()
    # The only departure is the zero-order hold: the demand lags by up to one period
    # Ts, so the angle may differ by about Ts times the peak rate.
    ts = 1 / prm.control.rate_hz
    assert err <= ts * np.abs(sol.y[1]).max()
    # and the response really is the lightly damped one (it overshoots zero)
    assert res.theta.min() < -0.1 * math.radians(2)


def test_smc_reaches_the_sliding_surface_and_slides():
    prm = with_overrides("control.rate_hz=1000")
    res = simulate(prm, "smc")
    delta, gamma = prm.control.smc.delta, prm.control.smc.gamma
    inside = np.abs(res.sigma) <= delta
    t_reach = res.t[np.argmax(inside)]
    # reaching takes |sigma0| / eta on the model plus the ~30 ms the motors saturate
    assert t_reach <= abs(res.sigma[0]) / prm.control.smc.eta + 0.05
    k = np.argmax(inside)
    assert inside[k:].all(), "once in the boundary layer it stays"
    # sliding: e' = -gamma e, so the angle decays at rate gamma (checked over 0.5 to 1.5 s)
    i0, i1 = np.searchsorted(res.t, [0.5, 1.5])
    rate = math.log(res.theta[i0] / res.theta[i1]) / (res.t[i1] - res.t[i0])
    assert rate == pytest.approx(gamma, rel=0.1)   # boundary layer leaves sigma ~ eta/delta-damped, not 0
    assert res.metrics.overshoot_deg == 0.0


def test_smc_settles_faster_than_pd_without_overshoot_and_iae_a_few_deg_s():
    """docs/model.md section 5 (lagrange, ideal sensing, 1 kHz, thdd from the model)."""
    prm = with_overrides("control.rate_hz=1000")
    smc, pd = simulate(prm, "smc").metrics, simulate(prm, "pd").metrics
    assert smc.settle_time < pd.settle_time
    assert smc.overshoot_deg == 0.0 and pd.overshoot_deg == 0.0
    assert 1.0 < smc.iae < 6.0 and 1.0 < pd.iae < 10.0


def test_pd_rate_limit():
    """Sampled PD is stable only for Ts < 2 I_eq / kd (3.5 ms for kd = 15)."""
    slow, fast = with_overrides("control.rate_hz=250"), with_overrides("control.rate_hz=500")
    assert rate_limit_message(slow, "pd") is not None
    assert rate_limit_message(fast, "pd") is None
    chatter, calm = simulate(slow, "pd").metrics, simulate(fast, "pd").metrics
    assert chatter.fell or chatter.sat_frac > 0.5
    assert calm.sat_frac < 0.05 and not calm.fell


def test_batch_runs_the_same_code_as_a_single_run(params):
    laws = ["smc", "pd", "pid"]
    P = np.stack([plant_vector(params)] * 3)
    C = np.stack([control_vector(params, law) for law in laws])
    S = np.stack([run_vector(params, math.radians(5))] * 3)
    batch = simulate_batch(P, C, S)
    for i, law in enumerate(laws):
        single = simulate(params, law).metrics
        np.testing.assert_array_equal(batch[i, [core.IAE, core.ITAE, core.RMS_V1]],
                                      [single.iae, single.itae, single.rms_v_alpha])


def test_adc_sensing_quantises_what_the_controller_sees():
    prm = with_overrides("sim.sensing=adc")
    res = simulate(prm, "pd")
    q = prm.sensor.rad_per_count
    codes = res.theta_meas / q
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-9)
    # at each sampling instant (every Ts / dt rows; held between) the measurement is
    # within half a count of the truth (upright on a code centre, no noise)
    n_sub = round(1 / (prm.control.rate_hz * prm.sim.dt))
    sampled = slice(0, None, n_sub)
    assert np.abs(res.theta_meas[sampled] - res.theta[sampled]).max() <= q / 2 + 1e-12


def test_paper_reading_needs_thdd_from_the_model():
    """docs/model.md section 5: feeding back a measured thdd in the paper reading is an algebraic
    loop with per-sample gain -(c1 + c2) / (m_p l^2 / 12) = -6.95: it diverges to the voltage
    limit; the model-based thdd_hat keeps the loop (and its tiny RMS voltage) intact."""
    measured = simulate(with_overrides("sim.model=paper", "control.thdd=estimate",
                                       "control.rate_hz=1000"), "smc").metrics
    modelled = simulate(with_overrides("sim.model=paper", "control.rate_hz=1000"), "smc").metrics
    assert measured.fell or measured.sat_frac > 0.5
    assert not modelled.fell and modelled.rms_v_alpha < 0.5   # docs/model.md section 2.4: 0.05-0.18 V


@pytest.mark.parametrize("thd", [-4.0, -0.3, 0.0, 1e-3, 2.5])
def test_friction_estimate_is_the_plants_pivot_friction_with_quadratic_drag(thd):
    """T_fr_hat = sgn(thd)(Cv |thd| + Cc) + Cq thd |thd|, the torque the plant's rod feels."""
    prm = with_overrides("friction.Cq=0.003")
    p = plant_vector(prm)
    # upright, wheels still, motors open: friction is the only torque on the rod
    _, thdd, _, _ = plant.rhs(0.0, thd, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, p, False)
    fr = prm.friction
    want = -thdd * p[plant.I_ROD]
    got = friction_hat(thd, fr.Cv, fr.Cc, fr.Cq)
    eps = np.finfo(float).eps
    assert got == pytest.approx(want, rel=4 * eps, abs=0.0)   # a division and a product of rounding
    drag = fr.Cq * thd * abs(thd)
    # the drag is what the term adds to eq. 8, to the float64 rounding of the sums
    assert got - friction_hat(thd, fr.Cv, fr.Cc) == pytest.approx(drag, rel=0.0, abs=4 * eps * abs(got))
