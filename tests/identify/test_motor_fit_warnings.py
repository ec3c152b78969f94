"""The motor fit knows when it is wrong: each warning on a known-truth step that has its cause.

Steps come from :mod:`pipeline.sim.synthetic_steps` (the physical motor
integrated by solve_ivp, read through the sensor of the case), not from the
fit's closed forms. 25 Hz keeps them small; the motor's tau is about 7 s.
Each fit takes a few seconds (three candidate models); the default tier keeps
one test per warning, the rest are ``slow``.
"""

from __future__ import annotations

import math

import pytest

from pipeline.errors import UserError
from pipeline.identify.motor_fit import fit_motor
from pipeline.sim.synthetic_steps import MotorTruth, synth_motor_step
from pipeline.identify.fit_recordings import from_frame
from pipeline.model.params import Params

BASE = MotorTruth(Ra=1.2, b=6.0e-5)          # K = 56.4 rad/(V s), tau = 6.98 s
RATE = 25.0


def _steps(truth: MotorTruth, volts=(9.0,), **kw):
    recs = []
    duration = kw.pop("duration_s", 40.0)
    for i, v in enumerate(volts):
        frame, meta = synth_motor_step(truth, volts=v, rate_hz=RATE, duration_s=duration, seed=i, **kw)
        recs.append(from_frame(frame, meta, f"step_{v:g}V.csv"))
    return recs


def _fit(recs, **kw):
    return fit_motor(recs, Params(), 2, **kw)


@pytest.mark.slow
def test_clean_first_order_step_is_good_and_within_two_stderr():
    out = _fit(_steps(BASE, noise_rad_s=1.0))
    assert out["verdict"] == "good" and out["warnings"] == []
    assert out["model"] == "first"
    for key, truth in (("K", BASE.K), ("tau", BASE.tau)):
        assert abs(out[key] - truth) < 2 * out[f"{key}_stderr"] + 1e-12, key


@pytest.mark.slow
def test_correlated_noise_widens_the_stderr_beyond_the_textbook_one():
    """AR(1) noise with a 1 s correlation time: the HAC stderr must exceed s^2 (J^T J)^-1's by far
    (about sqrt(2 x 25 samples) for a Bartlett window over 25 correlated samples)."""
    out = _fit(_steps(BASE, noise_rad_s=0.2, ar_noise_rad_s=2.0, ar_time_s=1.0))
    assert out["tau_stderr"] > 3 * out["stderr_iid"]["tau"]
    assert abs(out["tau"] - BASE.tau) < 3 * out["tau_stderr"]


def test_saturating_sensor_plateau_is_named_and_left_out():
    recs = _steps(BASE, noise_rad_s=1.0, saturate_rad_s=400.0)       # K V = 508 rad/s
    out = _fit(recs)
    assert out["verdict"] == "misfit"
    assert any("plateau" in w and "saturates" in w for w in out["warnings"])
    # The plateau left out, the rise (to 79% of K V) still fixes K, within 3 of its stderr, to 5%.
    assert abs(out["K"] - BASE.K) < 3 * out["K_stderr"]
    assert out["K_stderr"] < 0.05 * BASE.K
    assert out["steps"][0]["plateau_rad_s"] == pytest.approx(400.0, abs=5.0)


def test_speed_collapse_mid_run_is_cut_and_named():
    recs = _steps(BASE, noise_rad_s=1.0, collapse_at_s=30.0)
    out = _fit(recs)
    assert any("speed falls" in w and "corrupt log" in w for w in out["warnings"])
    assert out["steps"][0]["t_cut_s"] == pytest.approx(30.0, abs=1.0)
    assert out["K"] == pytest.approx(BASE.K, rel=0.01)


def test_collapse_before_the_wheel_settles_is_refused():
    """Cut 1.5 s after the step (a fifth of tau): nothing in the step fixes K: exit 2."""
    recs = _steps(BASE, noise_rad_s=1.0, collapse_at_s=2.5)
    with pytest.raises(UserError, match=r"step_9V.csv: its speed falls .* before the wheel settles"):
        _fit(recs)


def test_electrical_time_constant_is_offered_and_fits_better():
    """tau_e = La/Ra = 0.5 s, 7% of tau: the second-order model wins by BIC and recovers tau."""
    truth = MotorTruth(Ra=1.2, b=6.0e-5, La=0.6)
    out = _fit(_steps(truth, noise_rad_s=1.0))
    assert out["model"] == "electrical"
    assert any("not first order" in w and "electrical" in w for w in out["warnings"])
    # The two poles of La i' = V - Ra i - Kv w, J w' = Kt i - b w are not exactly tau and La/Ra; within 5%.
    assert out["tau"] == pytest.approx(truth.tau, rel=0.05)
    assert out["K"] == pytest.approx(truth.K, rel=0.005)


def test_current_limit_ramp_is_offered_and_fits_better():
    """A motor with little drag and a 15 A limit rises as a ramp (as real rigs' steps do)."""
    truth = MotorTruth.from_K_tau(72.4, 0.5, Kt=0.012, i_max=15.0)
    recs = _steps(truth, volts=(7.0,), noise_rad_s=1.0, duration_s=8.0)
    out = _fit(recs)
    assert out["model"] == "current_limit"
    assert any("not first order" in w and "current limit" in w for w in out["warnings"])
    assert out["K"] == pytest.approx(truth.K, rel=0.01)


@pytest.mark.slow
def test_dead_zone_across_voltages_is_named_and_fitted():
    """Coulomb torque 4 mN m in the motor: w_ss = K (V - V0), V0 = Tc Ra / Kt = 0.76 V."""
    truth = MotorTruth(Ra=1.2, b=6.0e-5, Tc=0.004)
    out = _fit(_steps(truth, volts=(4.0, 8.0, 12.0), noise_rad_s=1.0))
    assert any("K depends on the voltage" in w for w in out["warnings"])
    V0 = truth.Tc * truth.Ra / truth.Kt
    assert out["V0"] == pytest.approx(V0, abs=3 * out["V0_stderr"] + 0.01)
    assert out["K"] == pytest.approx(truth.K, rel=0.01)
    assert [s["v_after_V"] for s in out["steps"]] == [4.0, 8.0, 12.0]


@pytest.mark.slow
def test_several_clean_steps_agree_and_give_per_step_values():
    out = _fit(_steps(BASE, volts=(6.0, 9.0), noise_rad_s=1.0))
    assert out["verdict"] == "good"
    assert out["voltage_check"]["V0"] == pytest.approx(0.0, abs=3 * out["voltage_check"]["V0_stderr"])
    for s in out["steps"]:
        assert abs(s["K"] - BASE.K) < 3 * s["K_stderr"]
        assert s["w_ss_rad_s"] == pytest.approx(s["K"] * s["v_after_V"])


def test_measured_ra_too_high_gives_negative_b_and_names_the_assumption():
    """An ohmmeter reading of three times the true Ra gives Kt = K J Ra / tau three times too large,
    so Kt^2/Ra exceeds J/tau (K Kt = 1.07 > 1): b < 0."""
    out = _fit(_steps(BASE, noise_rad_s=1.0), ra_measured=3 * BASE.Ra)
    assert out["b"] < 0
    assert any("b = " in w and "--ra-measured" in w for w in out["warnings"])


@pytest.mark.slow
def test_step_with_a_jump_and_no_lag_is_refused_as_pinned_tau():
    """tau far below one sample (0.4 ms at 25 Hz): a jump; tau pins at its bound and nothing is trusted."""
    truth = MotorTruth(J=6.5e-4 * 1e-4, Ra=1.2, b=6.0e-5)
    assert truth.tau < 1e-3
    with pytest.raises(UserError, match=r"tau = .* pinned at its bound .*no value of the fit can be trusted"):
        _fit(_steps(truth, noise_rad_s=1.0, duration_s=20.0))


@pytest.mark.slow
def test_outlier_samples_do_not_move_the_fit():
    """20 spikes of 30% of the speed: the robust first pass and the final fit stay within 1% of K."""
    out = _fit(_steps(BASE, noise_rad_s=1.0, outliers=20))
    assert out["K"] == pytest.approx(BASE.K, rel=0.01)
    assert out["tau"] == pytest.approx(BASE.tau, rel=0.02)


@pytest.mark.slow
def test_pulse_tachometer_is_read_as_one():
    """16 pulses per rev at 500 Hz: read as a tachometer, tau within 0.2% (as read raw it was 0.35% low)."""
    frame, meta = synth_motor_step(BASE, volts=6.0, rate_hz=500.0, duration_s=30.0, sensor="tach")
    out = _fit([from_frame(frame, meta, "tach.csv")])
    assert "pulse tachometer" in out["steps"][0]["sensor"]
    assert float(out["steps"][0]["sensor"].split()[2]) == pytest.approx(2 * math.pi / 16, rel=0.02)
    assert out["tau"] == pytest.approx(BASE.tau, rel=0.002)
    assert abs(out["tau"] - BASE.tau) < 3 * out["tau_stderr"]


@pytest.mark.parametrize("model,extra", [("electrical", "tau_e_ratio"), ("current_limit", "inv_accel")])
def test_a_second_order_term_a_first_order_motor_lacks_gets_no_stderr_of_zero(model, extra):
    # a noiseless first-order motor told to fit a second-order model: the extra term ends on its
    # bound, where a linearised stderr means nothing; it must be named, never reported as +- 0
    from pipeline.model.params import IdentifyMotor

    out = _fit(_steps(BASE, noise_rad_s=0.0), settings=IdentifyMotor(model=model))
    assert out["model"] == model
    assert out[f"{extra}_stderr"] is None
    assert out["verdict"] == "misfit" and any(extra in w and "bound" in w for w in out["warnings"])
    for cand in out["candidates"]:
        assert all(se is None or se > 0 for se in cand["stderr"].values()), cand["model"]
