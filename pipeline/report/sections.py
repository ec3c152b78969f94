"""Markdown sections of the report that are not Tables 1-2: provenance, errata, design, estimator.

Each function takes already-loaded pipeline outputs and returns Markdown (and,
where a table belongs in ``tables/``, writes it with :func:`tables.write_frame`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import pandas as pd

from pipeline.report.loaders import LAWS, SET_SHORT, SET_TITLE, SimSet, TrialSet, sim_source, trial_source
from pipeline.report.tables import ROW_NAME, write_frame


def _capture(meta_path: Path) -> str:
    from pipeline.report.loaders import read_json

    if not meta_path.exists():
        return f"`{meta_path}`: no sidecar"
    m = read_json(meta_path)
    src = m.get("source", {})
    kind = {"virtual_rig": "virtual rig (simulated physics behind the serial protocol)",
            "hardware": "hardware"}.get(src.get("kind"), str(src.get("kind")))
    return (f"{kind}, rig `{m.get('rig_id')}`, firmware {m.get('firmware')}, protocol {m.get('protocol')}, "
            f"{m.get('rate_hz')} Hz, captured {m.get('started_utc')}")


def provenance(raw_metas: Mapping[str, Path], trials: Mapping[str, TrialSet], params_note: str) -> str:
    """The rig and where every input came from."""
    lines = ["## The rig and its provenance", "",
             "| recording | source |", "|---|---|"]
    for name, path in raw_metas.items():
        lines.append(f"| {name} (`{path}`) | {_capture(path)} |")
    for name, ts in trials.items():
        lines.append(f"| trials, {SET_TITLE[name]} | {trial_source(ts)} |")
    lines += ["", f"Parameters: {params_note}.", ""]
    return "\n".join(lines)


def errata_section(ev: Mapping[str, Mapping[str, float]], fig: list[str], tab_dir: Path,
                   G_Nm: float) -> str:
    """The two readings of the paper's eq. 1 and the evidence that tells them apart."""
    rows = [{"reading": r, "angular momentum drift (relative)": ev[r]["momentum_drift_rel"],
             "stall torque on the rod at 12 V [N m]": ev[r]["stall_torque_on_rod_Nm"],
             "stall torque / G": ev[r]["stall_over_G"]} for r in ("lagrange", "paper")]
    df = pd.DataFrame(rows)
    caption = ("Model readings. Source: pipeline.model.plant, params.yaml masses and identified motor; "
               "open-loop run, both motors at 6 V, no gravity or friction, 0.5 s, RK4 dt = 1 ms")
    md = write_frame(df, caption, tab_dir, "errata_evidence")
    ratio = ev["paper_over_lagrange_torque"]["ratio"]
    lines = ["## Model readings and errata", "",
             "The paper's eq. 1 multiplies the wheels' accelerations by `I^O_zw = J + m l^2/4` instead of "
             "the spin inertia `J` (model.md section 2). Two tests tell the readings apart, computed here "
             "from the package:", "",
             "* **Angular momentum about the pivot.** With gravity and friction removed nothing outside "
             "exerts a torque about the pivot, so `L = I_eq thd + J1 ad + J2 bd` must stay at zero while the "
             "motors spin the wheels up. The `lagrange` reading keeps it to round-off; the `paper` reading "
             f"gains {ev['paper']['momentum_drift_rel']:.1f} times the wheels' own momentum.",
             f"* **The paper reading's {ratio:.0f}x actuator.** At 12 V and standstill the two motors put "
             f"{ev['lagrange']['stall_torque_on_rod_Nm']:.3f} N m on the rod in `lagrange` (less than "
             f"G = {G_Nm:.3f} N m: the rod cannot be held beyond about 42 deg) and "
             f"{ev['paper']['stall_torque_on_rod_Nm']:.2f} N m in `paper`, {ratio:.1f} times more. In that "
             "reading the motors never saturate and the simulated RMS voltages fall far below the paper's "
             "measured 4.4-5.4 V; the rig behaves like `lagrange`, which every result below uses.",
             "",
             "Other errata that matter here: the friction term of eqs. 25, 27 and 32 has the wrong sign "
             "(compensated with a minus, as eq. 34 has it); eq. 34 writes `gamma thd` for `gamma ed`; "
             "eqs. 18-20 drop a `1/I_eq`; the paper swaps the units of `Kt` and `Kv`.", "", md, ""]
    return "\n".join(lines + fig + [""])


def estimator_section(evaluation: Mapping[str, Any] | None, fig: list[str], tab_dir: Path) -> str:
    lines = ["## The velocity estimator", ""]
    if evaluation:
        names = (("fd", "first difference"), ("kinematic_filter", "Kalman filter"),
                 ("model_filter", "model-aided filter"), ("kinematic_smoother", "RTS smoother"),
                 ("model_smoother", "model-aided smoother"))
        rows = [{"recording": name, **{label: r[key] for key, label in names if key in r}}
                for name, r in evaluation.get("offline", {}).items()]
        caption = (f"RMS error of theta_dot [rad/s] against the truth. Source: {evaluation.get('source')}, "
                   f"{evaluation.get('model')} model, {evaluation.get('rate_hz'):g} Hz, "
                   f"{evaluation.get('pot_turns'):g}-turn pot on the 10-bit ADC (data/processed/estimate_eval.json)")
        lines += [write_frame(pd.DataFrame(rows), caption, tab_dir, "estimator_rms_error"), ""]
    return "\n".join(lines + fig + [""])


def design_section(tunes: Mapping[str, Mapping[str, Mapping[str, Any]]], tab_dir: Path) -> tuple[str, dict]:
    """Tuned gains vs paper gains: values, cost breakdowns, search time, region of attraction."""
    tuned = tunes.get("tuned", {})
    if not tuned:
        return "", {}
    rows, roa = [], {}
    for law in LAWS:
        t = tuned.get(law)
        if not t:
            continue
        c, r, s = t["cost"], t.get("region_of_attraction", {}), t.get("search", {})
        for which, label in (("paper_gains_raw_fd", "paper gains, raw finite differences"),
                             ("paper_gains_as_configured", "paper gains, tuned estimator"),
                             ("tuned", "tuned gains and estimator")):
            k = c[which]
            rows.append({"Controller": ROW_NAME[law], "gains": label, "cost": k["cost"],
                         "ITAE mean [deg s^2]": k["itae_mean"], "ITAE worst [deg s^2]": k["itae_worst"],
                         "RMS(V) mean [V]": k["rms_v_mean"], "fell fraction": k["fell_fraction"],
                         "chatter": k["chatter"]})
        roa[law] = {"roa_deg": r.get("roa_deg"), "physical_bound_deg": r.get("physical_bound_deg"),
                    "search_s": s.get("seconds"), "evaluations": s.get("evaluations"),
                    "values": {k: float(v) for k, v in t["values"].items()}}
    prov = next(iter(tuned.values())).get("provenance", {})
    draws = next(iter(tuned.values())).get("draws", {})
    src = (f"{prov.get('source')}, {prov.get('model')} model, {prov.get('sensing')} + {prov.get('estimator')}, "
           f"{prov.get('allocation')}, {prov.get('rate_hz'):g} Hz; {draws.get('n')} draws of the identified "
           f"uncertainty, theta0 in {draws.get('theta0_range_deg')} deg (seed {draws.get('seed')})")
    md_cost = write_frame(pd.DataFrame(rows), f"Tuning costs (rwp tune). Source: {src}", tab_dir, "tuning_costs")
    roa_rows = [{"Controller": ROW_NAME[law], "tuned values": ", ".join(f"{k.split('.')[-1]} = {v:.4g}"
                                                                      for k, v in d["values"].items()),
                 "region of attraction [deg]": d["roa_deg"], "physical bound [deg]": d["physical_bound_deg"],
                 "search time [s]": d["search_s"], "evaluations": d["evaluations"]} for law, d in roa.items()]
    md_roa = write_frame(pd.DataFrame(roa_rows), "Tuned values, region of attraction (largest initial angle "
                         "recovered, simulated) against the physical bound G sin(theta0) + Cc < 2 Kt 12 / Ra, "
                         f"and search time. Source: {src}", tab_dir, "tuned_roa")
    lines = ["## Control design: tuned gains vs the paper's", "",
             "`rwp tune` retunes each law's gains (and the estimator's bias noise) on the identified model "
             "with the rig's sensing, minimising a robust cost over draws of the identified uncertainty. "
             "The same cost, evaluated for the paper's gains, is shown beside it.", "", md_cost, "", md_roa, ""]
    return "\n".join(lines), roa


def sim_label(ss: SimSet) -> str:
    return f"simulation, {SET_TITLE[ss.name]}"


def sim_note(sets: Mapping[str, SimSet]) -> str:
    """One provenance line per simulation set for the tables' captions."""
    from pipeline.report.loaders import SET_SHORT

    return "; ".join(f"{SET_SHORT[name]}: {sim_source(next(iter(ss.metas.values())))}" for name, ss in sets.items())


def comparison_section(sim_m: Mapping[str, Mapping[str, Mapping[str, float]]],
                       trial_m: Mapping[str, Mapping[str, Mapping[str, float]]], tab_dir: Path) -> str:
    """Per controller: paper gains (raw FD, as the paper's rig) vs tuned gains, in simulation and in trials."""
    def rms(m: Mapping[str, float]) -> float:
        return 0.5 * (m["rms_v_alpha"] + m["rms_v_beta"])

    pairs = [(kind, data) for kind, data in (("sim", sim_m), ("trial", trial_m))
             if "published" in data and "tuned" in data]
    if not pairs:
        return ""
    rows, words = [], []
    for law in LAWS:
        said = []
        for kind, data in pairs:
            a, b = data["published"].get(law), data["tuned"].get(law)
            if not a or not b:
                continue
            rows.append({"Controller": ROW_NAME[law], "Where": {"sim": "simulation", "trial": "trials"}[kind],
                         "ITAE paper gains [deg s^2]": a["itae"], "ITAE tuned [deg s^2]": b["itae"],
                         "ITAE change": b["itae"] / a["itae"] - 1.0,
                         "RMS(V) paper gains [V]": rms(a), "RMS(V) tuned [V]": rms(b),
                         "RMS(V) change": rms(b) / rms(a) - 1.0})
            said.append(f"{kind}: ITAE {100 * (b['itae'] / a['itae'] - 1):+.0f}%, "
                        f"RMS(V) {100 * (rms(b) / rms(a) - 1):+.0f}%")
        words.append(f"* **{ROW_NAME[law]}**, tuned against paper gains: " + "; ".join(said) + ".")
    caption = ("Per controller: the paper's gains with raw finite differences (the paper's rig) against the "
               "tuned gains and estimator, in simulation (true angle) and in trials (measured angle); "
               "RMS(V) the mean of both motors; change = tuned / paper - 1. Source: data/processed/sim/{published,tuned}, "
               "data/processed/trial/{published,tuned}_<law>.json")
    md = write_frame(pd.DataFrame(rows), caption, tab_dir, "comparison_tuned_vs_paper")
    return "\n".join(["", *words, "", md, ""])


# A simulated trial agrees with the trials when the means differ by at most this many standard
# deviations of the difference of one simulated run and one trial, sqrt(s_sim^2 + s_trial^2).
AGREE_SIGMAS = 2.0
AGREE_METRICS = (("iae", "IAE [deg s]"), ("itae", "ITAE [deg s^2]"), ("rms_v_alpha", "RMS(V_alpha) [V]"),
                 ("rms_v_beta", "RMS(V_beta) [V]"))


def as_trial_note(as_sets: Mapping[str, Any]) -> str:
    """'N runs, hold 5 +- 0.5 deg, ADC noise 0.191 counts (from ...), 10 s, lagrange model, ...'."""
    res = next(iter(next(iter(as_sets.values())).results.values()))
    src = res.get("source") or {}
    return (f"{res['note']} (noise from {res['ensemble'].get('noise_from', '?')}); simulation, "
            f"{src.get('model', '?')} model, identified parameters, {src.get('allocation', '?')}, "
            f"{src.get('rate_hz', '?')} Hz, scored on the measured angle like a trial")


def agreement_section(as_m: Mapping[str, Mapping[str, Mapping[str, float]]],
                      trial_m: Mapping[str, Mapping[str, Mapping[str, float]]],
                      as_sets: Mapping[str, Any], tab_dir: Path) -> tuple[str, dict]:
    """Simulated trials against the trials, metric by metric: difference in units of the spread."""
    rows, verdict = [], {}
    for name in ("published", "tuned"):
        if name not in as_m or name not in trial_m:
            continue
        for law in LAWS:
            a, b = as_m[name].get(law), trial_m[name].get(law)
            if not a or not b:
                continue
            for key, label in AGREE_METRICS:
                spread = math.hypot(a[f"{key}_std"], b[f"{key}_std"])
                diff = b[key] - a[key]
                z = diff / spread if spread > 0 else (0.0 if diff == 0 else math.copysign(math.inf, diff))
                ok = abs(z) <= AGREE_SIGMAS
                verdict.setdefault(name, {}).setdefault(law, {})[key] = {"z": z, "agree": bool(ok)}
                rows.append({"Controller": ROW_NAME[law], "Set": SET_SHORT[name], "Metric": label,
                             "sim as trial": a[key], "sim as trial std": a[f"{key}_std"],
                             "trial": b[key], "trial std": b[f"{key}_std"],
                             "(trial - sim) / spread": z, "agree": "yes" if ok else "NO"})
    if not rows:
        return "", {}
    n_ok = sum(r["agree"] == "yes" for r in rows)
    caption = (f"Simulated trials against the trials, mean ± std: spread = sqrt(std_sim^2 + std_trial^2), one "
               f"run each; agree when |trial - sim| <= {AGREE_SIGMAS:g} spreads. Source: sim as trial: "
               f"{as_trial_note(as_sets)}; trials: data/processed/trial/<set>_<law>.json")
    md = write_frame(pd.DataFrame(rows), caption, tab_dir, "agreement_sim_vs_trial")
    worst = max(rows, key=lambda r: abs(r["(trial - sim) / spread"]))
    text = (f"The simulator, run as the rig runs a trial (the operator's hold and its scatter, the ADC noise "
            f"the drop fit found, the measured angle at the control rate) and scored by the trials' own "
            f"metric code, against the trials: {n_ok} of {len(rows)} metrics agree within "
            f"{AGREE_SIGMAS:g} spreads; the largest difference is {worst['Controller']}, {worst['Set']}, "
            f"{worst['Metric']}: {worst['(trial - sim) / spread']:+.2f} spreads.")
    return "\n".join([text, "", md]), verdict


def _fw_name(label: str) -> str:
    law, _, est = label.partition(", ")
    return ROW_NAME.get(law, law) + (f" ({est})" if est else "")


def firmware_table(timing: Mapping[str, Any] | None, tab_dir: Path) -> None:
    """``tables/firmware_timing.{csv,md,tex}``: cycles per control period of the compiled firmware."""
    if not timing:
        return
    from pipeline.rig.firmware_report import per_law

    rows = [{"Controller": _fw_name(law), "mean cycles": r["period_work_cycles_mean"],
             "worst cycles": r["period_work_cycles_worst"], "worst / period at 500 Hz": r["worst_fraction_at_500hz"],
             "worst / period at 1 kHz": r["worst_fraction_at_1khz"], "link bytes/s": r["link_bytes_s"],
             "frames lost": r["frames_lost"]} for law, r in per_law(timing["rate_500hz"]).items()]
    caption = (f"Firmware timing. Source: {timing.get('source')}, {timing.get('mcu')}, {timing.get('elf')} "
               f"(sha256 {str(timing.get('elf_sha256', ''))[:12]}), {timing.get('trial_s')} s per law")
    write_frame(pd.DataFrame(rows), caption, tab_dir, "firmware_timing")
