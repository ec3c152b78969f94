"""Tables that say what the paper leaves open and what our terms mean.

* :func:`unpublished_parameters`: every value the results depend on that the
  paper does not publish, with the value used (read from the parameters).
* :func:`cost_terms`: the tuning cost's terms with definitions and units.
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


COST_TERMS = {
    "itae_mean": ("mean ITAE over the draws", "deg s²"),
    "itae_tail": ("mean of the worst 10 % of the draws' ITAE (CVaR)", "deg s²"),
    "itae_worst": ("largest ITAE over the draws (reported, not weighted)", "deg s²"),
    "rms_v_mean": ("mean over the draws of (RMS(V_alpha) + RMS(V_beta)) / 2", "V"),
    "fell_fraction": ("share of draws whose rod passes 90 deg (its ITAE counted as fall_itae)", "-"),
    "chatter": ("mean over the draws of max(0, share of control periods at ±12 V − sat_tol)", "-"),
    "iae_mean": ("mean IAE over the draws (reported, not weighted)", "deg s"),
    "robust_itae": ("w_mean itae_mean + w_tail itae_tail", "deg s²"),
    "cost": ("J = robust_itae + w_v rms_v_mean + w_fall fell_fraction + w_chatter chatter + the after-recovery "
             "terms", "deg s²"),
    "standard_error": ("the cost's Monte Carlo standard error (the spread of its replicates)", "deg s²"),
}
WEIGHT_UNITS = {"itae_mean": "-", "itae_tail": "-", "rms_v": "deg s²/V", "fall": "deg s²", "fall_itae": "deg s²",
                "chatter": "deg s²", "sat_tol": "-"}
ESTIMATOR_TERMS = {
    "bias_psd": ("model-aided estimator: random-walk disturbance acceleration, power spectral density", "rad²/s⁵"),
    "edge_var_ratio": ("variance of the update when the angle leaves its ADC code, over step²/12", "-"),
    "jerk_psd": ("kinematic estimator: white jerk, power spectral density", "rad²/s⁵"),
    "accel_psd": ("model-aided estimator: white acceleration on the rate", "rad²/s³"),
}


def cost_terms(cost_keys: list[str], weights: Mapping[str, float], tuned_keys: list[str]) -> list[dict[str, str]]:
    """Definitions and units of every term in the tuning table (unknown terms say so)."""
    rows = []
    for k in cost_keys:
        what, unit = COST_TERMS.get(k, ("a term of the tuning stage's cost (not described here)", "?"))
        rows.append({"term": k, "definition": what, "unit": unit})
    for k, v in weights.items():
        rows.append({"term": f"weight {k}", "definition": f"= {v:g}", "unit": WEIGHT_UNITS.get(k, "?")})
    for k in tuned_keys:
        name = k.split(".")[-1]
        if name in ESTIMATOR_TERMS:
            what, unit = ESTIMATOR_TERMS[name]
            rows.append({"term": name, "definition": what + " (tuned with the gains)", "unit": unit})
    return rows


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
