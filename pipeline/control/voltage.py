"""From motor torque to PWM: the firmware's voltage law, clamp and quantisation."""

from __future__ import annotations

import math

from pipeline._jitcache import kernel


@kernel
def torque_to_volts(torque: float, ra_over_kt: float, kv: float, speed: float, full: bool) -> float:
    """``V = T Ra / Kt`` (paper eqs. 36-37, the firmware's); ``full`` adds ``Kv w`` (eqs. 6-7)."""
    v = torque * ra_over_kt
    if full:
        v += kv * speed
    return v


@kernel
def round_half_away(x: float) -> float:
    """Round to the nearest integer, halves away from zero (as the firmware does)."""
    return math.floor(x + 0.5) if x >= 0.0 else -math.floor(-x + 0.5)


@kernel
def volts_to_pwm(v: float, v_max: float, pwm_max: float, quantise: bool) -> tuple[float, float]:
    """Clamp to ``+-v_max`` and quantise: returns ``(pwm, applied volts)``.

    ``pwm`` is a signed count in ``[-pwm_max, pwm_max]`` (the sign drives the
    direction relay); ``V = v_max pwm / pwm_max``. Without quantisation the
    clamped voltage passes through and ``pwm`` is its real-valued count.
    """
    if v > v_max:
        v = v_max
    elif v < -v_max:
        v = -v_max
    if not quantise:
        return v * pwm_max / v_max, v
    pwm = round_half_away(v * pwm_max / v_max)
    return pwm, pwm * v_max / pwm_max
