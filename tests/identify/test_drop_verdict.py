"""The friction fit's faults in words (pipeline/identify/drop_verdict.py), from their numbers."""

from __future__ import annotations

import math

import pytest

from pipeline.identify.drop_faults import Finding
from pipeline.identify.drop_verdict import describe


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
