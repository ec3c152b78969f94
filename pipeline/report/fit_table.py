"""The report's identification section: "identified vs paper" table and the fit figures' captions.

Reads the fit stages' JSON (``rwp fit friction``, ``rwp fit motor``), writes
``tables/identified_vs_paper.{csv,md}`` and returns the Markdown for
``report.md`` around the fit figures (drawn by ``rwp fit figures``, which checks
the recordings against the fits' sha256). Where a recording's sidecar carries
the truth (``rwp synth``'s do), the table shows it too.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.errors import UserError
from pipeline.atomic_files import write_csv, write_text


def _load(path: Path) -> dict[str, Any]:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise UserError(f"{path}: cannot read the fit ({exc})") from None


def _fmt(v: float | None, se: float | None = None) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    s = f"{v:.4g}"
    return s + (f" ± {se:.2g}" if se is not None and math.isfinite(se) else "")


def rows(friction: dict[str, Any] | None, motor: dict[str, Any] | None) -> list[dict[str, Any]]:
    """One row per parameter: identified value, stderr or assumption, paper value, truth if known."""
    out = []

    def row(name, unit, value, se, paper, truth, basis, truth_note=""):
        rel = (value - paper) / paper if paper not in (None, 0) else None
        z = (value - paper) / se if (paper is not None and se) else None
        out.append({"parameter": name, "unit": unit, "identified": value, "stderr": se, "paper": paper,
                    "truth": truth, "truth_note": truth_note, "identified_minus_paper_rel": rel, "z_vs_paper": z,
                    "basis": basis})

    if friction:
        truth = (friction["drops"][0].get("meta") or {}).get("truth", {}) if friction.get("drops") else {}
        hyp = friction["wheel_hypotheses"]
        paper_I = hyp["I_locked"] if friction["wheels"] == "locked" else hyp["I_free"]
        basis = f"{friction['n_drops']} drop test(s), joint fit"
        apparent = truth.get("Cv_apparent")
        note = (f" (apparent {apparent:.4g}: + 2 b of wheel drag)"
                if apparent is not None and truth.get("Cv") is not None and apparent != truth["Cv"] else "")
        row("Cv", "N m s/rad", friction["Cv"], friction["Cv_stderr"], friction["paper"]["Cv"], truth.get("Cv"),
            basis, note)
        row("Cc", "N m", friction["Cc"], friction["Cc_stderr"], friction["paper"]["Cc"], truth.get("Cc"), basis)
        row(f"I (wheels {friction['wheels']})", "kg m^2", friction["I"], friction["I_stderr"], paper_I,
            truth.get("I"), "G from the masses; paper column: the masses' value")
    if motor:
        truth = (motor["steps"][0].get("meta") or {}).get("truth", {}) if motor.get("steps") else {}
        p = motor["paper"]
        basis = f"wheel {motor['wheel']}, {len(motor['steps'])} step(s)"
        row("K", "rad/(V s)", motor["K"], motor["K_stderr"], p["K"], truth.get("K"), basis)
        row("tau", "s", motor["tau"], motor["tau_stderr"], p["tau"], truth.get("tau"), basis)
        row("dead time", "s", motor["dead_time"], motor["dead_time_stderr"], None, truth.get("dead_time"), basis)
        row("Kt", "N m/A", motor["Kt"], motor.get("Kt_stderr"), p["Kt"], truth.get("Kt"),
            motor.get("Kt_assumption", "from K, tau and the measured Ra"))
        row("Kv", "V s/rad", motor["Kv"], None, p["Kv"], truth.get("Kv"), motor.get("Kv_assumption", ""))
        row("Ra", "ohm", motor["Ra"], motor.get("Ra_stderr"), p["Ra"], truth.get("Ra"),
            "measured" if motor.get("Ra_assumption") == "measured" else "Ra = Kt tau / (K J)")
        row("b", "N m s/rad", motor["b"], motor["b_stderr"], None, truth.get("b"), "b = (J / tau)(1 - K Kv)")
    return out


def markdown_table(table: list[dict[str, Any]]) -> str:
    has_truth = any(r["truth"] is not None for r in table)
    head = "| parameter | identified ± stderr | paper | identified - paper |" + (" truth (simulation) |" if has_truth else "")
    lines = [head, "|---|---|---|---|" + ("---|" if has_truth else "")]
    for r in table:
        rel = r["identified_minus_paper_rel"]
        diff = "-" if rel is None else f"{100 * rel:+.1f}%" + (
            f" ({r['z_vs_paper']:+.0f} stderr)" if r["z_vs_paper"] is not None and abs(r["z_vs_paper"]) < 1e6 else "")
        line = (f"| {r['parameter']} [{r['unit']}] | {_fmt(r['identified'], r['stderr'])} | {_fmt(r['paper'])} "
                f"| {diff} |")
        if has_truth:
            line += f" {_fmt(r['truth'])}{r['truth_note']} |"
        lines.append(line)
    return "\n".join(lines)


def identification_section(friction_path: Path | None, motor_path: Path | None, figs: list[Path],
                           tab_dir: Path, out_dir: Path) -> str:
    """Write the table; return the section's Markdown, citing the fit figures ``figs`` (under ``out_dir``)."""
    friction = _load(friction_path) if friction_path else None
    motor = _load(motor_path) if motor_path else None
    table = rows(friction, motor)
    write_csv(tab_dir / "identified_vs_paper.csv", pd.DataFrame(table))
    md_table = markdown_table(table)
    write_text(tab_dir / "identified_vs_paper.md", md_table + "\n")
    lines = ["## Identification: identified vs paper", ""]
    if friction:
        src = ", ".join(Path(s["file"]).name for s in friction["sources"])
        lines.append(f"Friction from drop tests ({src}; source: "
                     f"{_source_kind(friction['drops'][0].get('meta'))}), wheels "
                     f"**{friction['wheels']}** ({friction.get('wheels_verdict', 'supported')}; I {100 * friction['wheel_hypotheses']['rel_dev_free']:+.1f}% "
                     f"from free, {100 * friction['wheel_hypotheses']['rel_dev_locked']:+.1f}% from locked), "
                     f"RMS error {friction['rmse_deg']:.3g} deg over {friction['n_samples']} samples."
                     + "".join(f" Note: {n}." for n in friction.get("notes", [])))
    if motor:
        lines.append(f"Motor from {len(motor['steps'])} clamped-rod step(s) on wheel {motor['wheel']}: "
                     f"K Kv = {motor['K_Kv']:.3f} (at most 1), drag ratio b / (Kt Kv / Ra) = "
                     f"{motor['drag_ratio']:.2f}; derived values rest on: {motor['assumption']}.")
    lines += ["", "Uncertainties are 1 standard error from the fit's Jacobian scaled by the residual "
              "(friction: with the residuals' correlation, Newey-West). With free wheels, bearing drag "
              "between wheel and rod adds to the rod's apparent Cv.", "", md_table, ""]
    for path in figs:
        if path.suffix == ".png":
            what = ("Paper Fig. 2: the drop test, — experimental, - - - numerical (the fitted model), residual below"
                    if path.stem.startswith("fig2") else
                    "The motor step: — experimental wheel speed, - - - first-order fit, residual below")
            fit = friction if path.stem.startswith("fig2") else motor
            src = ", ".join(f"{Path(s['file']).name} ({_source_kind((fit.get('drops') or fit.get('steps') or [{}])[0].get('meta'))})"
                            for s in fit["sources"])
            lines += [f"![{path.stem}]({path.relative_to(out_dir).as_posix()})", "",
                      f"*{what}. Source: {src}. Files: `figures/{path.name}`, `figures_pdf/{path.stem}.pdf`.*", ""]
    return "\n".join(lines)


def _source_kind(meta: dict[str, Any] | None) -> str:
    """'virtual rig' or 'hardware' (or the recording's own words) from a sidecar's ``source``."""
    src = (meta or {}).get("source", "recording")
    if isinstance(src, dict):
        kind = src.get("kind", "recording")
        return {"virtual_rig": "virtual rig", "hardware": "hardware"}.get(kind, str(kind))
    return str(src)
