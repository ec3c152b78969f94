"""The report's LQR section: ours, not the paper's, beside the paper's laws (docs/model.md section 12).

Self-contained: it reads the stage outputs it needs and nothing the rest of the report
computed. :func:`compute` returns the typed result (the design as the export stage wrote it
and one row per law and setting); :func:`markdown` turns it into words and a table written
by :func:`pipeline.report.tables.write_frame` (CSV, Markdown, LaTeX).

Inputs (the stages that write them): ``model/lqr.json``, ``lqr/sim/ideal``, ``lqr/sim/rig`` and
``lqr/sim_as_trial/lqr.json`` (stage ``sims``: ``rwp export`` and three ``rwp simulate``),
``lqr/trial_lqr.json`` (stage ``trials``); the paper's laws from
``sim/<set>/metrics.json``, ``sim_as_trial/<set>/<law>.json`` and ``trial/<set>_<law>.json``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.report.loaders import LAWS, SET_SHORT, read_json
from pipeline.report.tables import write_frame

METRICS = (("iae", "IAE [deg s]"), ("itae", "ITAE [deg s²]"), ("rms_v_alpha", "RMS(V_alpha) [V]"),
           ("rms_v_beta", "RMS(V_beta) [V]"))
LAW_NAME = {"lqr": "LQR (ours)", "smc": "Sliding modes", "pd": "Nonlinear PD", "pid": "Baseline PID (our gains)"}
# settings: (title, the LQR's input, the paper's laws' sets beside it)
SETTINGS = {
    "sim_ideal": "simulation, ideal sensing",
    "sim_rig": "simulation, the rig's sensing (ADC, model-aided estimator)",
    "as_trial": "simulation scored as the trials",
    "trial": "trials through the rig protocol",
}
KIND_WORDS = {"virtual_rig": "virtual rig", "hardware": "hardware"}
ALLOC_WORDS = {"equal_torque": "equal-torque", "equal_accel": "equal-acceleration", "weighted": "weighted",
             "wheel1": "wheel-1-only", "wheel2": "wheel-2-only"}


@dataclass
class LqrComparison:
    """The design and the rows of the comparison (one per setting, law and set)."""

    design: dict[str, Any]
    rows: list[dict[str, Any]] = field(default_factory=list)
    trial_kind: str | None = None            # "virtual rig" or "hardware", from the LQR's trial summary
    missing: list[str] = field(default_factory=list)


def _sim_row(setting: str, law: str, label: str, metrics: dict[str, Any]) -> dict[str, Any]:
    return {"setting": setting, "law": law, "set": label, **{k: float(metrics[k]) for k, _ in METRICS},
            "n": 1}


def _summary_row(setting: str, law: str, label: str, summary: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"setting": setting, "law": law, "set": label}
    for k, _ in METRICS:
        s = summary.get(k) or {}
        row[k], row[f"{k}_std"] = float(s.get("mean", math.nan)), float(s.get("std", math.nan))
        row["n"] = int(s.get("n", 0))
    return row


def compute(lqr_dir: Path, model_dir: Path, sim_root: Path | None = None, trial_dir: Path | None = None,
            as_trial_dir: Path | None = None) -> LqrComparison | None:
    """The comparison from the stages' files; None when the LQR's design (``model/lqr.json``) is absent."""
    lqr_dir, model_dir = Path(lqr_dir), Path(model_dir)
    design_path = model_dir / "lqr.json"
    if not design_path.is_file():
        return None
    out = LqrComparison(read_json(design_path))

    def need(path: Path) -> dict[str, Any] | None:
        if path.is_file():
            return read_json(path)
        out.missing.append(str(path))
        return None

    for setting, folder, paper_sets in (("sim_ideal", "ideal", ("ideal",)), ("sim_rig", "rig", ("paper", "tuned"))):
        ours = need(lqr_dir / "sim" / folder / "metrics.json")
        if ours is not None:
            out.rows.append(_sim_row(setting, "lqr", "designed weights", ours["lqr"]))
        for name in paper_sets:
            theirs = need(Path(sim_root) / name / "metrics.json") if sim_root else None
            for law in LAWS:
                if theirs is not None and law in theirs:
                    out.rows.append(_sim_row(setting, law, SET_SHORT[name], theirs[law]))
    ours = need(lqr_dir / "sim_as_trial" / "lqr.json")
    if ours is not None:
        out.rows.append(_summary_row("as_trial", "lqr", "designed weights", ours["summary"]))
    for name in ("published", "tuned"):
        for law in LAWS:
            p = Path(as_trial_dir) / name / f"{law}.json" if as_trial_dir else None
            if p is not None and p.is_file():
                out.rows.append(_summary_row("as_trial", law, SET_SHORT[name], read_json(p)["summary"]))
    ours = need(lqr_dir / "trial_lqr.json")
    if ours is not None:
        out.rows.append(_summary_row("trial", "lqr", "designed weights", ours["summary"]))
        out.trial_kind = KIND_WORDS.get((ours.get("source") or {}).get("kind"), "rig of unknown kind")
    for name in ("published", "tuned"):
        for law in LAWS:
            p = Path(trial_dir) / f"{name}_{law}.json" if trial_dir else None
            if p is not None and p.is_file():
                out.rows.append(_summary_row("trial", law, SET_SHORT[name], read_json(p)["summary"]))
    return out


def frame(result: LqrComparison) -> pd.DataFrame:
    """The comparison table: setting, controller, set, the four indices (and their spread over runs)."""
    rows = []
    for r in result.rows:
        row = {"Setting": SETTINGS[r["setting"]], "Controller": LAW_NAME[r["law"]], "Set": r["set"], "runs": r["n"]}
        for key, label in METRICS:
            row[label] = r[key]
            if f"{key}_std" in r:
                row[f"{label} std"] = r[f"{key}_std"]
        rows.append(row)
    return pd.DataFrame(rows)


def _fmt_poles(poles: list[dict[str, float]]) -> str:
    return ", ".join(f"{p['re']:.3g} {'+' if p['im'] >= 0 else '-'} {abs(p['im']):.3g}j" for p in poles)


def markdown(result: LqrComparison, tab_dir: Path) -> str:
    """The section's words and table (written to ``tab_dir/lqr_comparison.*``)."""
    d = result.design
    w, g = d["weights"], d["gains"]
    slow = [p for p in d["closed_loop_poles_full"]
            if abs(p["re"]) < 0.1 * min(abs(q["re"]) for q in d["closed_loop_poles"])]
    drift = max(slow, key=lambda p: p["re"]) if slow else None
    src = d.get("source") or {}
    kinds = [KIND_WORDS.get(k.strip(), "unknown") for k in str(src.get("data_source", "")).split(",")]
    made_from = (f"the identification of the {' and '.join(kinds)} recordings" if src.get("fits")
                 else "the params file's nominal values (no identification)")
    lines = [
        "### An LQR beside the paper's laws (ours, not the paper's)", "",
        "Not in the paper: a linear-quadratic regulator designed on the identified plant's linearisation about "
        "upright (`rwp export`, `data/processed/model/`: the plant as a python-control system, A, B, C, D as JSON "
        "and .mat; docs/model.md section 12). The rig has no wheel encoders, so the law feeds back the "
        "estimator's angle and rate only, `u = -K (theta, theta_dot)`; it is designed on the reduced model "
        "the firmware's torque chain gives (the paper's laws' design model, linearised), and the wheels' "
        "back-EMF and drag on the rod are a disturbance to it.", "",
        f"Weights (design choices, Bryson's rule): q_theta = {w['q_theta']:g} 1/rad², q_theta_dot = "
        f"{w['q_theta_dot']:g} s²/rad², r = {w['r']:g} 1/(N m)². Gain K = ({-g['k_theta']:.4g} N m/rad, "
        f"{-g['k_theta_dot']:.4g} N m s/rad); closed-loop poles on the design model "
        f"{_fmt_poles(d['closed_loop_poles'])} 1/s, on the full linearisation "
        f"{_fmt_poles(d['closed_loop_poles_full'])} 1/s"
        + (f" (the slow one{'s' if len(slow) > 1 else ''}: the wheels' speed, which no law without encoders holds; "
           f"at {drift['re']:+.3g} 1/s it {'drifts' if drift['re'] > 0 else 'settles'} with a time constant of "
           f"{1 / abs(drift['re']):.3g} s, against a 10-s trial)" if slow else "")
        + f"; sampled at {d['sampled']['rate_hz']:g} Hz the spectral radius is {d['sampled']['spectral_radius']:.4f}"
        f" ({'stable' if d['sampled']['stable'] else 'UNSTABLE'}). At rest Coulomb friction outweighs the law's "
        f"restoring torque within ±{d['stick_band_deg']:.2f} deg: the linear law has no friction term, so its "
        "rod may park anywhere inside that band, which its ITAE carries.", "",
        f"Design made from: {made_from}, "
        f"{'the paper' if src.get('model') == 'paper' else 'the lagrange'} model reading, "
        f"{ALLOC_WORDS.get(src.get('allocation'), 'an unknown')} allocation. The LQR runs with the identified estimator "
        "(`data/processed/estimator.json`, model-aided), untuned; the paper's laws with their gains (paper "
        "gains) and with the retuned gains and estimator (retuned), as in the sections above.", "",
    ]
    if result.missing:
        lines += ["Missing inputs (their stages have not run): " + ", ".join(f"`{m}`" for m in result.missing) + ".",
                  ""]
    df = frame(result)
    if not df.empty:
        kind = f" ({result.trial_kind})" if result.trial_kind else ""
        caption = ("The LQR (ours) beside the paper's laws: IAE, ITAE and RMS voltages; simulations on the "
                   f"identified model, trials{kind} on the measured angle; mean ± standard deviation over runs. "
                   "Source: the sims stage (rwp export and the LQR's simulations) and the trials stage, "
                   "and the paper's laws' sets")
        write_frame(df, caption, tab_dir, "lqr_comparison")
        ours = df[df["Controller"].astype(str).str.startswith("LQR")] if "Controller" in df.columns else df
        lines.append(write_frame(ours, "The LQR (ours) in each setting: IAE, ITAE and RMS voltages, mean ± "
                                 "standard deviation over runs; the paper's laws beside it in Tables 1-2 and "
                                 "tables/lqr_comparison.csv", tab_dir, "lqr_ours"))
    return "\n".join(lines) + "\n"


def metrics(result: LqrComparison) -> dict[str, Any]:
    """The numbers for ``metrics.json``: the gain, poles and the LQR's indices per setting."""
    ours = {r["setting"]: {k: r[k] for k, _ in METRICS} for r in result.rows if r["law"] == "lqr"}
    d = result.design
    return {"gains": d["gains"], "closed_loop_poles": d["closed_loop_poles"],
            "spectral_radius_sampled": d["sampled"]["spectral_radius"], "indices": ours}


def section(lqr_dir: Path | None, model_dir: Path | None, sim_root: Path | None, trial_dir: Path | None,
            as_trial_dir: Path | None, tab_dir: Path) -> tuple[str, dict[str, Any] | None]:
    """The section's Markdown and its ``metrics.json`` entry; ``("", None)`` without the LQR's stages."""
    if lqr_dir is None or model_dir is None:
        return "", None
    result = compute(lqr_dir, model_dir, sim_root, trial_dir, as_trial_dir)
    if result is None:
        return "", None
    return markdown(result, tab_dir), metrics(result)
