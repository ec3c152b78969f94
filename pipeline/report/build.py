"""``rwp report``: the paper's tables and figures from the pipeline's outputs.

Reads the simulate stage's recordings (``<law>.csv`` with ``<law>.meta.json``)
and writes under the output folder: ``tables/`` (CSV, Markdown, LaTeX),
``figures/`` (PNG, PDF), ``metrics.json`` (DVC metrics) and ``report.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.errors import UserError
from pipeline.io import write_json, write_text
from pipeline.report import figures, tables

LAWS = ("smc", "pd", "pid")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sim-dir", type=Path, default=Path("data/processed/sim"),
                   help="the simulate stage's output folder")
    p.add_argument("--out", type=Path, default=Path("reports"), help="report folder")
    p.add_argument("--friction", type=Path, help="identified friction (rwp fit friction's JSON)")
    p.add_argument("--motor", type=Path, help="identified motor (rwp fit motor's JSON)")
    p.add_argument("--firmware-timing", type=Path, default=Path("data/processed/firmware_timing.json"),
                   help="benchmarks/bench_firmware.py --out result: adds the firmware section if present")


def source_label(cfg: dict[str, Any]) -> str:
    """Short provenance of a run: 'simulation, lagrange, ideal sensing, 500 Hz'."""
    sensing = "ideal sensing" if cfg.get("sensing") == "ideal" else f"ADC + {cfg.get('estimator')}"
    return f"{cfg.get('source', '?')}, {cfg.get('model')}, {sensing}, {cfg.get('rate_hz'):g} Hz"


def load_runs(folder: Path) -> tuple[dict[str, pd.DataFrame], dict[str, dict[str, Any]]]:
    runs, metas = {}, {}
    for law in LAWS:
        csv, meta = folder / f"{law}.csv", folder / f"{law}.meta.json"
        if not csv.exists():
            continue
        if not meta.exists():
            raise UserError(f"{meta}: missing (every recording needs its provenance sidecar)")
        try:
            runs[law] = pd.read_csv(csv)
            metas[law] = json.loads(meta.read_text())
        except (ValueError, pd.errors.ParserError) as exc:
            raise UserError(f"{csv}: unreadable ({exc})") from None
    if not runs:
        raise UserError(f"{folder}: no recordings (<law>.csv) found; run `rwp simulate --out-dir {folder}`")
    return runs, metas


def _firmware_section(path: Path | None) -> str:
    """The firmware timing section (pipeline.rig.firmware_report) if ``path`` exists, else ''."""
    if path is None or not path.exists():
        return ""
    from pipeline.rig.firmware_report import markdown

    try:
        return "\n" + markdown(json.loads(path.read_text()))
    except (ValueError, KeyError, TypeError) as exc:
        raise UserError(f"{path}: not a firmware timing result ({exc})") from None


def run(args: argparse.Namespace) -> int:
    runs, metas = load_runs(args.sim_dir)
    firmware_md = _firmware_section(getattr(args, "firmware_timing", None))
    out: Path = args.out
    fig_dir, tab_dir = out / "figures", out / "tables"
    first = metas[next(iter(metas))]
    source = source_label(first)
    metrics = {law: m["metrics"] for law, m in metas.items()}

    t1, md1 = tables.write_table("table1", metrics, "simulation", tab_dir, "table1_simulation")
    t2, md2 = tables.write_table("table2", metrics, "simulation", tab_dir, "table2_simulation")
    figs = []
    figs += figures.fig5_angle(runs, source, fig_dir / "fig5_angle_simulation")
    figs += figures.fig6_voltage(runs, "alpha", source, fig_dir / "fig6a_v_alpha_simulation")
    figs += figures.fig6_voltage(runs, "beta", source, fig_dir / "fig6b_v_beta_simulation")
    if "smc" in runs:
        gamma = metas["smc"]["gains"]["gamma"]
        figs += figures.fig7_phase(runs["smc"], gamma, source, fig_dir / "fig7_phase_simulation")
        figs += figures.fig8_sigma(runs["smc"], source, fig_dir / "fig8_sigma_simulation")

    write_json(out / "metrics.json", {"simulation": {
        law: {k: m[k] for k in ("iae", "itae", "rms_v_alpha", "rms_v_beta", "settle_time",
                                "overshoot_deg", "final_error_deg")}
        for law, m in metrics.items()}})
    md = _markdown(metas, source, md1, md2, figs, out)
    if getattr(args, "friction", None) or getattr(args, "motor", None):
        from pipeline.identify.report_section import identification_section

        ident_md, ident_figs = identification_section(args.friction, args.motor, fig_dir, tab_dir, out)
        md += "\n" + ident_md
        figs += ident_figs
    md += firmware_md
    write_text(out / "report.md", md)
    from pipeline.report.html import render

    write_text(out / "report.html", render(md, out, "2-RWP report"))
    print(f"report: {out / 'report.html'} and report.md, {len(figs) // 2} figures, 2 tables")
    return 0


def _markdown(metas: dict[str, dict], source: str, md1: str, md2: str, figs: list[Path], out: Path) -> str:
    lines = ["# Two-reaction-wheel pendulum: simulation report", "",
             f"Source of every number below: **{source}**.", ""]
    lines.append("| controller | gains | allocation | thdd_hat | voltage law |")
    lines.append("|---|---|---|---|---|")
    for law, m in metas.items():
        gains = ", ".join(f"{k} = {v:g}" for k, v in m["gains"].items())
        lines.append(f"| {law.upper()} | {gains} | {m['allocation']} | {m['thdd']} | {m['voltage_law']} |")
    lines += ["", "Published values are the paper's **experimental** Tables 1-2, shown for reference, "
              "never as a target (units per model.md section 8: deg s, deg s^2, V).", "",
              md1, "", md2, ""]
    for path in figs:
        if path.suffix == ".png":
            lines += [f"![{path.stem}]({path.relative_to(out).as_posix()})", ""]
    return "\n".join(lines)
