"""Markdown sections of the report that are not Tables 1-2: provenance, errata, design, estimator.

Each function takes already-loaded pipeline outputs and returns Markdown (and,
where a table belongs in ``tables/``, writes it with :func:`tables.write_frame`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import pandas as pd

from pipeline.report.escape import md_code, md_text
from pipeline.report.loaders import LAWS, SET_SHORT, SET_TITLE, SimSet, TrialSet, sim_source, trial_source
from pipeline.report.tables import ROW_NAME, write_frame


def capture_words(meta_path: Path) -> str:
    from pipeline.report.loaders import read_json

    if not meta_path.exists():
        return f"{md_code(meta_path)}: no sidecar"
    m = read_json(meta_path)
    src = m.get("source", {})
    src = src if isinstance(src, dict) else {}
    kind = {"virtual_rig": "virtual rig (simulated physics behind the serial protocol)",
            "hardware": "hardware"}.get(src.get("kind"), md_text(src.get("kind")))
    return (f"{kind}, rig {md_code(m.get('rig_id'))}, firmware {md_text(m.get('firmware'))}, protocol "
            f"{md_text(m.get('protocol'))}, {md_text(m.get('rate_hz'))} Hz, captured {md_text(m.get('started_utc'))}")


def provenance(raw_metas: Mapping[str, Path], trials: Mapping[str, TrialSet], params_note: str) -> str:
    """The rig and where every input came from."""
    lines = ["## The rig and its provenance", "",
             "| recording | source |", "|---|---|"]
    for name, path in raw_metas.items():
        lines.append(f"| {md_text(name)} ({md_code(path)}) | {capture_words(path)} |")
    for name, ts in trials.items():
        lines.append(f"| trials, {SET_TITLE[name]} | {trial_source(ts)} |")
    lines += ["", f"Parameters: {params_note}.", ""]
    return "\n".join(lines)


def errata_section(ev: Mapping[str, Mapping[str, float]], fig: list[str], tab_dir: Path, values: Mapping[str, Any],
                   tunes: Mapping[str, Any] | None = None) -> str:
    """The paper's errata as a table, and the evidence that tells the two readings of eq. 1 apart."""
    import math

    from pipeline.report.glossary import errata_table

    md_err = write_frame(pd.DataFrame(errata_table(ev)), "Errata of the paper (docs/model.md sections 2, 4, 5)",
                         tab_dir, "errata")
    rows = [{"reading": {"lagrange": "spin inertias (ours)", "paper": "eq. 1 as printed"}[r],
             "angular momentum drift (relative)": ev[r]["momentum_drift_rel"],
             "stall torque on the rod at 12 V [N m]": ev[r]["stall_torque_on_rod_Nm"],
             "stall torque / G": ev[r]["stall_over_G"]} for r in ("lagrange", "paper")]
    md = write_frame(pd.DataFrame(rows), "The two readings of eq. 1: open loop, both motors at 6 V, no gravity or "
                     "friction, 0.5 s; nominal motor and masses (params.yaml)", tab_dir, "errata_evidence")
    stall = ev["lagrange"]["stall_torque_on_rod_Nm"]
    G = values["plant.G"]

    def bound(cc: float) -> float:
        return math.degrees(math.asin(min(1.0, max(0.0, (stall - cc) / G))))

    tuned = (tunes or {}).get("tuned") or {}
    ident_bound = next((t.get("region_of_attraction", {}).get("physical_bound_deg") for t in tuned.values()), None)
    lines = ["## Model readings and errata", "", md_err, "",
             f"At 12 V and standstill the two motors put {stall:.3f} N m on the rod with the spin inertias, less "
             f"than G = {G:.3f} N m, and {ev['paper']['stall_torque_on_rod_Nm']:.2f} N m in eq. 1 as printed. "
             f"The rod can be held from rest up to {bound(values['friction.Cc']):.1f} deg from upright with the "
             f"paper's Cc = {values['friction.Cc']:g} N m"
             + (f" ({ident_bound:.1f} deg with the identified Cc, the bound in the tuning table)"
                if ident_bound else "")
             + ". In the printed reading the motors never saturate and the simulated RMS voltages fall far below "
             "the paper's measured 4.4-5.4 V; the rig behaves like the spin-inertia reading, which every result "
             "below uses.", "", md, ""]
    return "\n".join(lines + fig + [""])


def unpublished_section(evidence, tab_dir: Path) -> str:
    """What the paper does not publish, with the value this report uses (``evidence``: rwp model evidence's)."""
    from pipeline.report.glossary import unpublished_parameters

    md = write_frame(pd.DataFrame(unpublished_parameters(evidence.values, evidence.operator, evidence.rig_trial)),
                     "Values the paper does not publish, as used here", tab_dir, "unpublished_parameters")
    return "\n".join(["## What the paper leaves open", "", md, ""])


QUIET_LABELS = {"relay_switches_per_s": "relay switches [1/s]", "rms_v_after_recovery": "RMS(V) after recovery [V]",
                "upright_code_frac": "share at the upright code"}


def after_recovery_section(trial_m: Mapping[str, Mapping[str, Mapping[str, float]]],
                           as_m: Mapping[str, Mapping[str, Mapping[str, float]]], tab_dir: Path) -> str:
    """The quiet-balance metrics (from the recovery time on) where the trial stages wrote them; else nothing."""
    rows = []
    for kind, data in (("trial", trial_m), ("sim as trial", as_m)):
        for name, by_law in data.items():
            for law, m in by_law.items():
                got = {label: m[key] for key, label in QUIET_LABELS.items() if key in m}
                if got:
                    row = {"Controller": ROW_NAME[law], "Source": f"{kind}, {SET_SHORT[name]}"}
                    for key, label in QUIET_LABELS.items():
                        if key in m:
                            row[label] = m[key]
                            if f"{key}_std" in m:
                                row[f"{label} std"] = m[f"{key}_std"]
                    rows.append(row)
    if not rows:
        return ""
    md = write_frame(pd.DataFrame(rows), "After recovery: relay switching, voltage and time at the upright code, "
                     "mean ± std over the repeats", tab_dir, "after_recovery")
    return "\n".join(["### After recovery", "", md, ""])


def estimator_section(evaluation: Mapping[str, Any] | None, fig: list[str], tab_dir: Path) -> str:
    lines = ["## The velocity estimator", ""]
    if evaluation:
        names = (("fd", "first difference"), ("kinematic_filter", "Kalman filter"),
                 ("model_filter", "model-aided filter"), ("kinematic_smoother", "RTS smoother"),
                 ("model_smoother", "model-aided smoother"))
        rows = [{"recording": name, **{label: r[key] for key, label in names if key in r}}
                for name, r in evaluation.get("offline", {}).items()]
        caption = (f"RMS error of the rate estimate [rad/s] against the truth: simulated recordings, "
                   f"{evaluation.get('rate_hz'):g} Hz, {evaluation.get('pot_turns'):g}-turn pot, 10-bit ADC")
        lines += [write_frame(pd.DataFrame(rows), caption, tab_dir, "estimator_rms_error"), ""]
    return "\n".join(lines + fig + [""])


def design_section(tunes: Mapping[str, Mapping[str, Mapping[str, Any]]], tab_dir: Path) -> tuple[str, dict]:
    """The retuned values, their equally good ranges, region of attraction and search time (the cost and
    its terms: :func:`pipeline.report.inference_md.cost_section`)."""
    tuned = tunes.get("tuned", {})
    if not tuned:
        return "", {}
    roa = {}
    for law in LAWS:
        t = tuned.get(law)
        if not t:
            continue
        r, s = t.get("region_of_attraction", {}), t.get("search", {})
        roa[law] = {"roa_deg": r.get("roa_deg"), "physical_bound_deg": r.get("physical_bound_deg"),
                    "search_s": s.get("seconds"), "evaluations": s.get("evaluations"),
                    "values": {k: float(v) for k, v in t["values"].items()},
                    "equally_good": t.get("equally_good") or {}, "standard_error": t.get("standard_error")}
    roa_rows = [{"Controller": ROW_NAME[law], "tuned values": ", ".join(f"{k.split('.')[-1]} = {v:.4g}"
                                                                      for k, v in d["values"].items()),
                 "equally good (cost within one standard error of the minimum)":
                     ", ".join(f"{k.split('.')[-1]} {lo:.3g}-{hi:.3g}" for k, (lo, hi) in d["equally_good"].items()),
                 "standard error [deg s²]": d["standard_error"],
                 "region of attraction [deg]": d["roa_deg"], "physical bound [deg]": d["physical_bound_deg"],
                 "search time [s]": d["search_s"]} for law, d in roa.items()]
    md_roa = write_frame(pd.DataFrame(roa_rows), "Tuned values (the gentlest of the equally good: smaller gains, "
                         "larger boundary layer, smoother estimator), the range of each value whose validation "
                         "cost is within its Monte Carlo standard error of the settled minimum, region of attraction "
                         "(largest initial angle recovered, simulated) against the physical bound "
                         "G sin(theta0) + Cc < 2 Kt 12 / Ra, and search time", tab_dir, "tuned_roa")
    return "\n".join([md_roa, ""]), roa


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
                         "ITAE paper gains [deg s²]": a["itae"], "ITAE retuned [deg s²]": b["itae"],
                         "ITAE change": b["itae"] / a["itae"] - 1.0,
                         "RMS(V) paper gains [V]": rms(a), "RMS(V) retuned [V]": rms(b),
                         "RMS(V) change": rms(b) / rms(a) - 1.0})
            said.append(f"{kind}: ITAE {100 * (b['itae'] / a['itae'] - 1):+.0f}%, "
                        f"RMS(V) {100 * (rms(b) / rms(a) - 1):+.0f}%")
        words.append(f"* **{ROW_NAME[law]}**, retuned against paper gains: " + "; ".join(said) + ".")
    caption = ("Paper gains with raw finite differences against the retuned gains and estimator, in simulation "
               "(true angle) and in trials (measured angle); RMS(V) the mean of both motors; change = "
               "retuned / paper gains - 1")
    md = write_frame(pd.DataFrame(rows), caption, tab_dir, "comparison_tuned_vs_paper")
    return "\n".join(["", *words, "", md, ""])


def as_trial_note(as_sets: Mapping[str, Any]) -> str:
    """'N runs, hold 5 +- 0.5 deg, ADC noise 0.191 counts, 10 s, lagrange model, ...'."""
    res = next(iter(next(iter(as_sets.values())).results.values()))
    src = res.get("source") or {}
    return (f"{md_text(res['note'])}; {md_text(src.get('model', '?'))} model, identified parameters, "
            f"{md_text(src.get('allocation', '?'))}, {md_text(src.get('rate_hz', '?'))} Hz, scored on the measured "
            "angle like a trial")


def _fw_name(label: str) -> str:
    law, _, est = label.partition(", ")
    return ROW_NAME.get(law, law) + (f" ({est})" if est else "")


def firmware_table(timing: Mapping[str, Any] | None, tab_dir: Path) -> None:
    """``tables/firmware_timing.{csv,md,tex}``: cycles per control period of the compiled firmware."""
    if not timing:
        return
    from pipeline.report.firmware import per_law

    rows = [{"Controller": _fw_name(law), "mean cycles": r["period_work_cycles_mean"],
             "worst cycles": r["period_work_cycles_worst"], "worst / period at 500 Hz": r["worst_fraction_at_500hz"],
             "worst / period at 1 kHz": r["worst_fraction_at_1khz"], "link bytes/s": r["link_bytes_s"],
             "frames lost": r["frames_lost"]} for law, r in per_law(timing["rate_500hz"]).items()]
    caption = (f"Firmware timing. Source: {timing.get('source')}, {timing.get('mcu')}, {timing.get('elf')} "
               f"(sha256 {str(timing.get('elf_sha256', ''))[:12]}), {timing.get('trial_s')} s per law")
    write_frame(pd.DataFrame(rows), caption, tab_dir, "firmware_timing")
