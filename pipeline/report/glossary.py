"""Tables that say what the paper leaves open and what our terms mean.

* :func:`unpublished_parameters`: every value the results depend on that the
  paper does not publish, with the value used (read from the parameters).
* :func:`errata_table`: the paper's errata (equation, printed, correct, effect),
  the effect's numbers from the errata evidence.
"""

from __future__ import annotations

import math
from typing import Any, Mapping



def _row(name: str, value: str, why: str) -> dict[str, str]:
    return {"parameter": name, "value used": value, "note": why}


def unpublished_parameters(v: Mapping[str, Any], op: Mapping[str, Any],
                           trial: Mapping[str, Any]) -> list[dict[str, str]]:
    """What the paper does not state, as this report uses it.

    ``v``: the quoted parameter values by dotted name; ``op``: the virtual rig's
    operator; ``trial``: ``rig.trial`` (all from ``rwp model evidence``).
    """
    return [
        _row("SMC boundary layer Δ", f"{v['control.smc.delta']:g} rad/s", "eq. 31 names it, no value"),
        _row("PID gains kp, ki, kd", f"{v['control.pid.kp']:g}, {v['control.pid.ki']:g}, {v['control.pid.kd']:g}",
             "the baseline of the paper's ref. [13]; ours (docs/model.md section 5)"),
        _row("PID anti-windup clamp", f"{v['control.pid.integ_max']:g} rad s", "ours"),
        _row("controller rate", f"{v['control.rate_hz']:g} Hz", "not stated"),
        _row("rate estimate (paper-gain sets)",
             "raw finite differences" if v["control.estimator"] == "fd" else v["control.estimator"],
             "the paper differentiates the pot's angle (section V)"),
        _row("rod acceleration in the laws", v["control.thdd"], "docs/model.md section 5"),
        _row("torque allocation", v["control.allocation"], "docs/model.md section 6"),
        _row("potentiometer turns, ADC", f"{v['sensor.pot_turns']:g} turns, {v['sensor.adc_bits']} bit "
             f"({math.degrees(v['sensor.rad_per_count']):.3f} deg per code)", "model 533 comes in 3, 5, 10 turns"),
        _row("upright on the ADC grid", f"code {v['sensor.upright_counts']:g}", "a code's centre (.0) or edge (.5)"),
        _row("initial angle", f"{v['sim.theta0_deg']:g} deg (trials: held at "
             f"{op.get('trial_hold_deg', trial.get('hold_deg', '?'))} "
             f"± {op.get('jitter_deg', '?')} deg)", "inferred from Table 1 (docs/model.md section 8)"),
        _row("index units", "deg, s (IAE deg s, ITAE deg s²)", "inferred (docs/model.md section 8)"),
        _row("record length", f"{v['sim.duration']:g} s", "stated for RMS only"),
    ]


ESTIMATOR_TERMS = {
    "bias_psd": ("model-aided estimator: random-walk disturbance acceleration, power spectral density", "rad²/s⁵"),
    "edge_var_ratio": ("variance of the update when the angle leaves its ADC code, over step²/12", "-"),
    "jerk_psd": ("kinematic estimator: white jerk, power spectral density", "rad²/s⁵"),
    "accel_psd": ("model-aided estimator: white acceleration on the rate", "rad²/s³"),
}


def errata_table(ev: Mapping[str, Mapping[str, float]]) -> list[dict[str, str]]:
    """The paper's errata: equation, as printed, as it should read, what it changes."""
    ratio = ev["paper_over_lagrange_torque"]["ratio"]
    drift = ev["paper"]["momentum_drift_rel"]
    return [
        {"equation": "1, 9", "printed": "I^O_zw1 α̈ + I^O_zw2 β̈", "correct": "J1 α̈ + J2 β̈ (spin inertias)",
         "effect": f"motors act {ratio:.1f}x stronger; angular momentum drifts by {drift:.1f}x the wheels' own"},
        {"equation": "25, 27, 32", "printed": "+ T_fr / I_eq", "correct": "− T_fr / I_eq (as eq. 34)",
         "effect": "friction doubled instead of compensated"},
        {"equation": "34", "printed": "γ θ̇", "correct": "γ ė", "effect": "equal only when θ̇_d = 0"},
        {"equation": "18-20", "printed": "δθ̈ = −k_p δθ", "correct": "δθ̈ = −(k_p / I_eq) δθ",
         "effect": "scale of the stability proof only"},
        {"equation": "13-15", "printed": "I_zew", "correct": "I_zw", "effect": "typo"},
        {"equation": "section II", "printed": "K in V s/rad; Kt in V s/rad, Kv in N m/A",
         "correct": "K in rad/(V s); Kt in N m/A, Kv in V s/rad", "effect": "units only (same numbers in SI)"},
    ]
