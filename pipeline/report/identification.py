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


Z95 = 1.959964  # two-sided 95 % normal quantile: the bands' half-width in standard deviations


def step_band(motor: Mapping[str, Any], t_s: np.ndarray) -> dict[str, np.ndarray]:
    """The identified first-order step response on ``t_s`` [s] and its two 95 % bands [rad/s].

    ``w(t) = w0 + (K V - w0)(1 - exp(-(t - t0)/tau))`` for the fit's first step
    (``t0`` the step plus the dead time). ``confidence``: the half-width from K
    and tau's standard errors (independent, first order): where the mean
    response lies. ``prediction``: with the residuals' RMS added in quadrature:
    where a recorded sample lies.
    """
    st = (motor.get("steps") or [{}])[0]
    v = float(st.get("v_after_V", 6.0))
    w0 = float(st.get("w0_rad_s", 0.0) or 0.0)
    t0 = float(st.get("t_step_s", 1.0)) + float(motor.get("dead_time", 0.0))
    K, tau = float(motor["K"]), float(motor["tau"])
    sK, s_tau = float(motor.get("K_stderr") or 0.0), float(motor.get("tau_stderr") or 0.0)
    x = np.clip(np.asarray(t_s, dtype=float) - t0, 0.0, None)
    e = np.exp(-x / tau)
    w = w0 + (K * v - w0) * (1 - e)
    sd_curve = np.sqrt((v * (1 - e) * sK) ** 2 + ((K * v - w0) * e * x / tau ** 2 * s_tau) ** 2)
    noise = float(motor.get("rmse_rad_s") or 0.0)
    return {"omega_rad_s": w, "confidence": Z95 * sd_curve,
            "prediction": Z95 * np.sqrt(sd_curve ** 2 + noise ** 2)}


def step_band_caption(motor: Mapping[str, Any], step_frame: pd.DataFrame | None) -> str:
    """The bands' widths beside the residuals' spread, and the share of samples inside the prediction band."""
    noise = float(motor.get("rmse_rad_s") or 0.0)
    if step_frame is None or "omega_rad_s" not in step_frame:
        return "No recording to set the residual against."
    t = step_frame["t_s"].to_numpy()
    b = step_band(motor, t)
    r = step_frame["omega_rad_s"].to_numpy() - b["omega_rad_s"]
    inside = float(np.mean(np.abs(r) <= b["prediction"]))
    worst = int(np.nanargmax(np.abs(r)))
    t_step = float((motor.get("steps") or [{}])[0].get("t_step_s", 1.0))
    model = motor.get("model", "first")
    return (f"Confidence band at most ±{b['confidence'].max():.2g} rad/s: it bounds the mean response, not the "
            f"samples; prediction band ±{b['prediction'].max():.2g} rad/s (residual RMS {noise:.3g} rad/s added). "
            f"{100 * inside:.1f} % of the {r.size} samples lie inside the prediction band (95 % expected); the "
            f"largest residual, {r[worst]:+.2g} rad/s, {t[worst] - t_step:+.3f} s from the step"
            + (" (the recorded speed behind the model)" if r[worst] < 0 else " (the recorded speed ahead of the model)")
            + "." + ("" if model == "first" else
                                 f" The curve is first order with the {model} fit's K and tau."))


def step_band_figure(motor: Mapping[str, Any], step_frame: pd.DataFrame | None, stem: Path,
                     source_label: str) -> list[Path]:
    """The identified motor's step response over its recording; below, the residual in its two bands.

    The 95 % confidence band (the parameters' standard errors) is where the
    mean response lies; the 95 % prediction band adds the residuals' noise and is
    where a sample lies (:func:`step_band`). Every residual is drawn, the
    step's transient included.
    """
    import matplotlib.pyplot as plt

    from pipeline.plotstyle import COLUMN_WIDTH_IN, paper_style, save

    st = (motor.get("steps") or [{}])[0]
    t_end = float(step_frame["t_s"].iloc[-1]) if step_frame is not None else \
        float(st.get("t_step_s", 1.0)) + 6 * float(motor["tau"])
    t = np.linspace(0.0, t_end, 1200)
    b = step_band(motor, t)
    recorded = step_frame is not None and "omega_rad_s" in step_frame
    with paper_style():
        fig, (ax, axr) = plt.subplots(2, 1, figsize=(COLUMN_WIDTH_IN, 3.2), sharex=True,
                                      gridspec_kw={"height_ratios": [2.0, 1.5], "hspace": 0.32})
        if recorded:
            ax.plot(step_frame["t_s"], step_frame["omega_rad_s"], color="0.65", lw=0.8, label=f"recorded, {source_label}")
        ax.plot(t, b["omega_rad_s"], color="black", lw=0.9, ls="--",
                label=f"identified: K = {motor['K']:.4g} rad/(V s), τ = {motor['tau']:.3g} s")
        ax.set_ylabel("wheel speed [rad/s]")
        ax.set_xlim(0, t_end)
        ax.legend(loc="lower right", fontsize=6)
        axr.fill_between(t, -b["prediction"], b["prediction"], color="0.85", lw=0, zorder=1,
                         label=f"95 % prediction (±{b['prediction'].max():.2g} rad/s)")
        axr.fill_between(t, -b["confidence"], b["confidence"], color="black", lw=0, zorder=3,
                         label=f"95 % confidence (±{b['confidence'].max():.2g})")
        if recorded:
            tr = step_frame["t_s"].to_numpy()
            resid = step_frame["omega_rad_s"].to_numpy() - step_band(motor, tr)["omega_rad_s"]
            axr.plot(tr, resid, color="0.45", lw=0.3, label="residual", zorder=2)
        axr.set_ylabel("recorded − model\n[rad/s]")
        axr.set_xlabel("Time [s]")
        axr.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), fontsize=5.5, ncol=3, borderaxespad=0.1)
        fig.align_ylabels((ax, axr))
        return save(fig, stem)
