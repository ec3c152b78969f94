"""The report's paired comparisons: laws against laws, each change against the one before, and
simulation against the trials at the same start.

The designs pair. The trials run every law and every set with the same seeds (repeat ``i``
has seed ``i``) and the operator's hold gives them the same start codes; the simulated
trials (``rwp simulate --as-trial``) run every law and set with the same seeds and start
angles. Run ``i`` of one law or set is run ``i`` of another but for the one change, so the
comparison is of the paired differences (:func:`pipeline.report.stats.paired`), never of two
means as if independent. Pairing is checked, not assumed: two series whose seeds or starts
differ are refused as pairs (:func:`pairing`).

Computed here, from the stage outputs only; the Markdown is :mod:`pipeline.report.paired_md`'s.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from pipeline.report import stats

# The paper's ranking, best first (its Table 1, IAE and ITAE): each pair (better, worse)
PAPER_PAIRS = (("smc", "pd"), ("pd", "pid"), ("smc", "pid"))
INDICES = (("iae", "IAE", "deg s"), ("itae", "ITAE", "deg s²"))
# The changes from the paper's rig to ours, one at a time (sets in the order each adds one)
STEPS = (("published", "paper", "+ tuned estimator"), ("paper", "norest", "+ retuned gains"),
         ("norest", "tuned", "+ rest mode"))
STEP_METRICS = (("iae", "IAE", "deg s"), ("itae", "ITAE", "deg s²"), ("rms_v", "RMS(V)", "V"),
                ("rms_v_after_recovery", "RMS(V) after recovery", "V"),
                ("relay_switches_per_s", "relay switches", "1/s"))
# Metrics grouped so that none counts twice: V_alpha and V_beta are equal under equal-torque
# allocation (one group, their mean); IAE and ITAE integrate the same error (one group: IAE
# decides, ITAE is shown beside it).
GROUPS = (("angle error", "iae", "IAE", "deg s"), ("voltage", "rms_v", "mean RMS(V)", "V"))


def run_value(run: Mapping[str, Any], key: str) -> float:
    """One run's metric; ``rms_v`` is the mean of the two motors' RMS voltages."""
    if key == "rms_v":
        return 0.5 * (float(run["rms_v_alpha"]) + float(run["rms_v_beta"]))
    v = run.get(key)
    return float(v) if v is not None else math.nan


def pairing(runs_a: Sequence[Mapping[str, Any]], runs_b: Sequence[Mapping[str, Any]]) -> str | None:
    """Why two series of runs are not pairs (``None`` when they are: same seeds and starts, in order)."""
    if len(runs_a) != len(runs_b):
        return f"{len(runs_a)} runs against {len(runs_b)}"
    for i, (a, b) in enumerate(zip(runs_a, runs_b)):
        if a.get("seed") != b.get("seed"):
            return f"run {i + 1}: seed {a.get('seed')} against {b.get('seed')}"
        ta, tb = a.get("theta0_deg"), b.get("theta0_deg")
        if ta is None or tb is None or abs(float(ta) - float(tb)) > 1e-6:   # the same start, written alike
            return f"run {i + 1}: start {ta} against {tb} deg"
    return None


def _pairs(runs_a, runs_b, what: str, unpaired: list[str] | None) -> bool:
    """Whether two series pair; if not, ``what`` and why are added to ``unpaired``."""
    why = pairing(runs_a, runs_b)
    if why is not None and unpaired is not None:
        unpaired.append(f"{what} ({why})")
    return why is None


def compare(runs_a: Sequence[Mapping[str, Any]], runs_b: Sequence[Mapping[str, Any]], key: str) -> dict[str, Any]:
    """``b - a`` of ``key`` over paired runs: :class:`stats.Paired` as a dict; a ValueError if not paired."""
    why = pairing(runs_a, runs_b)
    if why is not None:
        raise ValueError(f"not paired ({why})")
    a = [run_value(r, key) for r in runs_a]
    b = [run_value(r, key) for r in runs_b]
    keep = [i for i in range(len(a)) if math.isfinite(a[i]) and math.isfinite(b[i])]
    return stats.paired([a[i] for i in keep], [b[i] for i in keep]).as_dict()


def _runs(ts) -> dict[str, list]:
    return {law: list(res.get("repeats") or []) for law, res in ts.results.items()}


def law_pairs(sets: Mapping[str, Any], unpaired: list[str] | None = None) -> dict[str, dict[str, dict[str, Any]]]:
    """Per set and ``"<a>-<b>:<index>"``, the paired difference worse - better in the paper's order.

    A positive mean says the paper's order holds. Series that do not pair are left out and named
    in ``unpaired`` (the caller warns).
    """
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for name, ts in sets.items():
        runs = _runs(ts)
        for a, b in PAPER_PAIRS:
            if a not in runs or b not in runs or not _pairs(runs[a], runs[b], f"{name}: {a} against {b}", unpaired):
                continue
            for key, _, _ in INDICES:
                out.setdefault(name, {})[f"{a}-{b}:{key}"] = compare(runs[a], runs[b], key)
    return out


def power(as_sets: Mapping[str, Any], published: Mapping[str, Mapping[str, float]],
          set_name: str = "published") -> list[dict[str, Any]]:
    """Pairs the trials would need to detect the paper's own difference between two laws.

    The effect is the paper's Table 1 difference (worse - better); the spread of the paired
    differences is the simulated trials' (32 pairs, the set the paper's rig stands for), not the
    three trials'. Paired t test, two-sided, :data:`stats.ALPHA`, power :data:`stats.POWER`.
    """
    ts = as_sets.get(set_name)
    if ts is None:
        return []
    runs = _runs(ts)
    rows = []
    for a, b in PAPER_PAIRS:
        if a not in runs or b not in runs or pairing(runs[a], runs[b]) is not None:
            continue
        for key, label, unit in INDICES:
            effect = published[b][key] - published[a][key]
            c = compare(runs[a], runs[b], key)
            rows.append({"better": a, "worse": b, "index": key, "label": label, "unit": unit,
                         "effect": effect, "sd": c["sd"], "sd_from_n": c["n"], "simulated_mean": c["mean"],
                         "pairs_needed": stats.paired_n_for_power(effect, c["sd"])})
    return rows


def steps(as_sets: Mapping[str, Any], trial_sets: Mapping[str, Any],
          unpaired: list[str] | None = None) -> list[dict[str, Any]]:
    """Each change (:data:`STEPS`) per law and metric: paired over the simulated trials and,
    where both sets ran as trials, over the trials; series that do not pair are named in ``unpaired``."""
    rows = []
    for kind, sets in (("simulated trials", as_sets), ("trials", trial_sets)):
        for before, after, what in STEPS:
            if before not in sets or after not in sets:
                continue
            ra, rb = _runs(sets[before]), _runs(sets[after])
            for law in ("smc", "pd", "pid"):
                if law not in ra or law not in rb or not _pairs(ra[law], rb[law], f"{kind}, {law}: {before} "
                                                                 f"against {after}", unpaired):
                    continue
                for key, label, unit in STEP_METRICS:
                    if not all(key == "rms_v" or r.get(key) is not None for r in ra[law] + rb[law]):
                        continue
                    c = compare(ra[law], rb[law], key)
                    base = float(np.mean([run_value(r, key) for r in ra[law]]))
                    rows.append({"kind": kind, "before": before, "after": after, "step": what, "law": law,
                                 "metric": key, "label": label, "unit": unit, "before_mean": base, **c})
    return rows


def start_code(theta0_deg: float, quantum_deg: float) -> int:
    """The ADC code offset from upright a start angle reads as (upright at a code's centre)."""
    return int(round(float(theta0_deg) / quantum_deg))


def sim_vs_trial(as_sets: Mapping[str, Any], trial_sets: Mapping[str, Any], quantum_deg: float) -> dict[str, Any]:
    """Trial against simulation at the same start, per set, law and metric group (:data:`GROUPS`).

    The start is the angle the rig measures at the hold (the ADC code, as the trial records
    it); the simulated runs' true starts are read through the same code. A straight line
    metric(start) fitted to the 32 simulated runs gives the simulation at the trials' starts
    (:func:`stats.start_adjusted`); the unadjusted difference of means is kept beside it. The
    family of one set (3 laws x 2 groups) is Holm-adjusted: the laws share the seeds and
    starts, so a count of signs over them is no independent evidence of a bias.
    """
    out: dict[str, Any] = {}
    for name in trial_sets:
        if name not in as_sets:
            continue
        sim, tri = _runs(as_sets[name]), _runs(trial_sets[name])
        rows = []
        for law in ("smc", "pd", "pid"):
            if law not in sim or law not in tri:
                continue
            xs = [start_code(r["theta0_deg"], quantum_deg) * quantum_deg for r in sim[law]]
            xt = [start_code(r["theta0_deg"], quantum_deg) * quantum_deg for r in tri[law]]
            codes_t = sorted({start_code(r["theta0_deg"], quantum_deg) for r in tri[law]})
            for group, key, label, unit in GROUPS:
                adj = stats.start_adjusted(xs, [run_value(r, key) for r in sim[law]],
                                           xt, [run_value(r, key) for r in tri[law]])
                same = [run_value(r, key) for r in sim[law] if start_code(r["theta0_deg"], quantum_deg) in codes_t]
                rows.append({"law": law, "group": group, "metric": key, "label": label, "unit": unit,
                             **adj.__dict__, "trial_codes": codes_t,
                             "sim_at_trial_codes": sum(start_code(r["theta0_deg"], quantum_deg) in codes_t
                                                       for r in sim[law]),
                             "sim_same_codes_mean": float(np.mean(same)) if same else math.nan})
        if rows:
            for r, p in zip(rows, stats.holm([r["p"] for r in rows])):
                r["p_holm"] = p
                r["differs"] = p < stats.ALPHA
            out[name] = {"rows": rows, "family": len(rows), "differs": sum(r["differs"] for r in rows),
                         "positive": sum(r["diff"] > 0 for r in rows),
                         "trial_start_mean_deg": float(np.mean([r["x_trial_mean"] for r in rows])),
                         "sim_start_mean_deg": float(np.mean([r["x_sim_mean"] for r in rows]))}
    return out
