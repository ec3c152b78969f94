"""The firmware's voltage law (pipeline/control/voltage.py): torque to volts, clamp, PWM counts."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.control.voltage import round_half_away, torque_to_volts, volts_to_pwm

V_MAX, PWM_MAX = 12.0, 255.0     # a 12 V supply on the Uno's 8-bit PWM


def test_torque_to_volts_is_ra_over_kt_and_the_full_law_adds_the_back_emf():
    ra_over_kt, kv, w = 2.5 / 0.02, 0.02, 40.0        # ohm / (N m/A), V s/rad, rad/s
    assert torque_to_volts(0.01, ra_over_kt, kv, w, False) == pytest.approx(0.01 * ra_over_kt, rel=1e-15)
    assert torque_to_volts(0.01, ra_over_kt, kv, w, True) == pytest.approx(0.01 * ra_over_kt + kv * w, rel=1e-15)


@pytest.mark.parametrize("x, rounded", [(0.5, 1.0), (-0.5, -1.0), (1.5, 2.0), (-2.5, -3.0),
                                        (2.4999, 2.0), (-2.4999, -2.0), (0.0, 0.0)])
def test_halves_round_away_from_zero_as_the_firmware_does(x, rounded):
    assert round_half_away(x) == rounded


def test_pwm_is_clamped_to_the_supply_and_applies_what_its_count_gives():
    assert volts_to_pwm(30.0, V_MAX, PWM_MAX, True) == (PWM_MAX, V_MAX)
    assert volts_to_pwm(-30.0, V_MAX, PWM_MAX, True) == (-PWM_MAX, -V_MAX)
    step = V_MAX / PWM_MAX                            # one PWM count [V]
    for v in np.linspace(-V_MAX, V_MAX, 97):
        pwm, applied = volts_to_pwm(float(v), V_MAX, PWM_MAX, True)
        assert pwm == int(pwm) and abs(pwm) <= PWM_MAX
        assert applied == pytest.approx(pwm * step, rel=1e-15)
        assert abs(applied - v) <= step / 2 + 1e-12     # quantisation: at most half a count off


def test_without_quantisation_the_clamped_voltage_passes_through():
    pwm, applied = volts_to_pwm(3.3, V_MAX, PWM_MAX, False)
    assert applied == 3.3 and pwm == pytest.approx(3.3 * PWM_MAX / V_MAX, rel=1e-15)
