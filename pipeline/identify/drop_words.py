"""The friction fit in words: each fault of the log, the verdict's one-line reason, the notes and the method.

:mod:`pipeline.identify.drop_faults` finds the faults and :mod:`pipeline.identify.drop_verdict`
decides the verdict, both as values; this is the one place the fit's numbers become the sentences
``friction.json`` holds (``verdict_reason``, each fault's ``reason``, the ``notes``, and how the
stderrs, the model and the solver were made): what was found, its evidence, and the remedy.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any, cast

from pipeline.identify import drop_stats as ds
from pipeline.identify.drop_faults import Finding
from pipeline.identify.drop_verdict import DragEvidence, FrictionVerdict

RULED_OUT = ("not explained by an angle scale error, a non-linear sensor, a stalled time base or a push at "
             "release (each tested)")


def describe(f: Finding, rms_rad: float) -> str:
    """The fault in words: what it is, its evidence, and the remedy."""
    after = (f"; the residual falls from {math.degrees(rms_rad):.3g} to {math.degrees(f.rmse_after_rad):.3g} deg "
             "allowing for it") if f.rmse_after_rad is not None else ""
    z = f", z = {f.z:.0f}" if f.z is not None else ""
    stderr = cast(float, f.estimate_stderr)     # set for an angle scale, the one kind that prints it
    if f.kind == "angle_scale":
        return (f"the angle scale is off: the swings' period-amplitude relation says the reading is "
                f"{1 + f.estimate:.4f} x the angle ({100 * f.estimate:+.2f} +- {100 * stderr:.2g}%{z}{after}): "
                "check the sensor's counts per degree (a logger's integer counts-per-degree, a converter's unit); "
                "rwp ingest --angle-scale corrects a log")
    if f.kind == "sensor_nonlinear":
        ev = f.evidence
        asym = (f" (about {ev['about']}: one side's amplitude {ev['amplitude_ratio']:.3g} x the other's, its "
                f"half-period {ev['half_period_ratio']:.3g} x)") if ev else ""
        return (f"the angle sensor is non-linear: its reading bends differently on the two sides of rest{asym}"
                f"{z}{after}: calibrate it against known angles (a protractor, a lookup table from reading to "
                "angle) or centre its magnet on the axis; recording more swings cannot help")
    if f.kind == "time_stall":
        return (f"the time base stalls at t = {f.at_s:.3g} s: the samples after it are stamped "
                f"{1e3 * f.estimate:.3g} ms early{z}{after} (a logger that paused while its time came from a "
                f"sample count): log a hardware time stamp with each sample, or fit the part before "
                f"{f.at_s:.3g} s")
    if f.kind == "hand_push":
        left = (f"the rod left {math.degrees(abs(f.estimate)):.3g} deg beyond where it was held, as if released "
                "higher" if f.evidence.get("by") == "release angle" else
                f"the rod left at {math.degrees(f.estimate):.3g} deg/s, not from rest")
        return (f"a hand pushed at release: {left}{z}{after}: let go without pushing (open the hand); the fit "
                "starts at the first turning point after the release instead")
    if f.kind == "angle_offset":
        return (f"the angle reads {math.degrees(f.estimate):+.3g} deg off at hanging (the fitted offset): the "
                "sensor's zero is off; the fit removes it, but recalibrate (rwp rig calibrate, or --zero at "
                "rwp ingest)")
    if f.kind == "time_rate":
        ev = f.evidence
        slow = "slow" if f.estimate > 0 else "fast"
        clock = f": {ev['clock']}" if ev.get("clock") else ""
        return (f"the periods give G/I = {ev['G_over_I']:.5g} 1/s^2, the plant's is {ev['expected_G_over_I']:.5g} "
                f"({100 * (ev['G_over_I'] / ev['expected_G_over_I'] - 1):+.2f}%{z}): if the plant is right the "
                f"log's clock runs {abs(f.estimate) * 100:.2f}% {slow}{clock}; give the logger's true rate "
                "(rwp ingest --rate) or check the plant's G/I (and I)")
    raise ValueError(f.kind)


def reason(v: FrictionVerdict) -> str:
    """The verdict's one line, from its cause and the numbers it rests on."""
    rms_deg = math.degrees(v.rmse_rad)
    if v.cause == "friction_model":
        drag = cast(DragEvidence, v.drag)
        return ("damping grows with speed: the vcq model fits better "
                f"(RMS {math.degrees(drag.rmse_rad):.3g} vs {rms_deg:.3g} deg, "
                f"BIC {drag.delta_bic:+.0f}, Cq {drag.cq_z:.0f} stderr above 0): use --model vcq or auto")
    if v.cause == "fault":
        first, *rest = v.biasing
        also = [f.kind.replace("_", " ") for f in rest]
        return describe(first, v.rmse_rad) + (f" (also: {', '.join(also)})" if also else "")
    if v.cause == "structured_residual":
        return (f"structured residual under {v.model} (swing pattern {v.pattern_deg:.2g} deg, "
                f"p = {v.p_value:.1g}), {RULED_OUT}: look for a hand or cable touching the rod, or damping "
                "the friction model lacks")
    if v.cause == "far_above_floor":
        return (f"residual {rms_deg:.3g} deg, {v.floor_ratio:.0f} x the sensor floor, without a friction "
                f"pattern, {RULED_OUT}: look for something touching the rod, a support that moves with the "
                "swing, or a rod that is not rigid")
    good = (f"residual {rms_deg:.3g} deg ({v.floor_ratio:.1f} x the sensor floor), "
            f"no swing pattern (p = {v.p_value:.2g} over {v.half_swings} half swings)")
    handled = [f for f in v.findings if f.kind == "hand_push"]
    return describe(handled[0], v.rmse_rad) + "; then " + good if handled else good


def verdict_words(v: FrictionVerdict) -> dict[str, Any]:
    """``verdict``, ``reason`` (one line) and ``faults`` (each cause with its ``reason``, JSON-ready):
    the file's words for the verdict, the drag model first when it is the cause."""
    faults = [{**asdict(f), "reason": describe(f, v.rmse_rad)} for f in v.findings]
    said = reason(v)
    if v.cause == "friction_model":
        faults.insert(0, {"kind": "friction_model", "biases_fit": True, "reason": said})
    return {"verdict": v.verdict, "reason": said, "faults": faults}


def fit_words(judged: dict[str, Any], vals: dict[str, float], se: dict[str, float], corr: dict[str, float],
              hyp: dict[str, Any], model: str, bounded: list[str], hac_lag_s: float,
              between: bool) -> dict[str, Any]:
    """The fit's prose from its numbers: the notes (the misfit's reason first), how the stderrs were
    made, the model and the solver as used."""
    notes = _notes(vals, se, corr, hyp, model, bounded, judged["faults"])
    if judged["verdict"] == "misfit":
        notes.insert(0, f"misfit: {judged['reason']}")
    return {
        "notes": notes,
        "stderr_method": ("the larger of two sandwich covariances: Newey-West (Bartlett) estimate of the residual "
                          f"correlation (statsmodels S_hac_simple, by FFT; window >= {hac_lag_s:g} s and "
                          f">= {ds.HAC_CORR_LENGTHS} residual correlation lengths) and clustered by half swing, CR2 "
                          "leverage correction; the optimiser's own uncertainty added in quadrature where above "
                          f"{ds.OPTIMISER_NEGLIGIBLE:g} stderr (stderr_optimiser)"
                          + ("; floored by the spread between recordings / sqrt(N)" if between else "")),
        "model": ("free response I thdd = G sin(theta) - sgn(thd)(Cv |thd| + Cq thd^2 + Cc), Karnopp stick "
                  "zone, RK4 at dt (pipeline.model.plant.step)" + ("; Cq = 0" if model == "vc" else "")),
        "solver": ("scipy.optimize.least_squares (trf, x_scale='jac', bounds) with a complex-step "
                   "Jacobian, then Gauss-Newton polishing; converged when a Gauss-Newton step would "
                   "lower the cost by under 1e-6 residual variances"),
    }


def _notes(vals: dict[str, float], se: dict[str, float], corr: dict[str, float], hyp: dict[str, Any],
           model: str, bounded: list[str], faults: list[dict[str, Any]]) -> list[str]:
    """What a user should know before trusting the numbers (empty when nothing stands out)."""
    notes = [f["reason"] for f in faults if not f["biases_fit"]]
    data_fault = any(f["biases_fit"] and f["kind"] != "friction_model" for f in faults)
    for name in ("Cv", "Cc") + (("Cq",) if model == "vcq" else ()):
        value = vals[name]
        if name in bounded:
            notes.append(f"{name} is at its bound 0: the recordings show no {name} (or cannot tell it apart); "
                         f"{name} < {2 * se[name]:.3g} (one-sided, 2 stderr: {name}_upper)")
        elif se[name] > 0.25 * value:
            size = f"{100 * se[name] / value:.0f}% of it" if se[name] < value else "larger than the value"
            remedy = ("mend the fault named in the verdict first (more of the same swings cannot help)"
                      if data_fault else "record more swings, from larger angles, or until the rod rests")
            notes.append(f"{name} is poorly determined (stderr {size}): {remedy}")
    if abs(corr.get("Cv_Cc", 0.0)) > 0.98:
        notes.append(f"Cv and Cc are nearly inseparable in these recordings (correlation {corr['Cv_Cc']:+.3f}); "
                     "their stderrs say how much each could trade for the other")
    if hyp["verdict"] == "undetermined":
        notes.append("the recordings cannot tell free from locked wheels (both inertias within 2 stderr)")
    if hyp["verdict"] == "neither" and not any(f["kind"] == "time_rate" for f in faults):
        notes.append("the inertia matches neither wheel hypothesis within their difference: "
                     "check the masses in params.plant (G = (m1 - m2) g l / 2 is taken as exact)")
    return notes
