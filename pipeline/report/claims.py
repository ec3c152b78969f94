"""The paper's claims, one by one: its statement, ours, whether they agree, and why not.

Each claim is judged on the set that stands for the paper's rig (its gains, raw finite
differences; the PID with our gains, the paper publishing none) and, for orderings, on the
paired comparisons (:mod:`pipeline.report.paired`): the 3 trials and the 32 simulated trials.
A claim is "not resolved" when neither design resolves it (both tests, :data:`stats.ALPHA`).
Numbers only come from the stage outputs; the "why" names a cause the data here show.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from pipeline.report import stats
from pipeline.report.tables import PUBLISHED

LAW_WORD = {"smc": "SMC", "pd": "PD", "pid": "PID (our gains)"}
SAT_FRAC_V = 0.98      # |V| at or above 98 % of the 12-V supply counts as saturated (one PWM count is 0.4 %)
PUSH_S = 0.5           # the first push: the share of it at the supply limit
MAGNITUDE = 1.5        # a ratio to the paper's index within 1.5 x either way: the same magnitude (its start is inferred)


def first_upright_s(df, quantum_rad: float) -> float:
    """First time the measured angle reads the upright code (|theta| below half a code) [s]."""
    t, th = df["t_s"].to_numpy(), np.abs(df["theta_rad"].to_numpy())
    hit = np.flatnonzero(th < 0.5 * quantum_rad)
    return float(t[hit[0]] - t[0]) if hit.size else float("nan")


def saturated_share(df, v_max: float = 12.0, window_s: float = PUSH_S) -> float:
    """Share of the first ``window_s`` with either motor at the supply limit."""
    t = df["t_s"].to_numpy() - df["t_s"].to_numpy()[0]
    v = np.maximum(np.abs(df["v_alpha_V"].to_numpy()), np.abs(df["v_beta_V"].to_numpy()))
    first = t < window_s
    return float(np.mean(v[first] >= SAT_FRAC_V * v_max)) if first.any() else float("nan")


def _step(tp: Mapping[str, Any], sp: Mapping[str, Any], a: str, b: str, key: str) -> tuple[str, str] | None:
    """One step of the paper's order (``a`` better than ``b`` on ``key``): the numbers and a verdict.

    Agrees or differs when a design resolves it (the trials first, then the simulated trials), else
    not resolved.
    """
    t, s = tp.get(f"{a}-{b}:{key}"), sp.get(f"{a}-{b}:{key}")
    if t is None and s is None:
        return None
    words = []
    for name, c in (("trials", t), ("simulated trials", s)):
        if c is not None:
            words.append(f"{name} {c['mean']:+.2f} [{c['ci_low']:+.2f}, {c['ci_high']:+.2f}] (n {c['n']}, t p "
                         f"{c['p_t']:.2g}, sign-flip p {c['p_flip']:.2g})")
    decided = next((c for c in (t, s) if c is not None and c["resolved"]), None)
    where = "" if decided is None else (" (trials)" if decided is t else " (simulated trials)")
    verdict = ("not resolved" if decided is None else ("agrees" if decided["mean"] > 0 else "differs") + where)
    return f"{LAW_WORD[b]} − {LAW_WORD[a]}: " + "; ".join(words), f"{LAW_WORD[a]} < {LAW_WORD[b]}: {verdict}"


def _magnitudes(base: Mapping) -> list[dict[str, str]]:
    r = {k: [base[law][k] / PUBLISHED[law][k] for law in base] for k in ("iae", "itae")}
    near = {k: all(1 / MAGNITUDE <= x <= MAGNITUDE for x in v) for k, v in r.items()}
    return [{"claim": "Table 1, magnitudes", "paper": "IAE 3.21-3.69 deg s, ITAE 2.13-3.29 deg s²",
             "ours": f"IAE {min(r['iae']):.2f}-{max(r['iae']):.2f} x the paper's, ITAE "
                     f"{min(r['itae']):.2f}-{max(r['itae']):.2f} x",
             "verdict": ("agrees" if all(near.values()) else
                         "; ".join(f"{k.upper()} {'agrees' if v else 'differs'}" for k, v in near.items())),
             "why": f"within {MAGNITUDE:g} x either way counts as agreeing: the paper's initial angle and "
                    "index units are inferred (5 deg; deg, s), and a trial's ITAE misses the residual "
                    "inside the upright code"}]


def _orders(tp: Mapping, sp: Mapping, ideal: Mapping) -> list[dict[str, str]]:
    rows = []
    for key, label in (("iae", "IAE"), ("itae", "ITAE")):
        steps = [x for x in (_step(tp, sp, "smc", "pd", key), _step(tp, sp, "pd", "pid", key)) if x]
        if not steps:
            continue
        ideal_words = ""
        if all(law in ideal for law in ("smc", "pd", "pid")):
            order = sorted(("smc", "pd", "pid"), key=lambda law: ideal[law][key])
            ideal_words = (". Ideal sensing, one run each: " + ", ".join(f"{LAW_WORD[x]} {ideal[x][key]:.2f}"
                                                                         for x in order) + " (best first)")
        rows.append({"claim": f"Table 1, order in {label}", "paper": "SMC < PD < PID",
                     "ours": "; ".join(w for w, _ in steps) + ideal_words,
                     "verdict": "; ".join(v for _, v in steps),
                     "why": "with 3 pairs no exact test goes below p = 2/2³ = 0.25, so only the 32 simulated "
                            "pairs can resolve a step, and they are the model's answer, not the rig's"})
    return rows


def _table2(base: Mapping) -> list[dict[str, str]]:
    va = {law: base[law]["rms_v_alpha"] for law in base}
    hi_p = max(PUBLISHED, key=lambda k: PUBLISHED[k]["rms_v_alpha"])
    lo_p = min(PUBLISHED, key=lambda k: PUBLISHED[k]["rms_v_alpha"])
    hi, lo = max(va, key=va.get), min(va, key=va.get)
    asym = max(abs(base[law]["rms_v_alpha"] - base[law]["rms_v_beta"]) for law in base)
    gap = [PUBLISHED[law]["rms_v_alpha"] - PUBLISHED[law]["rms_v_beta"] for law in PUBLISHED]
    return [{"claim": "Table 2, order of RMS(V_alpha)",
             "paper": f"{LAW_WORD[hi_p]} highest, {LAW_WORD[lo_p]} lowest; V_alpha {min(gap):.2f}-"
                      f"{max(gap):.2f} V above V_beta",
             "ours": f"{LAW_WORD[hi]} highest ({va[hi]:.2f} V), {LAW_WORD[lo]} lowest ({va[lo]:.2f} V); "
                     f"|V_alpha − V_beta| at most {asym:.2f} V",
             "verdict": "agrees" if (hi, lo) == (hi_p, lo_p) else "differs",
             "why": "equal-torque allocation drives both motors alike, so no wheel's voltage can stand "
                    "out; the raw finite difference's relay at each code change sets every law's RMS"}]


def _time_to_upright(base: Mapping, recs: Mapping, quantum_deg: float) -> list[dict[str, str]]:
    q = math.radians(quantum_deg)
    up = {law: float(np.nanmean([first_upright_s(df, q) for df in frames])) for law, frames in recs.items()}
    settle = {law: base[law].get("settle_time_band", math.nan) for law in recs}
    sat = {law: float(np.nanmean([saturated_share(df) for df in frames])) for law, frames in recs.items()}
    smc_ok = settle.get("smc", math.inf) < 3.0
    others_ok = all(abs(v - 5.0) <= 1.0 for k, v in settle.items() if k != "smc")
    return [{"claim": "Fig. 5, time to upright", "paper": "SMC < 3 s; PD and PID about 5 s",
             "ours": "settled (the last exit from the settling band): "
                     + ", ".join(f"{LAW_WORD[k]} {v:.2f} s" for k, v in settle.items())
                     + "; first reading of the upright code: "
                     + ", ".join(f"{LAW_WORD[k]} {v:.2f} s" for k, v in up.items()),
             "verdict": ("agrees" if smc_ok and others_ok else
                         "agrees for the SMC; PD and PID faster than the paper's" if smc_ok else "differs"),
             "why": "every law pushes at the supply limit at first ("
                    + ", ".join(f"{LAW_WORD[k]} {100 * v:.0f}%" for k, v in sat.items())
                    + f" of the first {PUSH_S:g} s at ±12 V), so the motors set the first crossing; "
                    "what follows is the relay at the codes next to upright"}]


def _overshoot(ov: Mapping[str, float], ideal: Mapping, quantum_deg: float) -> list[dict[str, str]]:
    return [{"claim": "Fig. 5, overshoot", "paper": "SMC none; PD smaller than PID",
             "ours": ", ".join(f"{LAW_WORD[k]} {v:.2f} deg = {v / quantum_deg:.1f} codes" for k, v in ov.items())
                     + "; ideal sensing: " + ", ".join(f"{LAW_WORD[k]} {m['overshoot_deg']:.2f} deg"
                                                       for k, m in ideal.items()),
             "verdict": "differs" if ov.get("smc", 0) > 0.5 * quantum_deg else "agrees",
             "why": f"quantisation: the raw finite difference reads 0 rad/s while the angle stays on one "
                    f"{quantum_deg:.2f}-deg code, so each law brakes a code late; with ideal sensing "
                    "the same gains do not overshoot"}]


def _sliding(sl: Mapping[str, float]) -> list[dict[str, str]]:
    d = sl["delta_rad_s"]
    return [{"claim": "Fig. 8, reaching and sliding", "paper": "σ reaches 0 at about 2 s and stays there (slides)",
             "ours": f"offline smoothed rate: inside the layer ±{d:g} rad/s for good from "
                     f"{sl['reach_s_smoothed']:.2f} s, "
                     f"{100 * sl['inside_layer_frac_smoothed']:.0f}% of the time after {sl['after_s']:g} s, "
                     f"RMS σ {sl['rms_sigma_smoothed_rad_s'] / d:.2f} Δ; the rig's own estimate: RMS σ "
                     f"{sl['rms_sigma_rad_s'] / d:.1f} Δ, exactly 0 in {100 * sl['sigma_zero_frac']:.0f}% of "
                     "the periods",
             "verdict": "agrees" if sl["rms_sigma_smoothed_rad_s"] <= d else "differs",
             "why": "judged on the smoothed rate: the rig's σ is 0 only while the angle sits on one code "
                    "(a quantised zero, not sliding), and jumps by a code's rate at each change"}]


def claims(*, trial_m: Mapping, sim_m: Mapping, trial_pairs: Mapping, sim_pairs: Mapping, sliding: Mapping,
           trials: Mapping, quantum_deg: float) -> list[dict[str, str]]:
    """The claims' rows (``claim``, ``paper``, ``ours``, ``verdict``, ``why``), in the paper's order;
    nothing typed in but the paper's own statements."""
    base = trial_m.get("published") or {}
    ideal = sim_m.get("ideal") or {}
    rows = _magnitudes(base) if base else []
    rows += _orders(trial_pairs.get("published") or {}, sim_pairs.get("published") or {}, ideal)
    if base:
        rows += _table2(base)
    recs = (trials.get("published").recordings if trials.get("published") else {}) or {}
    if recs and base:
        rows += _time_to_upright(base, recs, quantum_deg)
    ov = {law: m["overshoot_deg"] for law, m in base.items() if m.get("overshoot_deg") is not None}
    if ov:
        rows += _overshoot(ov, ideal, quantum_deg)
    sl = sliding.get("published")
    if sl and "rms_sigma_smoothed_rad_s" in sl:
        rows += _sliding(sl)
    return rows
