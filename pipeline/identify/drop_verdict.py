"""The friction fit's verdict: good, or misfit with the cause it can name and the remedy (one line).

The causes come from :mod:`pipeline.identify.drop_faults` (tested at the fitted optimum)
and from the candidates' comparison: damping that grows with speed (the drag model
fits better), then a fault of the log (an angle scale error, a non-linear sensor, a
time base that stalls, a push at release), then a structured residual or one far above
the sensor's floor that none of them explains (with what was ruled out). An angle
offset and a clock at another rate leave the residual alone; they are notes.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import TYPE_CHECKING, Any, cast

from pipeline.identify.drop_faults import Finding

if TYPE_CHECKING:
    from pipeline.identify.drop_fit import Candidate

MISFIT_FLOOR_RATIO = 5.0    # a residual this many sensor floors above is a misfit whatever its shape


def _drag_shows(assessed: dict[str, dict[str, Any]], comparison: dict[str, Any]) -> tuple[bool, float, float]:
    """Does vcq beat vc clearly? (BIC lower by over 10, Cq over 3 stderr); with the BIC gap and z."""
    if "vcq" not in assessed or "vc" not in assessed:
        return False, 0.0, 0.0
    v = assessed["vcq"]
    z = v["vals"]["Cq"] / v["se"]["Cq"] if v["se"]["Cq"] > 0 else 0.0
    dbic = comparison["delta_bic_vcq_minus_vc"]
    return bool(dbic < -10 and z > 3), dbic, z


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


def diagnose(fit: Candidate, assessed: dict[str, dict[str, Any]], comparison: dict[str, Any], floor: float,
             findings: list[Finding]) -> dict[str, Any]:
    """``verdict`` (good or misfit), ``reason`` (one line) and ``faults`` (each cause, JSON-ready)."""
    chosen = assessed[fit.model]
    st = chosen["structure"]
    ratio = fit.rmse / floor if floor > 0 else math.inf
    drag, dbic, z = _drag_shows(assessed, comparison)
    faults = [{**{k: v for k, v in asdict(f).items()}, "reason": describe(f, fit.rmse)} for f in findings]
    biasing = [f for f in faults if f["biases_fit"]]
    if fit.model == "vc" and drag:
        other = assessed["vcq"]
        reason = ("damping grows with speed: the vcq model fits better "
                  f"(RMS {math.degrees(other['rmse']):.3g} vs {math.degrees(fit.rmse):.3g} deg, "
                  f"BIC {dbic:+.0f}, Cq {z:.0f} stderr above 0): use --model vcq or auto")
        faults.insert(0, {"kind": "friction_model", "biases_fit": True, "reason": reason})
        return {"verdict": "misfit", "reason": reason, "faults": faults}
    if biasing:
        also = [f["kind"].replace("_", " ") for f in biasing[1:]]
        reason = biasing[0]["reason"] + (f" (also: {', '.join(also)})" if also else "")
        return {"verdict": "misfit", "reason": reason, "faults": faults}
    ruled_out = ("not explained by an angle scale error, a non-linear sensor, a stalled time base or a push at "
                 "release (each tested)")
    if st["structured"]:
        reason = (f"structured residual under {fit.model} (swing pattern {st['pattern_deg']:.2g} deg, "
                  f"p = {st['p_value']:.1g}), {ruled_out}: look for a hand or cable touching the rod, or damping "
                  "the friction model lacks")
        return {"verdict": "misfit", "reason": reason, "faults": faults}
    if ratio > MISFIT_FLOOR_RATIO:
        reason = (f"residual {math.degrees(fit.rmse):.3g} deg, {ratio:.0f} x the sensor floor, without a friction "
                  f"pattern, {ruled_out}: look for something touching the rod, a support that moves with the "
                  "swing, or a rod that is not rigid")
        return {"verdict": "misfit", "reason": reason, "faults": faults}
    reason = (f"residual {math.degrees(fit.rmse):.3g} deg ({ratio:.1f} x the sensor floor), "
              f"no swing pattern (p = {st['p_value']:.2g} over {st['half_swings']} half swings)")
    handled = [f for f in faults if f["kind"] == "hand_push"]
    if handled:
        reason = handled[0]["reason"] + "; then " + reason
    return {"verdict": "good", "reason": reason, "faults": faults}
