"""Identification checked against what it should recover.

On the virtual rig the truth is known (``params.yaml`` ``virtual_rig.truth``
over the nominal values, as ``rwp model evidence`` writes it): each parameter gets truth, identified value,
standard error and ``z = (identified - truth) / stderr``, with the paper's
value beside it for reference (no z: the paper's rig is another rig). On
hardware there is no truth; the table shows the paper's values and, when
``report.previous_fit`` names one, the previous fit (the re-fit report,
:mod:`pipeline.report.refit`).

Also the identified motor's step response with its uncertainty band (the
fit's K and tau standard errors, propagated to the curve).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from pipeline.errors import UserError
from pipeline.report.tables import write_frame

UNITS = {"Cv": "N m s/rad", "Cc": "N m", "Cq": "N m s²/rad²", "I": "kg m²", "K": "rad/(V s)", "tau": "s",
         "dead time": "s", "Kt": "N m/A", "Kv": "V s/rad", "Ra": "ohm", "b": "N m s/rad"}


def truth_values(truth: Mapping[str, Any], wheels: str = "free", wheel: int = 2) -> dict[str, float]:
    """The virtual rig's true values of what the fits estimate, for the fits' wheel condition and wheel.

    ``truth``: ``rwp model evidence``'s ``truth`` (:func:`pipeline.model.evidence.truth_as_fitted`):
    the rod's apparent viscous friction and inertia per wheel condition (free wheels add
    about ``2 b`` of bearing drag, docs/model.md section 3), each wheel's ``K`` and ``tau``
    (section 4), and the rest in common.
    """
    try:
        return {**truth["wheels"][wheels], **truth["common"], **truth["wheel"][str(wheel)]}
    except KeyError as exc:
        raise UserError(f"model evidence: the truth has no {exc} (rerun rwp model evidence)") from None


def fitted(friction: Mapping[str, Any] | None, motor: Mapping[str, Any] | None) -> dict[str, tuple]:
    """``{parameter: (value, stderr or None, basis)}`` from the fits' JSON (absent keys left out)."""
    out: dict[str, tuple] = {}
    if friction:
        out["Cv"] = (friction["Cv"], friction.get("Cv_stderr"), "drop fit")
        out["Cc"] = (friction["Cc"], friction.get("Cc_stderr"), "drop fit")
        if friction.get("model") == "vcq" or friction.get("Cq"):
            out["Cq"] = (friction.get("Cq", 0.0), friction.get("Cq_stderr"), "drop fit")
        out["I"] = (friction["I"], friction.get("I_stderr"), f"drop fit, wheels {friction.get('wheels', '?')}")
    if motor:
        out["K"] = (motor["K"], motor.get("K_stderr"), "step fit")
        out["tau"] = (motor["tau"], motor.get("tau_stderr"), "step fit")
        if "dead_time" in motor:
            out["dead time"] = (motor["dead_time"], motor.get("dead_time_stderr"), "step fit")
        out["Kt"] = (motor["Kt"], motor.get("Kt_stderr"), "assumed: rated no-load speed"
                     if not motor.get("Kt_stderr") else "derived")
        out["Kv"] = (motor["Kv"], motor.get("Kv_stderr"), "assumed: rated no-load speed"
                     if not motor.get("Kv_stderr") else "derived")
        out["Ra"] = (motor["Ra"], motor.get("Ra_stderr"), "derived from K, tau, Kv")
        out["b"] = (motor["b"], motor.get("b_stderr"), "derived from K, tau, Kv")
    return out


def paper_values(friction: Mapping[str, Any] | None, motor: Mapping[str, Any] | None) -> dict[str, float]:
    out: dict[str, float] = {}
    if friction:
        out.update({k: v for k, v in (friction.get("paper") or {}).items() if k in ("Cv", "Cc")})
        hyp = friction.get("wheel_hypotheses") or {}
        key = "I_locked" if friction.get("wheels") == "locked" else "I_free"
        if key in hyp:
            out["I"] = hyp[key]
    if motor:
        out.update({k: v for k, v in (motor.get("paper") or {}).items() if k in ("K", "tau", "Kt", "Kv", "Ra")})
    return out


def _z(value: float, se: float | None, ref: float | None, ref_se: float | None = None) -> float | None:
    if ref is None or not se:
        return None
    s = math.hypot(se, ref_se or 0.0)
    return (value - ref) / s if s > 0 else None


def table_rows(friction, motor, truth: Mapping[str, float] | None,
               previous: Mapping[str, tuple] | None = None) -> list[dict[str, Any]]:
    """One row per fitted parameter: truth or previous fit, identified, stderr, z, the paper's value."""
    fit, paper = fitted(friction, motor), paper_values(friction, motor)
    rows = []
    for name, (value, se, basis) in fit.items():
        row = {"parameter": name, "unit": UNITS.get(name, ""), "identified": value, "stderr": se, "basis": basis}
        if truth is not None:
            tv = truth.get(name)
            row["truth"] = tv
            row["z_vs_truth"] = _z(value, se, tv)
        if previous is not None:
            pv = previous.get(name)
            row["previous"] = pv[0] if pv else None
            row["previous_stderr"] = pv[1] if pv else None
            row["z_vs_previous"] = _z(value, se, pv[0], pv[1]) if pv else None
        row["paper"] = paper.get(name)
        rows.append(row)
    return rows


def _g(v: Any, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def markdown(rows: list[dict[str, Any]], caption: str) -> str:
    """The table as the report prints it (the CSV keeps every digit)."""
    truth = any("truth" in r for r in rows)
    prev = any("previous" in r for r in rows)
    head = ["parameter"] + (["truth"] if truth else []) + (["previous fit"] if prev else []) + \
        ["identified", "stderr", "z"] + ["paper (for reference)"]
    lines = [f"**{caption}**", "", "| " + " | ".join(head) + " |", "|:---|" + "---:|" * (len(head) - 1)]
    for r in rows:
        z = r.get("z_vs_truth") if truth else r.get("z_vs_previous")
        cells = [f"{r['parameter']} [{r['unit']}]"]
        if truth:
            cells.append(_g(r.get("truth")))
        if prev:
            cells.append(_g(r.get("previous")) + (f" ± {_g(r['previous_stderr'], 2)}" if r.get("previous_stderr") else ""))
        cells += [_g(r["identified"]), _g(r["stderr"], 2) if r["stderr"] else r["basis"],
                  f"{z:+.1f}" if z is not None else "-", _g(r.get("paper"))]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_table(rows: list[dict[str, Any]], caption: str, tab_dir: Path) -> str:
    """``tables/identified_vs_truth.{csv,md,tex}``; returns the Markdown."""
    md = markdown(rows, caption)
    write_frame(pd.DataFrame(rows), caption, tab_dir, "identified_vs_truth")
    from pipeline.atomic_files import write_text

    write_text(tab_dir / "identified_vs_truth.md", md)   # the report's layout, not the CSV's
    return md


def step_band_figure(motor: Mapping[str, Any], step_frame: pd.DataFrame | None, stem: Path,
                     source_label: str) -> list[Path]:
    """The identified motor's response to its step with a 2-standard-error band, the recording behind.

    The band propagates the fit's K and tau standard errors (independent,
    first order) to the curve ``w(t) = K V (1 - exp(-(t - t0)/tau))``.
    """
    import matplotlib.pyplot as plt

    from pipeline.plotstyle import COLUMN_WIDTH_IN, paper_style, save

    st = (motor.get("steps") or [{}])[0]
    v = float(st.get("v_after_V", 6.0))
    t0 = float(st.get("t_step_s", 1.0)) + float(motor.get("dead_time", 0.0))
    K, tau = motor["K"], motor["tau"]
    sK, st_ = motor.get("K_stderr") or 0.0, motor.get("tau_stderr") or 0.0
    t_end = float(step_frame["t_s"].iloc[-1]) if step_frame is not None else t0 + 6 * tau
    t = np.linspace(0.0, t_end, 1200)
    x = np.clip(t - t0, 0.0, None)
    e = np.exp(-x / tau)
    w = K * v * (1 - e)
    dw_dK = v * (1 - e)
    dw_dtau = -K * v * e * x / tau ** 2
    band = 2 * np.sqrt((dw_dK * sK) ** 2 + (dw_dtau * st_) ** 2)
    with paper_style():
        fig, (ax, axr) = plt.subplots(2, 1, figsize=(COLUMN_WIDTH_IN, 3.0), sharex=True,
                                      gridspec_kw={"height_ratios": [2.2, 1.3], "hspace": 0.28})
        if step_frame is not None and "omega" in step_frame:
            ax.plot(step_frame["t_s"], step_frame["omega_rad_s"], color="0.65", lw=0.8, label=f"recorded, {source_label}")
        ax.plot(t, w, color="black", lw=0.9, ls="--", label=f"identified: K = {K:.4g} rad/(V s), τ = {tau:.3g} s")
        ax.set_ylabel("wheel speed [rad/s]")
        ax.set_xlim(0, t_end)
        ax.legend(loc="lower right", fontsize=6)
        axr.fill_between(t, -band, band, color="0.45", alpha=0.8, lw=0.6, edgecolor="0.2", zorder=3,
                         label=f"model ±2 std. errors (at most ±{band.max():.2g} rad/s)")
        if step_frame is not None and "omega" in step_frame:
            tr = step_frame["t_s"].to_numpy()
            model_at = np.interp(tr, t, w)
            axr.plot(tr, step_frame["omega_rad_s"].to_numpy() - model_at, color="0.7", lw=0.3, label="residual", zorder=2)
            lim = 1.2 * max(float(np.nanpercentile(np.abs(step_frame["omega_rad_s"].to_numpy() - model_at), 99)),
                            float(band.max()))
            axr.set_ylim(-lim, lim)
        axr.set_ylabel("recorded − model\n[rad/s]")
        axr.set_xlabel("Time [s]")
        axr.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), fontsize=5.5, ncol=2, borderaxespad=0.1)
        fig.align_ylabels((ax, axr))
        return save(fig, stem)
