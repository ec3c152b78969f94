"""The tuning cost written out: every term named with its unit and weight, each printed cost
recomputable from the printed terms (docs/model.md section 5.1; ``pipeline.tune.robust``).

J = w_itae_mean itae_mean + w_itae_tail itae_tail + w_rms_v rms_v_mean + w_fall fell_fraction
  + w_chatter chatter + w_rms_v_after_recovery rms_v_after_recovery
  + w_relay_switches_per_s relay_switches_per_s + w_upright_miss (1 - upright_code_frac)
  + w_iae_2s iae_2s_mean                                                       [deg s²]

A tune result whose terms are not these, or whose cost the terms do not give, is refused:
the report never prints a term it cannot define or a cost a reader cannot recompute.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from pipeline.errors import UserError

# (term in the tune's cost, weight's key in its `weights`, definition, the term's unit, the weight's unit)
# a term enters J as weight x term, except upright_code_frac, which enters as weight x (1 - term)
TERMS = (
    ("itae_mean", "itae_mean", "mean ITAE over the draws (a fallen draw counts fall_itae)", "deg s²", "-"),
    ("itae_tail", "itae_tail", "mean of the worst 10 % of the draws' ITAE (CVaR)", "deg s²", "-"),
    ("rms_v_mean", "rms_v", "mean over the draws of (RMS(V_alpha) + RMS(V_beta)) / 2", "V", "deg s²/V"),
    ("fell_fraction", "fall", "share of draws whose rod passes 90 deg", "-", "deg s²"),
    ("chatter", "chatter", "mean over the draws of max(0, share of control periods at ±12 V − sat_tol)", "-",
     "deg s²"),
    ("rms_v_after_recovery", "rms_v_after_recovery",
     "mean over the standing draws of sqrt(mean((V1² + V2²) / 2)) from sim.recovery_s on", "V", "deg s²/V"),
    ("relay_switches_per_s", "relay_switches_per_s",
     "mean over the standing draws of the direction relays' sign changes per second, both motors, from "
     "sim.recovery_s on", "1/s", "deg s² s"),
    ("upright_code_frac", "upright_miss",
     "mean over the standing draws of the share of time from sim.recovery_s on at the upright ADC code; J "
     "charges (1 − it)", "-", "deg s²"),
    ("iae_2s_mean", "iae_2s", "mean over the draws of the IAE over the first 2 s", "deg s", "1/s"),
)
# not weighted (reported beside J) or folded into a weighted term
REPORTED = {
    "robust_itae": ("w_itae_mean itae_mean + w_itae_tail itae_tail", "deg s²"),
    "cost": ("J, the sum above", "deg s²"),
    "itae_worst": ("largest ITAE over the draws (reported, not weighted)", "deg s²"),
    "iae_mean": ("mean IAE over the standing draws (reported, not weighted)", "deg s"),
    "standard_error": ("the cost's Monte Carlo standard error (the spread of its replicates)", "deg s²"),
}
FOLDED = {"fall_itae": ("the ITAE a fallen draw counts inside itae_mean and itae_tail", "deg s²"),
          "sat_tol": ("share of periods at the voltage limit chatter tolerates (the first push)", "-")}
ROWS = (("paper", "paper_gains_raw_fd", "paper gains, raw finite differences"),
        ("paper", "tuned", "paper gains, tuned estimator"),
        ("tuned", "tuned", "retuned gains and estimator, rest mode on"))
PRINTED_DIGITS = 4   # the tables print 4 decimals (pipeline.report.tables._fmt)


def contribution(term: str, value: float, weight: float) -> float:
    """A term's share of J [deg s²]."""
    return weight * ((1.0 - value) if term == "upright_code_frac" else value)


def recompute(terms: Mapping[str, float], weights: Mapping[str, float]) -> float:
    """J from its terms and weights (:data:`TERMS`)."""
    return sum(contribution(t, float(terms[t]), float(weights[w])) for t, w, *_ in TERMS)


def check(result: Mapping[str, Any], where: str) -> None:
    """Refuse a tune result with a term the report cannot define or a cost its terms do not give."""
    weights = result.get("weights") or {}
    known_w = {w for _, w, *_ in TERMS} | set(FOLDED) | {"itae_mean", "itae_tail"}
    for key in weights:
        if key not in known_w:
            raise UserError(f"{where}: weights.{key}: a cost weight the report does not define "
                            "(pipeline/report/cost.py TERMS)")
    for block, terms in (result.get("cost") or {}).items():
        for key in terms:
            if key not in {t for t, *_ in TERMS} and key not in REPORTED:
                raise UserError(f"{where}: cost.{block}.{key}: a cost term the report does not define "
                                "(pipeline/report/cost.py TERMS)")
        missing = [t for t, w, *_ in TERMS if t not in terms or w not in weights]
        if missing:
            raise UserError(f"{where}: cost.{block}: no {missing[0]} (or its weight): the cost cannot be recomputed")
        got = recompute(terms, weights)
        if not math.isclose(got, float(terms["cost"]), rel_tol=1e-4, abs_tol=1e-4):
            raise UserError(f"{where}: cost.{block}.cost = {terms['cost']:g}, but its terms give {got:g}: "
                            "a term the report does not know")


def rows(tunes: Mapping[str, Mapping[str, Mapping[str, Any]]], row_name: Mapping[str, str]) -> list[dict]:
    """One row per law and gains set: each term as the tune wrote it and J."""
    out = []
    for law in ("smc", "pd", "pid"):
        for mode, block, label in ROWS:
            terms = ((tunes.get(mode) or {}).get(law) or {}).get("cost", {}).get(block)
            if not terms:
                continue
            row = {"Controller": row_name[law], "gains": label}
            row.update({t: float(terms[t]) for t, *_ in TERMS})
            row["J [deg s²]"] = float(terms["cost"])
            out.append(row)
    return out


def terms_rows(weights: Mapping[str, float]) -> list[dict[str, str]]:
    """The terms' table: name, definition, unit, weight and the weight's unit."""
    out = [{"term": t, "definition": d, "unit": u, "weight": f"{weights[w]:g}", "weight unit": wu}
           for t, w, d, u, wu in TERMS]
    out += [{"term": k, "definition": d, "unit": u, "weight": f"{weights[k]:g}" if k in weights else "-",
             "weight unit": "-"} for k, (d, u) in FOLDED.items()]
    return out


def formula(weights: Mapping[str, float]) -> str:
    """J with the weights' values, in the order of :data:`TERMS`."""
    parts = []
    for t, w, *_ in TERMS:
        arg = f"(1 − {t})" if t == "upright_code_frac" else t
        parts.append(f"{weights[w]:g} {arg}")
    return "J = " + " + ".join(parts) + " [deg s²]"
