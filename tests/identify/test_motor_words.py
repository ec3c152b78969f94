"""The motor fit's findings in words (pipeline/identify/motor_words.py): every kind has its sentence,
each number a finding carries shows in it, and the fit's words are its findings'."""

from __future__ import annotations

import pytest

from pipeline.identify.motor_findings import FIELDS, MotorFinding
from pipeline.identify.motor_models import DESCRIBE
from pipeline.identify.motor_words import describe, verdict_reason, warning_text

# A value for each field any kind has: numbers whose every printed format (.4g, .3g, .2g, .0f, .2f,
# .4f, g, and a percentage) still shows their digits, and strings that name themselves.
SAMPLE: dict[str, object] = {
    "refusal": "step_3V.csv: the voltage never changes (no step to fit)",
    "plateau_rad_s": 412.0, "arrival_slope": 0.83, "samples_left_out": 57,
    "from_rad_s": 433.0, "to_rad_s": 211.0, "t_cut_s": 29.0, "peak_rad_s": 466.0,
    "level_rad_s": 488.0, "count_rate_per_s": 3729.0, "counts_per_rev": 48.0, "voltages_V": [7.5, 9.5],
    "v_max_V": 6.25, "kv_rad_s": 511.0, "beyond": 0.37, "last_rad_s": 377.0,
    "model": "electrical", "bic_gap": 64.0, "n_effective": 713.0, "gain_variances": 0.26,
    "dead_time_s": 0.125, "V0_V": 0.76, "V0_stderr_V": 0.05, "parameter": "tau", "values": [6.875, 7.625],
    "birge_ratio": 4.5, "p_value": 0.0031, "K_Kv": 1.0625, "b": -0.00017, "no_load_rpm": 5250.0,
    "v_rated_V": 12.0, "Ra_measured": 3.5, "Ra": -0.42, "assumption": "Ra measured (3.5 ohm)",
    "term": "tau_e_ratio", "value": 0.093, "ceiling_rad_s": 421.0, "kv_stderr_rad_s": 2.5,
}
# what the sample number is printed as (a percentage, a number at fewer digits than it has)
SHOWN = {"beyond": "37%", "arrival_slope": "0.83", "p_value": "0.0031", "b": "-0.00017", "value": "0.093",
         "gain_variances": "0.26"}


def _finding(kind: str, **change: object) -> MotorFinding:
    return MotorFinding(kind, "step_9V.csv", {k: change.get(k, SAMPLE[k]) for k in FIELDS[kind]})


def _shown(kind: str, name: str, value: object) -> list[str]:
    if kind == "structured_residual" and name == "model":     # the model better than first order, described
        return [DESCRIBE[str(value)]]
    if name in SHOWN:
        return [SHOWN[name]]
    if isinstance(value, list):
        return [f"{v:g}" for v in value]
    return [value if isinstance(value, str) else f"{value:g}"]


@pytest.mark.parametrize("kind", sorted(FIELDS))
def test_every_kind_has_its_sentence_with_its_numbers(kind):
    text = warning_text(_finding(kind))
    assert isinstance(text, str) and len(text) > 40
    if kind not in ("step_left_out", "drag_near_zero"):     # those two name their step in their own words
        assert text.startswith("step_9V.csv: ")
    for name in FIELDS[kind]:
        for shown in _shown(kind, name, SAMPLE[name]):
            assert shown in text, (name, shown)


@pytest.mark.parametrize("kind", sorted(k for k in FIELDS if FIELDS[k]))
def test_each_number_a_finding_carries_changes_its_words(kind):
    """No field is carried but ignored: another value of it gives another sentence."""
    text = warning_text(_finding(kind))
    for name in FIELDS[kind]:
        value = SAMPLE[name]
        other: object = ("tau_e_ratio" if name == "model" else value + " (another)") if isinstance(value, str) \
            else [v * 3 for v in value] if isinstance(value, list) else value * 3
        if name == "model":
            other = "current_limit"
        assert warning_text(_finding(kind, **{name: other})) != text, name


def test_the_ceiling_without_a_count_says_no_rate():
    text = warning_text(_finding("sensor_ceiling", count_rate_per_s=None, counts_per_rev=None))
    assert "counts/s" not in text and "stop at 488 rad/s in the steps at 7.5, 9.5 V" in text


def test_notes_and_warnings_are_told_apart_in_their_order():
    found = [_finding("plateau_below_ceiling"), _finding("dead_zone"), _finding("drag_near_zero"),
             _finding("not_converged")]
    words = describe(found)
    assert words["warnings"] == [warning_text(found[1]), warning_text(found[3])]
    assert words["notes"] == [warning_text(found[0]), warning_text(found[2])]
    assert verdict_reason(found, 0.494) == warning_text(found[1])
    # notes alone leave the fit good: its reason is the residual's RMS
    assert verdict_reason(found[::2], 0.494) == "first-order fit within its residuals; RMS 0.494 rad/s"


def test_a_finding_that_is_not_its_kinds_is_refused():
    with pytest.raises(ValueError, match="gremlins"):
        MotorFinding("gremlins", "x")
    with pytest.raises(ValueError, match="dead_zone"):
        MotorFinding("dead_zone", "x", {"V0_V": 0.7})
