"""Read the pipeline's outputs for the report and the notebooks (never recompute a stage).

Simulation sets live under ``data/processed/sim/<set>/<law>.csv`` with
``<law>.meta.json``; trials under ``data/processed/trial/<set>_<law>.json``
with their recordings; tuning results under ``data/processed/tune``. Both kinds of
recording are read through the one recording reader (:mod:`pipeline.recording`):
the same column names (``t_s``, ``theta_rad``, ``v_alpha_V``, ...), so that one set
of figure functions draws both.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from pipeline import recording, yamlio
from pipeline.errors import UserError

LAWS = ("smc", "pd", "pid")  # the paper's table order
SIM_SETS = ("ideal", "published", "paper", "norest", "tuned")
TRIAL_SETS = ("published", "paper", "norest", "tuned")
AS_TRIAL_SETS = ("published", "paper", "norest", "tuned")
# The sets' names in the report's words: each label names what the set contains. The folder names
# (``published``, ``paper``, ``norest``) are the stages'; the report never prints them, so that no set
# reads like the paper's own rows. "paper gains" is the PID's too, whose gains are ours (the paper
# publishes none): tables name them "our gains" in its rows (pipeline.report.tables.write_frame).
SET_TITLE = {
    "ideal": "paper gains, ideal sensing (as the paper's numerical curves)",
    "published": "paper gains, raw finite differences (as the paper's rig)",
    "paper": "paper gains, tuned estimator (the SMC's boundary layer tuned with it), rest mode off",
    "norest": "retuned gains and estimator, rest mode off",
    "tuned": "retuned gains and estimator, rest mode on (as tuned)",
}
SET_SHORT = {"ideal": "paper gains, ideal sensing", "published": "paper gains, raw FD",
             "paper": "paper gains, tuned est.", "norest": "retuned, rest off", "tuned": "retuned, rest on"}
# After-recovery and relay metrics of newer trial stages: shown when a summary carries them.
QUIET_KEYS = ("relay_switches_per_s", "rms_v_after_recovery", "upright_code_frac")


@dataclass
class SimSet:
    """One simulate stage's output: recordings and metas by law."""

    name: str
    runs: dict[str, pd.DataFrame] = field(default_factory=dict)
    metas: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass
class TrialSet:
    """One trial set: the per-law JSON (repeats, summary, provenance) and repeat recordings."""

    name: str
    results: dict[str, dict[str, Any]] = field(default_factory=dict)
    recordings: dict[str, list[pd.DataFrame]] = field(default_factory=dict)
    metas: dict[str, list[dict[str, Any]]] = field(default_factory=dict)


def read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise UserError(f"{path}: unreadable JSON ({exc})") from None


def read_yaml(path: Path) -> dict[str, Any]:
    try:
        return yamlio.load(Path(path).read_text(), where=str(path)) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise UserError(f"{path}: unreadable YAML ({exc})") from None


def load_sim_set(folder: Path, name: str | None = None) -> SimSet:
    """The recordings ``<law>.csv`` and sidecars ``<law>.meta.json`` in ``folder``."""
    folder = Path(folder)
    out = SimSet(name or folder.name)
    for law in LAWS:
        csv, meta = folder / f"{law}.csv", folder / f"{law}.meta.json"
        if not csv.exists():
            continue
        if not meta.exists():
            raise UserError(f"{meta}: missing (every recording needs its provenance sidecar)")
        out.runs[law] = recording.read(csv).frame()
        out.metas[law] = read_json(meta)
    if not out.runs:
        raise UserError(f"{folder}: no recordings (<law>.csv) found; run `rwp simulate --out-dir {folder}`")
    return out


def load_sim_sets(root: Path) -> dict[str, SimSet]:
    """Every simulation set present under ``root`` (``ideal``, ``published``, ``paper``, ``tuned``)."""
    return {s: load_sim_set(Path(root) / s, s) for s in SIM_SETS if (Path(root) / s).is_dir()}


def trial_frame(path: Path) -> pd.DataFrame:
    """A trial recording, read and checked by the recording reader."""
    return recording.read(path, recording.CLOSED_LOOP).frame()


def load_trial_set(trial_dir: Path, name: str, root: Path = Path(".")) -> TrialSet:
    """``<trial_dir>/<name>_<law>.json`` and the processed recordings each one names."""
    out = TrialSet(name)
    for law in LAWS:
        path = Path(trial_dir) / f"{name}_{law}.json"
        if not path.exists():
            continue
        res = read_json(path)
        if "summary" not in res or "repeats" not in res:
            raise UserError(f"{path}: not a trial result (needs `summary` and `repeats`)")
        out.results[law] = res
        recs, metas = [], []
        for rep in res["repeats"]:
            csv = root / rep["processed"]
            if csv.exists():
                recs.append(trial_frame(csv))
                meta = csv.with_suffix(".meta.json")
                metas.append(read_json(meta) if meta.exists() else {})
        out.recordings[law], out.metas[law] = recs, metas
    return out


def load_trial_sets(trial_dir: Path, root: Path = Path(".")) -> dict[str, TrialSet]:
    sets = {s: load_trial_set(trial_dir, s, root) for s in TRIAL_SETS}
    return {k: v for k, v in sets.items() if v.results}


def load_as_trial_sets(folder: Path) -> dict[str, TrialSet]:
    """``<folder>/<set>/<law>.json`` of ``rwp simulate --as-trial``: simulated trials, trial layout."""
    out = {}
    for name in AS_TRIAL_SETS:
        ts = TrialSet(name)
        for law in LAWS:
            path = Path(folder) / name / f"{law}.json"
            if path.exists():
                res = read_json(path)
                if "summary" not in res or "ensemble" not in res:
                    raise UserError(f"{path}: not an rwp simulate --as-trial result (needs `summary`, `ensemble`)")
                ts.results[law] = res
        if ts.results:
            out[name] = ts
    return out


def load_tunes(tune_dir: Path) -> dict[str, dict[str, dict[str, Any]]]:
    """``{mode: {law: tune result}}`` from ``<law>_<mode>.yaml`` (modes ``tuned``, ``paper``)."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for mode in ("tuned", "paper"):
        for law in LAWS:
            path = Path(tune_dir) / f"{law}_{mode}.yaml"
            if path.exists():
                res = read_yaml(path)
                if "cost" not in res:
                    raise UserError(f"{path}: not a tune result (no `cost`)")
                out.setdefault(mode, {})[law] = res
    return out


def trial_metrics(ts: TrialSet) -> dict[str, dict[str, float]]:
    """``{law: {metric: mean, metric_std: std}}`` from a trial set's summaries."""
    out = {}
    for law, res in ts.results.items():
        row = {}
        for key in ("iae", "itae", "rms_v_alpha", "rms_v_beta", "overshoot_deg", "final_error_deg",
                    *QUIET_KEYS):
            s = res["summary"].get(key)
            if isinstance(s, dict) and "mean" in s:
                row[key], row[f"{key}_std"] = float(s["mean"]), float(s["std"])
        row["repeats"] = len(res["repeats"])
        out[law] = row
    return out


def add_settling(metrics: dict[str, dict[str, float]], runs: dict[str, list[pd.DataFrame]],
                 band_deg: float) -> None:
    """``settle_time_band`` (and ``_std`` over repeats) from the recordings, in ``band_deg`` [deg]."""
    import numpy as np

    from pipeline.report.stats import mean_std, settling_time

    for law, frames in runs.items():
        if law not in metrics or not frames:
            continue
        times = [settling_time(df["t_s"].to_numpy(), np.degrees(df["theta_rad"].to_numpy()), band_deg)
                 for df in frames]
        m, s = mean_std(times)
        metrics[law]["settle_time_band"] = m
        if len(frames) > 1:
            metrics[law]["settle_time_band_std"] = s


def sim_metrics(ss: SimSet) -> dict[str, dict[str, float]]:
    keys = ("iae", "itae", "rms_v_alpha", "rms_v_beta", "settle_time", "overshoot_deg", "final_error_deg")
    return {law: {k: m["metrics"][k] for k in keys} for law, m in ss.metas.items()}


def sim_source(meta: dict[str, Any]) -> str:
    """'simulation, lagrange model, ADC + kalman_model, equal_torque, 500 Hz'."""
    from pipeline.report.escape import md_text

    sensing = "ideal sensing" if meta.get("sensing") == "ideal" else f"ADC + {md_text(meta.get('estimator'))}"
    return (f"{md_text(meta.get('source', 'simulation'))}, {md_text(meta.get('model'))} model, {sensing}, "
            f"{md_text(meta.get('allocation'))}, {meta.get('rate_hz'):g} Hz")


def trial_source(ts: TrialSet) -> str:
    """'virtual rig VRIG-01, firmware 0.1.0, 2026-12-13 04:31 UTC, fd, equal_torque'."""
    law = next(iter(ts.results))
    res, metas = ts.results[law], ts.metas.get(law) or [{}]
    src = res.get("source", {})
    from pipeline.report.escape import md_text

    kind = {"virtual_rig": "virtual rig", "hardware": "hardware"}.get(src.get("kind"), md_text(src.get("kind", "?")))
    when = md_text(str(metas[0].get("started_utc") or "?").replace("T", " ")[:16])
    return (f"{kind} {md_text(src.get('rig_id', ''))}, firmware {md_text(src.get('firmware', '?'))}, captured "
            f"{when} UTC, estimator {md_text(res.get('estimator'))}, {md_text(res.get('allocation'))}")


def repo_root(start: Path | None = None) -> Path:
    """The project folder (the one holding ``dvc.yaml``) at or above ``start`` (default: cwd)."""
    here = Path(start or Path.cwd()).resolve()
    for p in (here, *here.parents):
        if (p / "dvc.yaml").exists():
            return p
    raise UserError(f"{here}: not inside the project (no dvc.yaml above)")


def require(root: Path, *paths: str) -> None:
    """Raise a one-line error naming the first missing pipeline output (run `dvc repro`)."""
    for p in paths:
        if not (root / p).exists():
            raise UserError(f"{root / p}: missing; run `dvc repro` first")
