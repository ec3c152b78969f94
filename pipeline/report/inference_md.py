"""The report's inferential sections as Markdown: the paper's claims, the laws compared in pairs,
what each change bought, simulation against the trials at the same start, the tuning cost.

Each takes what :mod:`pipeline.report.paired`, :mod:`pipeline.report.claims` and
:mod:`pipeline.report.cost` computed and writes its table (CSV, Markdown, LaTeX) with
:func:`pipeline.report.tables.write_frame`; a table too long for the paper goes to
``tables/`` whole and into the text trimmed, saying so.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import pandas as pd

from pipeline.report import cost as cost_mod
from pipeline.report import stats
from pipeline.report.loaders import SET_SHORT
from pipeline.report.tables import ROW_NAME, write_frame

LAW = {"smc": "SMC", "pd": "PD", "pid": "PID (our gains)"}
SHOWN_SETS = ("published", "tuned")   # the laws' pairs the text shows: the paper's rig and ours as tuned


def _ci(c: Mapping[str, Any], digits: int = 2) -> str:
    return f"{c['mean']:+.{digits}f} [{c['ci_low']:+.{digits}f}, {c['ci_high']:+.{digits}f}]"


def claims_section(rows: list[dict[str, str]], tab_dir: Path) -> str:
    if not rows:
        return ""
    md = write_frame(pd.DataFrame(rows), "The paper's claims one by one: its statement, ours (paper gains, raw "
                     "finite differences, as the paper's rig; the PID with our gains), and why they differ",
                     tab_dir, "paper_claims")
    return "\n".join(["### The paper's claims, one by one", "", md, ""])


def laws_section(trial_pairs: Mapping, sim_pairs: Mapping, power_rows: list[dict], tab_dir: Path) -> str:
    """The laws compared in pairs (trials and simulated trials), and the pairs a hardware test needs."""
    rows = []
    for design, by_set in (("trials", trial_pairs), ("simulated trials", sim_pairs)):
        for name, pairs in by_set.items():
            for k, c in pairs.items():
                ab, key = k.split(":")
                a, b = ab.split("-")
                rows.append({"design": design, "set": SET_SHORT[name], "index": key.upper(),
                             "difference": f"{LAW[b]} − {LAW[a]}", "n": c["n"], "mean [95% CI]": _ci(c),
                             "df": c["df"], "t": c["t"], "p (t)": c["p_t"], "p (sign-flip)": c["p_flip"],
                             "resolved": "yes" if c["resolved"] else "no", "_pair": ab})
    if not rows:
        return ""
    df = pd.DataFrame(rows)
    write_frame(df.drop(columns="_pair"), "Every pair of laws, paired by seed and start", tab_dir, "paired_laws_all")
    shown = df[(df["_pair"] != "smc-pid") & df["set"].isin([SET_SHORT[n] for n in SHOWN_SETS])].drop(columns="_pair")
    caption = (f"The laws in pairs: worse − better in the paper's order (a positive mean: the paper's order holds), "
               f"paired by seed and start, {100 * stats.CONFIDENCE:.0f}% t interval with n − 1 df, two-sided "
               f"paired t and sign-flip tests (exact over 2^n sign patterns up to n = {stats.EXACT_MAX_N}); "
               f"resolved when both p < {stats.ALPHA:g}. Neighbours, two sets (every pair and set: tables/paired_laws_all.csv)")
    md = write_frame(shown, caption, tab_dir, "paired_laws")
    lines = ["### The laws compared in pairs", "",
             "Repeat *i* of every law and set runs with seed *i* from the same held start code (trials), and run "
             "*i* of the simulated trials with the same seed and start angle for every law and set: the "
             f"comparisons are of paired differences. With n = 3 pairs the exact sign-flip test cannot go below "
             f"p = 0.25; it needs n ≥ {stats.pairs_for_exact()} pairs to reach p < {stats.ALPHA:g} at all.", "", md]
    if power_rows:
        pw = [{"difference": f"{LAW[r['worse']]} − {LAW[r['better']]}", "index": r["label"],
               "paper's difference": r["effect"], "sd of paired differences (32 simulated pairs)": r["sd"],
               "pairs needed": str(r["pairs_needed"]) if r["pairs_needed"] else "-"} for r in power_rows]
        lines += ["", write_frame(pd.DataFrame(pw), f"Pairs a paired t test (two-sided, {stats.ALPHA:g}) needs to "
                                  f"detect the paper's own Table 1 difference with power {stats.POWER:g}, at the "
                                  "spread of the paired differences in 32 simulated trials (paper gains, raw "
                                  "finite differences), not at the spread of 3 trials", tab_dir, "paired_power")]
    return "\n".join(lines + [""])


STEP_SHOWN = ("iae", "rms_v", "rms_v_after_recovery", "relay_switches_per_s")


def steps_section(step_rows: list[dict], tab_dir: Path) -> str:
    """What each change bought: per step and law, the paired change of each metric."""
    if not step_rows:
        return ""
    full = pd.DataFrame([{"design": r["kind"], "step": f"{SET_SHORT[r['before']]} → {SET_SHORT[r['after']]}",
                          "law": LAW[r["law"]], "metric": f"{r['label']} [{r['unit']}]", "before": r["before_mean"],
                          "n": r["n"], "change [95% CI]": _ci(r, 3), "df": r["df"], "p (t)": r["p_t"],
                          "p (sign-flip)": r["p_flip"], "resolved": "yes" if r["resolved"] else "no"}
                         for r in step_rows])
    write_frame(full, "Each change alone, paired by seed and start: every metric", tab_dir, "steps_all")
    wide: dict[tuple, dict] = {}
    for r in step_rows:
        if r["metric"] not in STEP_SHOWN:
            continue
        key = (r["kind"], r["step"], r["law"])
        row = wide.setdefault(key, {"design": f"{r['kind']} (n {r['n']})", "change": r["step"], "law": LAW[r["law"]]})
        row[f"{r['label']} [{r['unit']}]"] = _ci(r, 2) + ("*" if r["resolved"] else "")
    caption = ("What each change bought: paired change (after − before), mean and 95% t interval; * resolved "
               f"(paired t and sign-flip p < {stats.ALPHA:g}). The sets: paper gains with raw finite differences "
               "→ + the tuned estimator (the SMC's boundary layer tuned with it) → + the retuned gains (rest mode "
               "off) → + the rest mode (the retuned set as tuned); every metric in tables/steps_all.csv")
    md = write_frame(pd.DataFrame(list(wide.values())), caption, tab_dir, "steps")
    return "\n".join(["### What each change bought", "", md, ""])


def sim_vs_trial_section(agree: Mapping[str, Any], tab_dir: Path) -> str:
    """Trial against simulation at the same start: the regression on the start, per law and group."""
    if not agree:
        return ""
    rows, wide = [], {}
    for name, a in agree.items():
        for r in a["rows"]:
            rows.append({"set": SET_SHORT[name], "law": LAW[r["law"]], "group": f"{r['group']}: {r['label']} [{r['unit']}]",
                         "trial − sim, same start": r["diff"], "std. error": r["se"], "df": r["df"], "t": r["t"],
                         "p (Holm, 6 per set)": r["p_holm"], "trial − sim, unadjusted": r["unadjusted"]})
            row = wide.setdefault((name, r["law"]), {"set": SET_SHORT[name], "law": LAW[r["law"]]})
            row[f"{r['label']} [{r['unit']}]"] = (f"{r['diff']:+.3f} ± {r['se']:.3f}, p {r['p_holm']:.2g}"
                                                  + ("*" if r["differs"] else "") + f" ({r['unadjusted']:+.3f})")
    write_frame(pd.DataFrame(rows), "Trials against the simulated trials at the same start, every statistic", tab_dir,
                "sim_vs_trial")
    df = next(iter(agree.values()))["rows"][0]["df"]
    caption = ("Trials against the simulated trials at the same start: trial − simulation, the simulation's "
               f"straight line in the start angle (as the ADC reads it) at the trials' starts, ± its standard error "
               f"(t, {df} df; the trials assumed to scatter about the line as the simulated runs do), Holm-adjusted p "
               f"within a set (* below {stats.ALPHA:g}), in brackets the unadjusted difference of means. One test per "
               "law and group: RMS(V_alpha) and RMS(V_beta) are equal under equal-torque allocation (their mean); "
               "IAE stands for IAE and ITAE. Every statistic: tables/sim_vs_trial.csv")
    md = write_frame(pd.DataFrame(list(wide.values())), caption, tab_dir, "sim_vs_trial_by_law")
    words = []
    for name, a in agree.items():
        words.append(f"{SET_SHORT[name]}: {a['differs']} of {a['family']} resolved, {a['positive']} positive")
    a0 = next(iter(agree.values()))
    return "\n".join(["### Simulation against the trials, at the same start", "",
                      f"The trials start at {a0['trial_start_mean_deg']:.2f} deg on average, the simulated runs at "
                      f"{a0['sim_start_mean_deg']:.2f} deg. At the same start (Holm, {stats.ALPHA:g}): "
                      + "; ".join(words) + ". The laws share seeds and starts, so a count of signs over them is no "
                      "independent evidence of a bias.", "", md, ""])


def cost_section(tunes: Mapping[str, Mapping[str, Mapping[str, Any]]], tab_dir: Path) -> tuple[str, str]:
    """The cost formula (for the methods) and the terms' and costs' tables (for the appendix)."""
    tuned = tunes.get("tuned") or {}
    if not tuned:
        return "", ""
    for mode, by_law in tunes.items():
        for law, res in by_law.items():
            cost_mod.check(res, f"tune/{law}_{mode}.yaml")
    weights = next(iter(tuned.values()))["weights"]
    terms = write_frame(pd.DataFrame(cost_mod.terms_rows(weights)), "The tuning cost's terms: each enters J as weight "
                        "x term (upright_code_frac as weight x (1 − term)); J in deg s²", tab_dir, "tuning_cost_terms")
    costs = write_frame(pd.DataFrame(cost_mod.rows(tunes, ROW_NAME)), "The tuning cost J and its terms per law and "
                        "gains set, on the 256 validation draws (J recomputes from the terms and the formula)",
                        tab_dir, "tuning_costs")
    return cost_mod.formula(weights), "\n".join([terms, "", costs, ""])
