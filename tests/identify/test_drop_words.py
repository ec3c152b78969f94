"""The friction fit's faults in words (pipeline/identify/drop_words.py), from their numbers."""

from __future__ import annotations

import dataclasses
import math

import pytest

from pipeline.identify.drop_faults import Finding
from pipeline.identify.drop_verdict import CAUSES, DragEvidence, FrictionVerdict
from pipeline.identify.drop_words import describe, reason, verdict_words


def test_an_angle_scale_error_is_worded_from_its_estimate_and_stderr():
    f = Finding("angle_scale", 0.0123, estimate_stderr=0.0005, z=24.6, rmse_after_rad=math.radians(0.05))
    text = describe(f, math.radians(0.4))
    assert "the reading is 1.0123 x the angle (+1.23 +- 0.05%, z = 25; " in text
    assert "the residual falls from 0.4 to 0.05 deg" in text


def test_a_stall_says_when_and_by_how_much():
    text = describe(Finding("time_stall", 0.003, z=8.0, at_s=2.5), math.radians(0.3))
    assert text.startswith("the time base stalls at t = 2.5 s: the samples after it are stamped 3 ms early, z = 8")


def test_a_clock_off_by_a_known_ratio_is_named_slow_or_fast():
    f = Finding("time_rate", 0.024, evidence={"G_over_I": 21.0, "expected_G_over_I": 20.0, "clock": "1.024 ms"})
    text = describe(f, 0.0)
    assert "G/I = 21 1/s^2, the plant's is 20 (+5.00%)" in text and "runs 2.40% slow: 1.024 ms" in text
    assert "runs 2.40% fast" in describe(Finding("time_rate", -0.024, evidence=f.evidence), 0.0)


def test_a_kind_it_does_not_know_is_an_error_not_a_silent_sentence():
    with pytest.raises(ValueError):
        describe(Finding("gremlins", 0.0), 0.0)


# ---- the verdict's reason, from the verdict's values

def _verdict(cause: str, findings=(), drag=None, ratio=0.9, rmse_deg=0.366) -> FrictionVerdict:
    return FrictionVerdict(verdict="good" if cause == "within_floor" else "misfit", cause=cause, model="vc",
                           rmse_rad=math.radians(rmse_deg), floor_ratio=ratio, pattern_deg=0.37, p_value=0.61,
                           half_swings=9, findings=tuple(findings), drag=drag)


STALL = Finding("time_stall", 0.003, z=8.0, at_s=2.5)
PUSH = Finding("hand_push", 0.05, z=25.0, drop=0, biases_fit=False, evidence={"by": "release angle"})


@pytest.mark.parametrize("cause", CAUSES)
def test_every_cause_has_its_reason(cause):
    drag = DragEvidence(math.radians(0.3), -40.0, 10.0) if cause == "friction_model" else None
    findings = [STALL] if cause == "fault" else []
    text = reason(_verdict(cause, findings, drag))
    assert isinstance(text, str) and len(text) > 40
    others = {reason(_verdict(c, [STALL] if c == "fault" else [],
                              DragEvidence(0.005, -40.0, 10.0) if c == "friction_model" else None))
              for c in CAUSES if c != cause}
    assert text not in others


def test_the_good_reason_gives_its_residual_floor_ratio_and_pattern():
    assert reason(_verdict("within_floor")) == ("residual 0.366 deg (0.9 x the sensor floor), no swing pattern "
                                                "(p = 0.61 over 9 half swings)")
    handled = reason(_verdict("within_floor", [PUSH]))
    assert handled.startswith("a hand pushed at release: ") and handled.endswith("; then residual 0.366 deg "
                                                                                 "(0.9 x the sensor floor), no swing "
                                                                                 "pattern (p = 0.61 over 9 half swings)")


def test_the_drag_reason_gives_both_residuals_the_bic_and_z():
    text = reason(_verdict("friction_model", drag=DragEvidence(math.radians(0.3), -40.0, 10.0)))
    assert "(RMS 0.3 vs 0.366 deg, BIC -40, Cq 10 stderr above 0): use --model vcq or auto" in text


def test_a_fault_reason_is_the_first_biasing_faults_words_and_names_the_others():
    push = dataclasses.replace(PUSH, biases_fit=True)
    text = reason(_verdict("fault", [PUSH, STALL, push]))
    assert text == describe(STALL, math.radians(0.366)) + " (also: hand push)"


def test_the_files_words_hold_every_fault_and_the_drag_first():
    v = _verdict("friction_model", [STALL], DragEvidence(math.radians(0.3), -40.0, 10.0))
    words = verdict_words(v)
    assert words["verdict"] == "misfit" and words["reason"] == reason(v)
    assert [f["kind"] for f in words["faults"]] == ["friction_model", "time_stall"]
    assert words["faults"][0] == {"kind": "friction_model", "biases_fit": True, "reason": reason(v)}
    assert words["faults"][1] == {**dataclasses.asdict(STALL), "reason": describe(STALL, v.rmse_rad)}
