"""The friction fit's verdict: good, or misfit with the cause it can name and the remedy.

Placeholder ported from the earlier verdict; the fault checks follow.
"""

from __future__ import annotations

import math
from typing import Any

from pipeline.identify.drop_fit import Candidate
from pipeline.identify.drop_prep import DropWindow
from pipeline.model.params import IdentifyFriction

MISFIT_FLOOR_RATIO = 5.0    # a residual this many sensor floors above is a misfit whatever its shape


def _drag_shows(assessed: dict[str, dict[str, Any]], comparison: dict[str, Any]) -> tuple[bool, float, float]:
    """Does vcq beat vc clearly? (BIC lower by over 10, Cq over 3 stderr); with the BIC gap and z."""
    if "vcq" not in assessed or "vc" not in assessed:
        return False, 0.0, 0.0
    v = assessed["vcq"]
    z = v["vals"]["Cq"] / v["se"]["Cq"] if v["se"]["Cq"] > 0 else 0.0
    dbic = comparison["delta_bic_vcq_minus_vc"]
    return bool(dbic < -10 and z > 3), dbic, z


def diagnose(fit: Candidate, assessed: dict[str, dict[str, Any]], comparison: dict[str, Any],
             drops: list[DropWindow], floor: float, G: float, hyp: dict[str, Any],
             settings: IdentifyFriction) -> dict[str, Any]:
    """``verdict`` (good or misfit), ``reason`` (one line) and ``faults`` (each cause named)."""
    chosen = assessed[fit.model]
    st = chosen["structure"]
    ratio = fit.rmse / floor if floor > 0 else math.inf
    drag, dbic, z = _drag_shows(assessed, comparison)
    faults: list[dict[str, Any]] = []
    if fit.model == "vc" and drag:
        other = assessed["vcq"]
        reason = ("damping grows with speed: the vcq model fits better "
                  f"(RMS {math.degrees(other['rmse']):.3g} vs {math.degrees(fit.rmse):.3g} deg, "
                  f"BIC {dbic:+.0f}, Cq {z:.0f} stderr above 0): use --model vcq or auto")
        faults.append({"kind": "model", "reason": reason})
        return {"verdict": "misfit", "reason": reason, "faults": faults}
    if st["structured"]:
        reason = (f"structured residual under {fit.model} (swing pattern "
                  f"{st['pattern_deg']:.2g} deg, p = {st['p_value']:.1g}): check the sample times and the "
                  "angle scale (sensor counts per unit), or look for a hand or cable touching the rod")
        faults.append({"kind": "unexplained", "reason": reason})
        return {"verdict": "misfit", "reason": reason, "faults": faults}
    if ratio > MISFIT_FLOOR_RATIO:
        reason = (f"residual {math.degrees(fit.rmse):.3g} deg, {ratio:.0f} x the sensor floor, "
                  "without a friction pattern: check the time stamps (a logger that stalls), the angle "
                  "scale, or something touching the rod")
        faults.append({"kind": "unexplained", "reason": reason})
        return {"verdict": "misfit", "reason": reason, "faults": faults}
    return {"verdict": "good", "faults": faults,
            "reason": (f"residual {math.degrees(fit.rmse):.3g} deg ({ratio:.1f} x the sensor floor), "
                       f"no swing pattern (p = {st['p_value']:.2g} over {st['half_swings']} half swings)")}
