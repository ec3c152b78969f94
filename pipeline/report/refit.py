"""The re-fit report: a rebuilt rig's new friction or motor fit against the previous one.

The previous fit is a saved fit JSON (``params.yaml`` ``report.previous_fit``,
or ``rwp report --previous-friction/--previous-motor``). Per parameter the
section shows both values with their standard errors and
``z = (new - previous) / sqrt(se_new^2 + se_previous^2)``; a change is
significant beyond ``SIGNIFICANT_Z``. What the change does to the retuned
controllers comes from two simulations a pipeline stage ran (the report
simulates nothing): the retuned laws on the new model (the ``tuned``
simulation set) and on the previous one (``--previous-sim-dir``). Retuning is
advised when a change is significant and an index of a retuned law differs by
more than ``RETUNE_REL`` between the two models, or a law falls on the new one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import pandas as pd

from pipeline.report.identification import UNITS, fitted
from pipeline.report.loaders import LAWS, load_sim_set
from pipeline.report.tables import ROW_NAME, write_frame

SIGNIFICANT_Z = 2.0
RETUNE_REL = 0.10      # an index 10 % worse on the new model is worth a retuning run
INDICES = (("iae", "IAE [deg s]"), ("itae", "ITAE [deg s²]"), ("rms_v", "RMS(V) [V]"))


def parameter_rows(new: Mapping[str, Any], previous: Mapping[str, Any]) -> list[dict[str, Any]]:
    """New against previous fit, parameter by parameter (only the fits given in both)."""
    a = fitted(previous.get("friction") if previous.get("friction") else None,
               previous.get("motor") if previous.get("motor") else None)
    b = fitted(new.get("friction") if previous.get("friction") else None,
               new.get("motor") if previous.get("motor") else None)
    rows = []
    for name, (v, se, _) in b.items():
        if name not in a:
            continue
        pv, pse, _ = a[name]
        s = ((se or 0.0) ** 2 + (pse or 0.0) ** 2) ** 0.5
        z = (v - pv) / s if s > 0 else None
        rows.append({"parameter": name, "unit": UNITS.get(name, ""), "previous": pv, "previous stderr": pse,
                     "new": v, "new stderr": se, "change": (v - pv) / pv if pv else None, "z": z,
                     "significant": "yes" if z is not None and abs(z) > SIGNIFICANT_Z else
                     ("no" if z is not None else "no stderr")})
    return rows


def _indices(meta: Mapping[str, Any]) -> dict[str, float]:
    m = meta["metrics"]
    return {"iae": m["iae"], "itae": m["itae"], "rms_v": 0.5 * (m["rms_v_alpha"] + m["rms_v_beta"]),
            "fell": bool(m.get("fell", False))}


def controller_rows(new_set, old_set) -> list[dict[str, Any]]:
    """The retuned laws' simulated indices on the previous and on the new model."""
    rows = []
    for law in LAWS:
        if law not in new_set.metas or law not in old_set.metas:
            continue
        n, o = _indices(new_set.metas[law]), _indices(old_set.metas[law])
        row = {"Controller": ROW_NAME[law]}
        for key, label in INDICES:
            row[f"{label} previous"] = o[key]
            row[f"{label} new"] = n[key]
            row[f"{label} change"] = n[key] / o[key] - 1 if o[key] else float("nan")
        row["falls on new model"] = "yes" if n["fell"] else "no"
        rows.append(row)
    return rows


def advice(params_rows: list[dict], ctrl_rows: list[dict]) -> tuple[bool, str]:
    """Whether to retune, and why, in one line."""
    significant = [r["parameter"] for r in params_rows if r["significant"] == "yes"]
    if not significant:
        return False, "no parameter changed significantly: the retuned gains stand"
    worse = []
    for r in ctrl_rows:
        if r["falls on new model"] == "yes":
            worse.append(f"{r['Controller']} falls")
        for _, label in INDICES:
            ch = r[f"{label} change"]
            if ch == ch and ch > RETUNE_REL:
                worse.append(f"{r['Controller']} {label.split(' [')[0]} {100 * ch:+.0f}%")
    if not ctrl_rows:
        return True, (f"{', '.join(significant)} changed significantly and the retuned laws were not simulated "
                      "on both models: retune to be safe")
    if worse:
        return True, f"{', '.join(significant)} changed significantly and " + "; ".join(worse) + ": retune"
    return False, (f"{', '.join(significant)} changed significantly, but no index of a retuned law worsens by more "
                   f"than {100 * RETUNE_REL:.0f}%: retuning optional")


def section(new: Mapping[str, Any], previous: Mapping[str, Any], sims: Mapping[str, Any],
            previous_sim_dir: Path | None, tab_dir: Path, ids: Mapping[str, str]) -> tuple[str, dict]:
    """Markdown of the re-fit section and its numbers for metrics.json."""
    prows = parameter_rows(new, previous)
    md = ["## Re-fit against the previous fit", ""]
    cite = ", ".join(v for k, v in ids.items() if k.startswith(("fit:", "prev:")))
    def g(v, se):
        return "-" if v is None else f"{v:.4g}" + (f" ± {se:.2g}" if se else "")

    shown = pd.DataFrame([{"parameter": f"{r['parameter']} [{r['unit']}]",
                           "previous": g(r["previous"], r["previous stderr"]), "new": g(r["new"], r["new stderr"]),
                           "change": "-" if r["change"] is None else f"{100 * r['change']:+.1f}%",
                           "z": "-" if r["z"] is None else f"{r['z']:+.1f}", "significant": r["significant"]}
                          for r in prows])
    caption = (f"New fit against the previous one (1 standard error each); significant when |z| > "
               f"{SIGNIFICANT_Z:g}. Source: {cite}")
    md.append(write_frame(shown, caption, tab_dir, "refit_parameters"))
    write_frame(pd.DataFrame(prows), caption, tab_dir, "refit_parameters_values")   # every digit
    crows = []
    if previous_sim_dir is not None and Path(previous_sim_dir).is_dir() and "tuned" in sims:
        old = load_sim_set(Path(previous_sim_dir), "previous")
        crows = controller_rows(sims["tuned"], old)
        if crows:
            md += ["", write_frame(pd.DataFrame(crows), "The retuned laws simulated on the previous and on the new "
                                   "model (rig sensing); change = new / previous - 1. Source: "
                                   + ", ".join(v for k, v in ids.items() if k == "sim:tuned") + " and the "
                                   "previous-fit simulation", tab_dir, "refit_controllers")]
    retune, why = advice(prows, crows)
    md += ["", f"**Retuning {'advised' if retune else 'not needed'}:** {why}.", ""]
    return "\n".join(md), {"parameters": prows, "controllers": crows, "retune": retune, "why": why}
