"""The report's headline findings, computed from what the stages wrote.

:func:`findings` gathers the numbers (each one a value from a stage's output or a
statistic of them) that the abstract, the claims and the conclusions quote
(:mod:`pipeline.report.paper`, :mod:`pipeline.report.claims`); the comparisons of laws
and sets are paired (:mod:`pipeline.report.paired`), not here. Keys that newer stages add
(fit verdicts, after-recovery and relay metrics) are kept when present.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from pipeline.report.tables import PUBLISHED

LAW_WORD = {"smc": "SMC", "pd": "PD", "pid": "PID"}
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
    rms_smooth, zero_frac, reach = [], [], []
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
        zero_frac.append(float(np.mean(s == 0.0)))      # a quantised zero: the angle on one code, fd rate 0
        if sm is not None:
            sig_sm = (sm["theta_dot_smooth_rad_s"] + gamma * sm["theta_smooth_rad"]).to_numpy()
            inside_smooth.append(float(np.mean(np.abs(sig_sm[after]) <= delta)))
            rms_smooth.append(float(np.sqrt(np.mean(sig_sm[after] ** 2))))
            outside = np.flatnonzero(np.abs(sig_sm) > delta)     # reached: the last time it leaves the layer
            reach.append(float(t[min(outside[-1] + 1, t.size - 1)] - t[0]) if outside.size else 0.0)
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
            "sigma_zero_frac": float(np.mean(zero_frac)),
            **({"inside_layer_frac_smoothed": float(np.mean(inside_smooth)),
                "rms_sigma_smoothed_rad_s": float(np.mean(rms_smooth)),
                "reach_s_smoothed": float(np.nanmean(reach)) if np.isfinite(reach).any() else float("nan")}
               if inside_smooth else {})}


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
        f["overshoot_deg"] = {law: {"mean": m["overshoot_deg"], "std": m.get("overshoot_deg_std", 0.0)}
                              for law, m in base.items() if "overshoot_deg" in m}
    tuned = trial_m.get("tuned") or {}
    if base and tuned:
        f["retuning"] = {law: {"iae": tuned[law]["iae"] / base[law]["iae"] - 1,
                               "itae": tuned[law]["itae"] / base[law]["itae"] - 1,
                               "rms_v": _rms(tuned[law]) / _rms(base[law]) - 1}
                         for law in PAPER_ORDER if law in base and law in tuned}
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
