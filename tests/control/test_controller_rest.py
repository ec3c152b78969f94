"""Rest inside the upright code, and what the hardware feels once the rod is up.

Inside the upright code gravity's torque (at most ``G sin(q/2)``) is below Coulomb
friction, so a rod stopped there stays with the motors off. The rest is an option:
off, the laws run exactly as the paper published them.

Named for its main module, pipeline/control/controller.py (the rest logic); it also covers
the relay counts of pipeline/sim/metrics.py and the tuning cost of pipeline/tune/robust.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.control import controller as C
from pipeline.errors import UserError
from pipeline.sim.metrics import series_metrics
from pipeline.sim import core
from pipeline.sim.runner import simulate
from tests.conftest import with_overrides

ADC = ("sim.sensing=adc", "control.estimator=fd")


def _periods(c: np.ndarray, codes: list[int], upright: float = 512.0) -> tuple[np.ndarray, np.ndarray]:
    """PWM of both motors, and whether resting, for ADC codes fed to the controller, one per period."""
    cs = np.zeros(C.NCS)
    q = c[C.Q_CAL]
    C.controller_reset(cs, (codes[0] - upright) * q)
    out, rest = [], []
    for code in codes:
        v1, v2, p1, p2, *_ = C.controller_update(cs, c, (code - upright) * q, 0.0, 0.0, 0.0, 0.0)
        out.append((p1, p2))
        rest.append(cs[C.S_REST] != 0.0)
    return np.array(out), np.array(rest)


@pytest.fixture(scope="module")
def pd_rest():
    prm = with_overrides(*ADC, "control.rest.enabled=true")
    return C.control_vector(prm, "pd")


def test_paper_laws_ignore_the_rest_settings_when_it_is_off():
    """Rest off: every rest setting may change and the run is the same, bit for bit."""
    a = simulate(with_overrides(*ADC, "sim.duration=2"), "smc", theta0_deg=4.0)
    b = simulate(with_overrides(*ADC, "sim.duration=2", "control.rest.max_rate=10",
                                "control.rest.max_offset_counts=0.5", "control.rest.flicker_max=1",
                                "control.rest.exit_periods=1"), "smc", theta0_deg=4.0)
    np.testing.assert_array_equal(a.v_alpha, b.v_alpha)
    np.testing.assert_array_equal(a.theta, b.theta)


def test_rod_inside_the_upright_code_rests_with_the_motors_off_and_friction_holds_it():
    """0.1 deg is inside code 512 (half a code is 0.53 deg): G sin(0.1 deg) << Cc, so it stays.

    ADC noise (0.15 counts) flickers the code now and then; without the rest the
    estimator follows each flicker and the law drives the rod off its perch.
    """
    pytest.importorskip("pipeline.estimate.loop")
    base = ("sim.sensing=adc", "control.estimator=kalman_model", "sim.duration=2", "sensor.noise_counts=0.15")
    r = simulate(with_overrides(*base, "control.rest.enabled=true"), "pd", theta0_deg=0.1, seed=5)
    assert np.all(r.v_alpha == 0.0) and np.all(r.v_beta == 0.0)
    assert np.all(r.theta == r.theta[0])           # Karnopp stick: not a hair of motion
    assert np.any(r.theta_meas != 0.0)             # though the ADC did flicker
    off = simulate(with_overrides(*base), "pd", theta0_deg=0.1, seed=5)
    assert np.abs(off.v_alpha).max() > 0.0         # the published law drives the same rod


def test_single_period_flicker_at_a_code_edge_does_not_end_a_rest(pd_rest):
    exit_n = int(pd_rest[C.REST_EXIT])
    codes = [512] * 20 + [513] + [512] * 20 + [513] * (exit_n - 1) + [512] * 20
    pwm, rest = _periods(pd_rest, codes)
    assert np.all(rest) and np.all(pwm == 0)


def test_rest_ends_after_exit_periods_outside_and_at_once_two_codes_away(pd_rest):
    exit_n = int(pd_rest[C.REST_EXIT])
    pwm, rest = _periods(pd_rest, [512] * 20 + [513] * exit_n)
    assert np.all(rest[:-1]) and np.all(pwm[:-1] == 0)
    assert not rest[-1] and np.any(pwm[-1] != 0)
    pwm, rest = _periods(pd_rest, [512] * 20 + [514])
    assert not rest[-1] and np.any(pwm[-1] != 0)   # two codes away: a real move, drive now


def test_rest_ends_when_the_noise_reads_the_next_code_too_often(pd_rest):
    """Parked near an edge: more than flicker_max of a block's readings outside -> drive again."""
    block, most = int(pd_rest[C.REST_BLOCK]), int(pd_rest[C.REST_FLICKER])
    every = block // most                          # isolated single-period flickers, most per block
    codes = [512] + [513 if i % every == every - 1 else 512 for i in range(block)]
    _, rest = _periods(pd_rest, codes)
    assert np.all(rest[:block]) and not rest[block]  # the block's end: too near the edge
    codes = [512] + [513 if i % (every + 2) == every + 1 else 512 for i in range(block)]
    _, rest = _periods(pd_rest, codes)
    assert np.all(rest)                            # fewer flickers: a rest near enough the centre


def test_a_fast_rod_crossing_the_upright_code_does_not_rest(pd_rest):
    """fd rate of a code per period is 9 rad/s, far above max_rate: the law keeps driving."""
    pwm, rest = _periods(pd_rest, [514, 513, 512, 511])
    assert not rest[2] and np.any(pwm[2] != 0)


def test_rest_settings_are_checked():
    with pytest.raises(UserError, match="control.rest.exit_periods"):
        with_overrides("control.rest.exit_periods=0")
    with pytest.raises(UserError, match="control.rest.flicker_max"):
        with_overrides("control.rest.flicker_max=300")


def test_simulator_and_trial_count_relays_volts_and_upright_code_alike():
    """The compiled loop's after-recovery metrics and the trial's, from the recorded samples."""
    prm = with_overrides("sim.sensing=adc", "control.estimator=fd", "sim.duration=3", "sim.recovery_s=1",
                         "sensor.noise_counts=0.3")
    r = simulate(prm, "smc", theta0_deg=5.0, seed=3)
    k = np.arange(0, r.t.size - 1, 2)              # the control periods (500 Hz, dt 1 ms), as telemetry
    m = series_metrics(r.t[k], r.theta_meas[k], r.v_alpha[k], r.v_beta[k], duration=3.0,
                       rad_per_count=prm.sensor.rad_per_count, recovery_s=1.0)
    assert r.metrics.relay_switches_per_s > 10     # raw fd: the relay chatter this metric exists for
    assert m["relay_switches_per_s"] == pytest.approx(r.metrics.relay_switches_per_s, abs=1e-9)
    assert m["upright_code_frac"] == pytest.approx(r.metrics.upright_code_frac, abs=1e-9)
    # the held volts over whole periods: equal up to float summation
    assert m["rms_v_after_recovery"] == pytest.approx(r.metrics.rms_v_after_recovery, rel=1e-9)
    assert m["iae_2s"] == pytest.approx(r.metrics.iae_2s, rel=0.02)  # trapezoid on 2 ms vs 1 ms


def test_relay_switches_count_sign_changes_and_zero_keeps_the_relay():
    t = np.arange(0, 10, 0.5)
    v = np.ones_like(t)                            # before recovery: relay 1 positive, relay 2 negative
    v[t >= 5] = [1, 0, -1, -1, 0, 1, 2, 0, 0, 3]   # +,-,+ : two switches; zeros switch nothing
    m = series_metrics(t, np.zeros_like(t), v, -v, duration=10.0, rad_per_count=0.018, recovery_s=5.0)
    assert m["relay_switches_per_s"] == pytest.approx(2 * 2 / 5.0)   # both motors, per second
    assert m["upright_code_frac"] == 1.0
    assert m["rms_v_after_recovery"] == pytest.approx(math.sqrt(np.mean(v[t >= 5] ** 2)))


def test_tuning_cost_charges_noise_after_recovery():
    from pipeline.tune.robust import Weights, cost_breakdown

    w = Weights(rms_v_after_recovery=10.0, relay_switches_per_s=0.5, upright_miss=20.0)
    M = np.zeros((2, 3, core.NM))
    M[..., core.UPRIGHT_FRAC] = 1.0
    M[1, :, core.RMS_V_REC] = 1.0
    M[1, :, core.RELAY_SW] = 4.0
    M[1, :, core.UPRIGHT_FRAC] = 0.9
    M[1, 2, core.FELL] = 1.0                       # a fallen draw has no after-recovery numbers
    M[1, 2, core.RMS_V_REC] = np.nan
    parts = cost_breakdown(M, w)
    assert parts["rms_v_after_recovery"][1] == 1.0 and parts["relay_switches_per_s"][1] == 4.0
    quiet_terms = 10.0 * 1.0 + 0.5 * 4.0 + 20.0 * 0.1
    fall_terms = w.fall / 3 + (w.fall_itae * (1 / 3) + w.fall_itae)  # mean and worst ITAE
    assert parts["cost"][1] - parts["cost"][0] == pytest.approx(quiet_terms + fall_terms)
