"""The report's frame as a paper's: title page with the reproduced paper's citation, a
five-sentence abstract whose first sentence is the main finding, methods, discussion with
limitations, conclusions, references.

Every number comes from the computed results (``R``, :func:`pipeline.report.build.compute`);
the words change with them. Only the reproduced paper's own statements are typed in.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from pipeline.report import stats

PAPER = ("J. F. S. Trentin, S. da Silva, J. M. S. Ribeiro and H. Schaub, \"Inverted Pendulum Nonlinear "
         "Controllers Using Two Reaction Wheels: Design and Implementation,\" *IEEE Access*, vol. 8, "
         "pp. 74922-74932, 2020, doi:10.1109/ACCESS.2020.2988800")
TITLE = "Two-reaction-wheel pendulum: a reproduction of Trentin et al.'s nonlinear controllers on a virtual rig"
# the virtual rig's truth differs from the simulator's nominal model in these values (params.yaml
# virtual_rig.truth; a test holds the two together)
PERTURBED_KEYS = ("plant.mp", "friction.Cv", "friction.Cc", "motor.b", "sensor.noise_counts")
PERTURBED = "the rod's mass, the pivot's viscous and Coulomb friction, the wheels' bearing drag and the ADC noise"
LAW = {"smc": "SMC", "pd": "PD", "pid": "PID"}


def _pct_span(values: list[float]) -> str:
    lo, hi = min(values), max(values)
    return f"{100 * lo:+.0f}%" if abs(hi - lo) < 0.005 else f"{100 * lo:+.0f}% to {100 * hi:+.0f}%"


def title_page(R: Mapping[str, Any]) -> str:
    kind = R["kind_word"]
    data = (f"**All trials in this report come from the virtual rig {R['rig_id']}** (the simulator behind the "
            "rig's serial protocol and firmware), not from hardware; \"trial\" means virtual-rig trial."
            if kind == "virtual rig" else f"Trials from the hardware rig {R['rig_id']}.")
    return "\n".join([f"# {TITLE}", "", f"A reproduction of: {PAPER} \\[1\\].", "", data, "",
                      f"Parameters: {R['params_note']}.", ""])


def _law_pair(R, design: str, key: str, a: str, b: str) -> dict | None:
    return ((R["pairs"][design].get("published") or {}).get(f"{a}-{b}:{key}"))


def main_finding(R: Mapping[str, Any]) -> str:
    """The abstract's first sentence: the paper's ranking against ours, paired."""
    sim = _law_pair(R, "sim", "iae", "smc", "pd")
    tri = _law_pair(R, "trial", "iae", "smc", "pd")
    ov = (R["trial_m"].get("published") or {}).get("smc", {}).get("overshoot_deg")
    parts = []
    if sim and tri:
        holds = "holds" if sim["mean"] > 0 else "is reversed"
        sim_w = ("resolved" if sim["resolved"] else "not resolved")
        parts.append(f"With the paper's gains the SMC's lead over the PD in IAE {holds} in 32 simulated trials "
                     f"({sim['mean']:+.2f} deg s paired, {sim_w}) but is not resolved by the 3 virtual-rig trials "
                     f"({tri['mean']:+.2f} deg s, sign-flip p = {tri['p_flip']:.2f}; with 3 pairs no exact test "
                     f"goes below {tri['p_floor']:.2f})")
    if ov is not None:
        parts.append(f"the SMC overshoots by {ov:.1f} deg ({ov / R['quantum_deg']:.0f} ADC codes) where the paper "
                     "reports none")
    return ("; ".join(parts) + ".") if parts else "The pipeline ran without trials."


def abstract(R: Mapping[str, Any]) -> str:
    s = [main_finding(R)]
    idf = (R["found"] or {}).get("identification")
    s.append("We reproduce the paper's three laws (its SMC and nonlinear PD, and a PID with our gains, the paper "
             "giving none) on a virtual rig that runs our simulator's model with five perturbed values behind the "
             "rig's serial protocol"
             + (f", identify its friction and motor from a drop and a step test ({idf['within_3']} of {idf['n']} "
                "parameters within 3 standard errors of the truth)" if idf else "")
             + ", and compare laws and settings paired by seed and start.")
    st = {(r["kind"], r["step"], r["law"], r["metric"]): r for r in R["steps"]}
    est = [st[k]["mean"] / st[k]["before_mean"] for k in st if k[0] == "simulated trials"
           and k[1] == "+ tuned estimator" and k[3] == "rms_v" and st[k]["before_mean"]]
    gains = [st[k]["mean"] for k in st if k[0] == "simulated trials" and k[1] == "+ retuned gains" and k[3] == "iae"]
    rest = [st[k]["mean"] for k in st if k[0] == "simulated trials" and k[1] == "+ rest mode"
            and k[3] == "rms_v_after_recovery"]
    if est and gains and rest:
        s.append(f"Taken one at a time in simulated trials, the tuned estimator changes the RMS voltage by "
                 f"{_pct_span(est)}, the retuned gains change IAE by {min(gains):+.2f} to {max(gains):+.2f} deg s, "
                 f"and the rest mode changes the voltage after recovery by {min(rest):+.2f} to {max(rest):+.2f} V.")
    ag = R["agree"]
    if ag:
        from pipeline.report.loaders import SET_SHORT

        d = sum(a["differs"] for a in ag.values())
        f = sum(a["family"] for a in ag.values())
        a0 = next(iter(ag.values()))
        where = [f"{SET_SHORT[name]}: " + ", ".join(f"{LAW[r['law']]} {r['group']}" for r in a["rows"] if r["differs"])
                 for name, a in ag.items() if a["differs"]]
        s.append(f"At the same start angle (the trials start higher, {a0['trial_start_mean_deg']:.2f} against "
                 f"{a0['sim_start_mean_deg']:.2f} deg on average) the simulation and the trials differ in {d} of "
                 f"{f} law and metric groups after Holm's adjustment"
                 + (f" ({'; '.join(where)})" if where else ", where an unpaired comparison saw a bias") + ".")
    s.append("Because the virtual rig runs the simulator's own equations, these results test the pipeline, the "
             "quantisation and the statistics, not the physics: the paper's hardware claims need hardware "
             "trials" + (f", and {R['power_smc_pd']} pairs would detect its SMC-PD difference in IAE"
                         if R.get("power_smc_pd") else "") + ".")
    return "\n".join(["## Abstract", "", " ".join(s), ""])


def _trial_sets_words(R: Mapping[str, Any]) -> str:
    from pipeline.report.loaders import SET_SHORT

    named = [SET_SHORT[n] for n in R.get("trial_sets") or []]
    if not named:
        return "no set ran as trials"
    sim_only = [SET_SHORT[n] for n in R.get("as_trial_sets") or [] if n not in (R.get("trial_sets") or [])]
    return ("as 3 trials per law (seeds 1-3, the same held start codes) run the sets " + "; ".join(named)
            + (f" (not as trials: {'; '.join(sim_only)})" if sim_only else ""))


def _draws_words(d: Mapping[str, Any]) -> str:
    if not d:
        return "draws of the identified uncertainty"
    th, nz = d.get("theta0_range_deg") or ["?", "?"], d.get("noise_counts_range") or ["?", "?"]
    return (f"{d.get('n')} validation draws of the identified uncertainty (start {th[0]:g}-{th[1]:g} deg, both "
            f"signs; ADC noise {nz[0]:g}-{nz[1]:g} codes)")


def methods(R: Mapping[str, Any], cost_formula: str) -> str:
    v = R["values"]
    q = R["quantum_deg"]
    n_as = R.get("n_as_trial")
    lines = [
        "## Methods", "",
        f"**Virtual rig.** The rig's firmware and serial protocol run against our simulator (Lagrange model, "
        f"eq. 1 with the spin inertias; docs/model.md sections 1-8) whose truth differs from the nominal model in "
        f"{PERTURBED}. The angle is read by a {v['sensor.pot_turns']:g}-turn potentiometer on a "
        f"{v['sensor.adc_bits']:g}-bit ADC ({q:.3f} deg per code, upright at a code's centre) at "
        f"{v['control.rate_hz']:g} Hz; the voltages are PWM at 12 V. An operator holds the rod at "
        f"{R['hold_deg']:g} ± {R['jitter_deg']:g} deg (1 sigma) and lets go; a trial lasts {v['sim.duration']:g} s.",
        "",
        "**Laws and allocation.** The paper's nonlinear PD (eq. 15; kp 15, kd 15) and SMC (eq. 32; η 10, γ 2; its "
        f"boundary layer, unpublished, Δ {v['control.smc.delta']:g} rad/s), and the baseline PID of its ref. [13] "
        f"with our gains (kp {v['control.pid.kp']:g}, ki {v['control.pid.ki']:g}, kd {v['control.pid.kd']:g}); "
        "the errata of eqs. 1, 25-34 corrected (appendix). The rod torque is split equally between the wheels "
        "(equal-torque allocation), so both motors get the same voltage up to the wheels' back-EMF.",
        "",
        "**Estimator.** The paper differentiates the angle (raw finite differences: 0 rad/s while the angle stays "
        "on one code). Ours is a model-aided Kalman filter whose noise intensities are identified from the drop "
        "test and, with the gains, tuned.",
        "",
        f"**Sets, one change at a time.** Paper gains with raw finite differences (as the paper's rig); + the "
        "tuned estimator (the SMC's boundary layer tuned with it); + the retuned gains (rest mode off); + the "
        "rest mode (motors off while the angle reads the upright code: the retuned set as tuned). Each set runs "
        f"as {n_as or 32} simulated trials scored as trials are (the same seeds and starts for every law and "
        "set); " + _trial_sets_words(R) + ".",
        "",
        "**Tuning.** Gains and estimator are tuned on the identified model with the rig's sensing, minimising a "
        f"cost over {_draws_words(R.get('tune_draws') or {})}, "
        f"then the gentlest setting within one Monte Carlo standard error is kept (docs/model.md section 5.1): "
        f"{cost_formula}. Its terms, units and weights, and every cost with its terms, are in the appendix.",
        "",
        "**Statistics.** Laws and sets are compared by paired differences (same seed and start), with "
        f"{100 * stats.CONFIDENCE:.0f}% t intervals (n − 1 df), the paired t test and the sign-flip permutation "
        f"test (exact over all 2^n sign patterns for n ≤ {stats.EXACT_MAX_N}); a difference is resolved when both "
        f"give p < {stats.ALPHA:g}. Sample sizes for a stated effect use the noncentral t at power "
        f"{stats.POWER:g}. Simulation and trials are compared at the same start (a straight line in the start "
        "angle as the ADC reads it, fitted to the simulated runs), one metric per group (IAE for the angle "
        "error, the mean of the two motors' RMS voltages), Holm-adjusted per set. Indices are in deg and s "
        "(IAE deg s, ITAE deg s²), on the measured angle for trials.", ""]
    return "\n".join(lines)


def discussion(R: Mapping[str, Any]) -> str:
    lines = ["## Discussion and limitations", "",
             "1. *An in-model test.* The virtual rig runs the simulator's own equations with five perturbed values "
             f"({PERTURBED}). Agreement of simulation and trials is therefore expected by construction up to "
             "those values and the rig's quantisation, timing and noise; it checks the protocol, the firmware "
             "port, the identification and the statistics, not whether the model describes a real pendulum "
             "(unmodelled flexibility, backlash, motor nonlinearity, sensor drift are absent by design).",
             f"2. *Three trials per law.* With 3 pairs no exact test can reach p < {stats.ALPHA:g} (the floor is "
             f"0.25); the t intervals at 2 df assume normal differences. The 32 simulated pairs resolve what the "
             "model predicts, not what a rig does.",
             "3. *Allocation.* Equal-torque allocation gives both motors the same command, so the paper's "
             "difference between V_alpha and V_beta (Table 2) cannot appear here.",
             "4. *Our PID gains.* The paper publishes none; its PID rows are compared with ours (30, 1, 2) and "
             "named so in every table.",
             "5. *Sets not re-tuned.* The rest-off set runs the gains tuned with the rest mode on; the paper-gains "
             "set with the tuned estimator has the SMC's boundary layer tuned with it (the paper gives no value).",
             "6. *Quantisation.* The overshoot, the sliding variable and the settling are bounded below by one ADC "
             f"code ({R['quantum_deg']:.2f} deg): claims finer than a code are not testable on this sensor.", ""]
    return "\n".join(lines)


def conclusions(R: Mapping[str, Any], claims_rows: list[dict[str, str]]) -> str:
    lines = ["## Conclusions", ""]
    for i, c in enumerate(claims_rows, 1):
        lines.append(f"{i}. *{c['claim']}* (paper: {c['paper']}): **{c['verdict']}**.")
    st = {(r["kind"], r["step"], r["law"], r["metric"]): r for r in R["steps"]}
    worse = [k[2] for k, r in st.items() if k[0] == "simulated trials" and k[1] == "+ retuned gains"
             and k[3] == "itae" and r["resolved"] and r["mean"] > 0]
    better = [k[2] for k, r in st.items() if k[0] == "simulated trials" and k[1] == "+ retuned gains"
              and k[3] == "itae" and r["resolved"] and r["mean"] < 0]
    n = len(claims_rows)
    if st:
        n += 1
        lines.append(f"{n}. *What retuning buys.* In simulated trials the retuned gains lower "
                     f"ITAE for {len(better)} of 3 laws ({', '.join(LAW[x] for x in better) or 'none'}) and raise "
                     f"it for {len(worse)} ({', '.join(LAW[x] for x in worse) or 'none'}), resolved, paired (the "
                     "gains were tuned with the rest mode on: this step runs them without it); the voltage after "
                     "recovery falls with the rest mode (table \"What each change bought\").")
    ag = R.get("agree") or {}
    if ag:
        from pipeline.report.loaders import SET_SHORT

        n += 1
        d = {SET_SHORT[name]: a["differs"] for name, a in ag.items()}
        lines.append(f"{n}. *Does the model predict the rig?* At the same start the trials and the simulation differ "
                     f"in {sum(d.values())} of {sum(a['family'] for a in ag.values())} law and metric groups ("
                     + "; ".join(f"{k}: {v}" for k, v in d.items()) + "); on a virtual rig that runs the same "
                     "model this is a test of the pipeline, not of the model (Discussion, 1).")
    idf = (R["found"] or {}).get("identification")
    if idf:
        lines.append(f"{n + 1}. *Identification.* {idf['within_3']} of {idf['n']} parameters are within 3 "
                     "standard errors of the virtual rig's truth.")
    lines.append("")
    return "\n".join(lines)


def references() -> str:
    return "\n".join(["## References", "", f"\\[1\\] {PAPER}.", ""])


def finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)
