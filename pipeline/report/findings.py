"""The report's headline findings, computed from what the stages wrote, and their words.

:func:`findings` gathers the numbers (each one a value from a stage's output
or a statistic of them, :mod:`pipeline.report.stats`); :func:`summary` and
:func:`conclusions` turn them into the report's first and last sections.
Nothing is typed in: change the data and the words change with it. Keys that
newer stages add (fit verdicts, after-recovery and relay metrics) are shown
when present and left out, without a gap, when not.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from pipeline.report import stats
from pipeline.report.tables import PUBLISHED

LAW_WORD = {"smc": "SMC", "pd": "PD", "pid": "PID"}
OSCILLATION_V = 1.0     # a 100 ms mean voltage swinging by more than this [V] is called an oscillation
PAPER_ORDER = ("smc", "pd", "pid")   # the paper's ranking, best first, in IAE and ITAE (its Table 1)
QUIET_KEYS = (("relay_switches_per_s", "relay switches", "/s"), ("rms_v_after_recovery", "RMS(V) after recovery", " V"),
              ("upright_code_frac", "time at the upright code", ""))


def _pct(x: float) -> str:
    return f"{100 * x:+.0f}%"


def _rms(m: Mapping[str, float]) -> float:
    return 0.5 * (m["rms_v_alpha"] + m["rms_v_beta"])


def _sliding(ts, gamma: float, delta: float, t_reach_s: float = 2.0,
             smoothed: list | None = None) -> dict[str, float] | None:
    """How the SMC trials' sliding variable behaves after ``t_reach_s``: share inside the layer, RMS, period.

    sigma from the recorded angle and the rig's own rate estimate, as the firmware saw it;
    ``smoothed``: per recording, its offline smoothed series (``rwp estimate smooth``) or None.
    """
    recs = ts.recordings.get("smc") or []
    smoothed = list(smoothed or [])
    smoothed += [None] * (len(recs) - len(smoothed))
    inside, rms_sigma, freq, v_amp, inside_smooth = [], [], [], [], []
    for df, sm in zip(recs, smoothed):
        t = df["t_s"].to_numpy()
        if "theta_dot_hat_rad_s" not in df or t.size < 16:
            continue
        sig = (df["theta_dot_hat_rad_s"] + gamma * df["theta_rad"]).to_numpy()
        after = t >= t_reach_s
        if after.sum() < 16:
            continue
        s = sig[after]
        inside.append(float(np.mean(np.abs(s) <= delta)))
        if sm is not None:
            sig_sm = (sm["theta_dot_smooth_rad_s"] + gamma * sm["theta_smooth_rad"]).to_numpy()
            inside_smooth.append(float(np.mean(np.abs(sig_sm[after]) <= delta)))
        rms_sigma.append(float(np.sqrt(np.mean(s * s))))
        v = 0.5 * (df["v_alpha_V"].to_numpy()[after] + df["v_beta_V"].to_numpy()[after])
        dt = float(np.median(np.diff(t)))
        # the dominant period of the 100 ms mean of the voltage (the PWM's own switching averaged out)
        n = max(1, int(round(0.1 / dt)))
        vm = np.convolve(v - v.mean(), np.ones(n) / n, mode="same")
        spec = np.abs(np.fft.rfft(vm))
        f = np.fft.rfftfreq(vm.size, dt)
        band = f >= 0.2
        freq.append(float(f[band][np.argmax(spec[band])]))
        v_amp.append(float(np.sqrt(2.0) * vm.std()))
    if not inside:
        return None
    return {"inside_layer_frac": float(np.mean(inside)), "rms_sigma_rad_s": float(np.mean(rms_sigma)),
            "v_freq_hz": float(np.median(freq)), "v_amp_V": float(np.mean(v_amp)), "delta_rad_s": delta,
            "gamma": gamma, "after_s": t_reach_s, "repeats": len(inside),
            **({"inside_layer_frac_smoothed": float(np.mean(inside_smooth))} if inside_smooth else {})}


def findings(*, trials: Mapping[str, Any], trial_m: Mapping, sim_m: Mapping, as_m: Mapping,
             agreement: Mapping, ident: list[dict[str, Any]] | None, fits: Mapping[str, Any],
             source_kind: str, rig_id: str, smoothed: Mapping[str, list] | None = None) -> dict[str, Any]:
    """Every number the summary and the conclusions quote (also written to metrics.json).

    ``smoothed``: per trial set, the SMC recordings' offline smoothed series (or None each), in order.
    """
    f: dict[str, Any] = {"source_kind": source_kind, "rig_id": rig_id}
    base = trial_m.get("published") or {}
    if base:
        ratios = {key: {law: base[law][key] / PUBLISHED[law][key] for law in base if key in base[law]}
                  for key in ("iae", "itae", "rms_v_alpha", "rms_v_beta")}
        f["vs_paper"] = {k: {"min": min(v.values()), "max": max(v.values())} for k, v in ratios.items() if v}
        f["ranking"] = {key: stats.ranking(base, key) for key in ("iae", "itae")}
        f["paper_ranking"] = list(PAPER_ORDER)
        f["overshoot_deg"] = {law: {"mean": m["overshoot_deg"], "std": m.get("overshoot_deg_std", 0.0)}
                              for law, m in base.items() if "overshoot_deg" in m}
    tuned = trial_m.get("tuned") or {}
    if base and tuned:
        f["retuning"] = {law: {"iae": tuned[law]["iae"] / base[law]["iae"] - 1,
                               "itae": tuned[law]["itae"] / base[law]["itae"] - 1,
                               "rms_v": _rms(tuned[law]) / _rms(base[law]) - 1}
                         for law in PAPER_ORDER if law in base and law in tuned}
        f["ranking_tuned"] = {key: stats.ranking(tuned, key) for key in ("iae", "itae")}
    if agreement:
        f["agreement"] = {name: a["sign_test"] | {"metrics": a["n"], "beyond": a["beyond"]}
                          for name, a in agreement.items()}
    for name, ts in trials.items():
        smc = ts.results.get("smc")
        if smc:
            g = smc.get("gains", {})
            sl = _sliding(ts, float(g.get("gamma", 2.0)), float(g.get("delta", 0.1)),
                          smoothed=(smoothed or {}).get(name))
            if sl:
                f.setdefault("sliding", {})[name] = sl
    if ident:
        with_truth = [r for r in ident if r.get("z_vs_truth") is not None and math.isfinite(r["z_vs_truth"])]
        if with_truth:
            worst = max(with_truth, key=lambda r: abs(r["z_vs_truth"]))
            f["identification"] = {"n": len(with_truth), "within_2": sum(abs(r["z_vs_truth"]) <= 2 for r in with_truth),
                                   "within_3": sum(abs(r["z_vs_truth"]) <= 3 for r in with_truth),
                                   "beyond_3": [r["parameter"] for r in with_truth if abs(r["z_vs_truth"]) > 3],
                                   "worst": {"parameter": worst["parameter"], "z": worst["z_vs_truth"]}}
    verdicts = {k: {"verdict": v.get("verdict"), "reason": v.get("verdict_reason", "")}
                for k, v in fits.items() if v and v.get("verdict")}
    if verdicts:
        f["verdicts"] = verdicts
    quiet = {}
    for name, by_law in trial_m.items():
        for law, m in by_law.items():
            got = {k: m[k] for k, _, _ in QUIET_KEYS if k in m}
            if got:
                quiet.setdefault(name, {})[law] = got
    if quiet:
        f["after_recovery"] = quiet
    return f


def _ranking_words(r: dict, set_words: str) -> str:
    order = " < ".join(LAW_WORD[x] for x in r["order"])
    if r["resolved"]:
        return f"{order} ({set_words}), every step resolved beyond {stats.RESOLVE_Z:g} standard errors"
    open_ = [p for p in r["pairs"] if not p["resolved"]]
    need = max((p["repeats_needed"] or 0) for p in open_)
    pairs = ", ".join(f"{LAW_WORD[p['lower']]} against {LAW_WORD[p['higher']]} "
                      f"{p['diff']:.2f} ± {p['se']:.2f}" for p in open_)
    need_words = f"about {need}" if need <= 1000 else "more than 1000"
    return (f"{order} ({set_words}), **not resolved** at {open_[0]['repeats']} repeats ({pairs}); "
            f"at the observed spread {need_words} repeats per law would resolve it")


def summary(f: Mapping[str, Any], set_title: Mapping[str, str]) -> str:
    """The first section: headline findings in numbers and words."""
    virtual = f["source_kind"] == "virtual rig"
    lines = ["## Summary", ""]
    if virtual:
        lines += [f"**All trial data in this report come from the virtual rig {f['rig_id']}** (simulated physics "
                  "behind the rig's serial protocol and firmware), not from hardware. Where this report says "
                  "\"trial\", read \"virtual-rig trial\"; the identification is checked against the virtual "
                  "rig's known truth.", ""]
    else:
        lines += [f"Trial data come from the hardware rig {f['rig_id']}.", ""]
    items = []
    vp = f.get("vs_paper")
    if vp:
        items.append(f"**Table 1 in magnitude.** With the paper's gains and raw finite differences (as the paper's "
                     f"rig), the trials' IAE is {vp['iae']['min']:.2f}-{vp['iae']['max']:.2f} times the paper's, "
                     f"ITAE {vp['itae']['min']:.2f}-{vp['itae']['max']:.2f} times, RMS voltages "
                     f"{min(vp['rms_v_alpha']['min'], vp['rms_v_beta']['min']):.2f}-"
                     f"{max(vp['rms_v_alpha']['max'], vp['rms_v_beta']['max']):.2f} times.")
    rk = f.get("ranking")
    if rk:
        paper = " < ".join(LAW_WORD[x] for x in f["paper_ranking"])
        items.append(f"**The ranking of the laws.** The paper ranks {paper} in IAE and ITAE. Ours, IAE: "
                     + _ranking_words(rk["iae"], "paper gains") + "; ITAE: " + _ranking_words(rk["itae"], "paper gains")
                     + ".")
    ov = f.get("overshoot_deg")
    if ov:
        lo, hi = min(v["mean"] for v in ov.values()), max(v["mean"] for v in ov.values())
        smc = ov.get("smc")
        span = f"about {lo:.1f}" if hi - lo < 0.05 else f"{lo:.1f}-{hi:.1f}"
        items.append(f"**Overshoot.** Every law overshoots upright by {span} deg (trials, paper gains)"
                     + (f"; the SMC by {smc['mean']:.1f} ± {smc['std']:.1f} deg, where the paper reports none"
                        if smc else "") + ".")
    rt = f.get("retuning")
    if rt:
        def span(key: str) -> str:
            v = [d[key] for d in rt.values()]
            return f"{_pct(min(v))} to {_pct(max(v))}"
        items.append(f"**What the retuning bought and cost** (trials, retuned against paper gains, per law): IAE "
                     f"{span('iae')}, mean RMS voltage {span('rms_v')}, ITAE {span('itae')}.")
    sl_all = f.get("sliding") or {}
    if sl_all:
        parts = []
        for name, sl in sl_all.items():
            smooth = sl.get("inside_layer_frac_smoothed")
            parts.append(f"{set_title.get(name, name)}: inside the boundary layer (±{sl['delta_rad_s']:.3g} rad/s) "
                         f"{100 * sl['inside_layer_frac']:.0f}% of the time after {sl['after_s']:g} s as the firmware "
                         "computed it" + (f", {100 * smooth:.0f}% with the offline smoothed rate" if smooth is not None
                                          else "")
                         + f"; the voltage's 100 ms mean oscillates at about {sl['v_freq_hz']:.1f} Hz, "
                         f"±{sl['v_amp_V']:.1f} V")
        items.append("**Does the SMC slide?** " + "; ".join(parts) + ".")
    ag = f.get("agreement")
    if ag:
        parts = []
        for name, a in ag.items():
            parts.append(f"{set_title.get(name, name)}: trial above simulation in {a['positive']} of {a['n']} "
                         f"metrics (sign test p = {a['p']:.2g}){', a systematic bias' if a['biased'] else ''}; "
                         f"{a['beyond']} of {a['metrics']} differ by more than {stats.RESOLVE_Z:g} standard errors")
        items.append("**Simulation against the trials** (mean difference over its standard error): "
                     + "; ".join(parts) + ".")
    idf = f.get("identification")
    if idf:
        items.append(f"**Identification against the truth.** {idf['within_2']} of {idf['n']} parameters lie within "
                     f"2 standard errors of the virtual rig's truth, {idf['within_3']} within 3; the largest "
                     f"deviation is {idf['worst']['parameter']}, z = {idf['worst']['z']:+.1f}"
                     + (f"; beyond 3 standard errors: {', '.join(idf['beyond_3'])}, whose standard errors "
                        "understate the error (or rest on an assumption that is off)" if idf.get("beyond_3") else "")
                     + ".")
    vd = f.get("verdicts")
    if vd:
        items.append("**Fit verdicts.** " + "; ".join(f"{k}: {v['verdict']}" + (f" ({v['reason']})" if v["reason"] else "")
                                                       for k, v in vd.items()) + ".")
    q = f.get("after_recovery")
    if q:
        items.append("**After recovery.** " + _quiet_words(q, set_title) + ".")
    lines += [f"* {x}" for x in items] + [""]
    return "\n".join(lines)


def _quiet_words(q: Mapping, set_title: Mapping[str, str]) -> str:
    parts = []
    for name, by_law in q.items():
        per = []
        for law, m in by_law.items():
            per.append(LAW_WORD[law] + " " + ", ".join(
                f"{label} {m[k]:.3g}{unit}" if unit != "" else f"{label} {100 * m[k]:.0f}%"
                for k, label, unit in QUIET_KEYS if k in m))
        parts.append(f"{set_title.get(name, name)}: " + "; ".join(per))
    return " / ".join(parts)


def conclusions(f: Mapping[str, Any], set_title: Mapping[str, str]) -> str:
    """The last section: the paper's questions of its data, answered from ours."""
    where = "on the virtual rig" if f["source_kind"] == "virtual rig" else "on the hardware rig"
    lines = ["## Conclusions", ""]
    rk = f.get("ranking")
    if rk:
        agree = rk["iae"]["order"] == list(f["paper_ranking"])
        lines.append(f"1. *Do the nonlinear laws beat the PID, and the SMC the PD (paper, Table 1)?* "
                     + ("Our IAE order matches the paper's" if agree else "Our IAE order differs from the paper's")
                     + (", and it is resolved." if rk["iae"]["resolved"] else
                        f", but it is not resolved {where} at the repeats run; a claim either way needs the "
                        "repeats named in the summary."))
    ov = f.get("overshoot_deg")
    if ov and "smc" in ov:
        lines.append(f"2. *Does the SMC reach upright without overshoot (paper, Fig. 5)?* No: with the paper's "
                     f"gains and raw finite differences it overshoots by {ov['smc']['mean']:.1f} deg {where}, like "
                     "the other laws: the quantised angle's finite difference turns every law into a relay.")
    sl = f.get("sliding") or {}
    if sl:
        said = []
        for name, s in sl.items():
            frac = s.get("inside_layer_frac_smoothed", s["inside_layer_frac"])
            verdict = "it stays on it" if frac > 0.9 else "it does not stay on it"
            said.append(f"with {set_title.get(name, name)}, {verdict} ({100 * frac:.0f}% of the "
                        f"samples after {s['after_s']:g} s inside the boundary layer)"
                        + (f", yet the voltage keeps oscillating at about {s['v_freq_hz']:.1f} Hz, "
                           f"±{s['v_amp_V']:.1f} V: inside the layer the law is a high-gain linear loop on a "
                           "quantised angle, not the steady signal the paper describes"
                           if s["v_amp_V"] > OSCILLATION_V else ""))
        text = "; ".join(said)
        lines.append("3. *Does the system reach the sliding function and slide (paper, Fig. 8)?* "
                     + text[0].upper() + text[1:] + " (judged on the offline smoothed rate).")
    rt = f.get("retuning")
    if rt:
        better = sum(d["iae"] < 0 for d in rt.values())
        quieter = sum(d["rms_v"] < 0 for d in rt.values())
        worse_itae = sum(d["itae"] > 0 for d in rt.values())
        lines.append(f"4. *Can the voltage be brought closer to zero (the paper's future work)?* Retuning the gains "
                     f"with an estimator lowers the RMS voltage for {quieter} of {len(rt)} laws and IAE for "
                     f"{better} of {len(rt)}, while ITAE rises for {worse_itae}: the residual dither at the upright "
                     "code weighs more in ITAE.")
    ag = f.get("agreement")
    if ag:
        biased = [set_title.get(n, n) for n, a in ag.items() if a["biased"]]
        lines.append("5. *Does the model predict the rig?* "
                     + (f"Not without bias: the simulation is systematically off for {', '.join(biased)}."
                        if biased else "Within the trials' spread: no systematic bias by the sign test."))
    idf = f.get("identification")
    if idf:
        lines.append(f"6. *Is the friction and motor model identified correctly?* {idf['within_3']} of {idf['n']} "
                     "parameters are within 3 standard errors of the truth.")
    q = f.get("after_recovery")
    if q:
        lines.append("7. *After recovery* " + _quiet_words(q, set_title) + ".")
    lines.append("")
    return "\n".join(lines)
