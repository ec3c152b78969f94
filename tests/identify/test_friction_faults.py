"""The friction fit names each fault a real rig's log has, on a known truth that injects it.

Each case is the same 25-s encoder decay from 110 deg (tests/identify/cases.py) with
one fault: an angle scale 3% off, a sensor bent on one side of rest, a logger that
stalls 50 ms without stamping it, a hand that pushes at release, an offset zero, a
clock 1.024 times slow. The verdict must name the fault and its remedy, and the clean
recording must name none (a fault that is not there is worse than none named).
"""

from __future__ import annotations

import dataclasses
import math

import pandas as pd
import pytest

from pipeline.identify.friction import fit_friction
from pipeline.identify.fit_recordings import from_frame
from pipeline.model.params import IdentifyFriction
from tests.identify import cases


def _fit(rec, settings=IdentifyFriction()):
    return fit_friction([rec], cases.fit_params(), settings)


@pytest.fixture(scope="module")
def clean():
    return _fit(cases.encoder_drop("clean.csv"))


def _kinds(out):
    return [f["kind"] for f in out["faults"]]


def test_a_clean_log_names_no_fault(clean):
    assert clean["verdict"] == "good" and _kinds(clean) == []


def test_an_angle_scale_error_is_named_with_its_size_and_remedy():
    out = _fit(cases.encoder_drop("scale.csv", angle_scale=1.03))
    assert out["verdict"] == "misfit" and _kinds(out)[0] == "angle_scale"
    f = out["faults"][0]
    assert abs(f["estimate"] - 0.03) < 3 * f["estimate_stderr"] + 0.005      # the scale, to its stderr and 0.5%
    assert "counts per degree" in out["verdict_reason"]


# the gross bend throws the fit off, and the misfit's search costs 4 s of CPU: the slow tier (CI runs it)
@pytest.mark.parametrize("bend", [pytest.param(0.15, id="bent"),
                                  pytest.param(0.5, id="grossly bent", marks=pytest.mark.slow)])
def test_a_non_linear_angle_sensor_is_named_and_more_swings_are_not_advised(bend):
    """0.5/rad throws the fit itself off (Cv 60% low): the swing's asymmetry about its centre still shows it."""
    out = _fit(cases.encoder_drop("bent.csv", sensor_bend=bend))
    assert out["verdict"] == "misfit" and _kinds(out)[0] == "sensor_nonlinear"
    assert "calibrate it against known angles" in out["verdict_reason"]
    assert not any("record more swings" in n for n in out["notes"])


def test_a_time_base_that_stalls_is_named_where_and_by_how_much():
    out = _fit(cases.encoder_drop("stall.csv", stall_at_s=8.0, stall_s=0.05))
    assert out["verdict"] == "misfit" and _kinds(out)[0] == "time_stall"
    f = out["faults"][0]
    assert f["at_s"] == pytest.approx(8.0, abs=0.25)                 # the scan's grid: 25 s / 120
    assert f["estimate"] == pytest.approx(0.05, abs=0.002)           # one 500 Hz sample
    assert "time stamp" in out["verdict_reason"]


def test_a_push_at_release_is_named_and_the_fit_starts_after_it(clean):
    out = _fit(cases.encoder_drop("push.csv", push_deg_s=60.0))
    assert "hand_push" in _kinds(out)
    assert out["drops"][0]["start"].startswith("turning point 2")
    assert "let go without pushing" in out["verdict_reason"]
    for key in ("Cv", "Cc"):       # after the push the free swing gives the clean fit's values
        assert abs(out[key] - clean[key]) < 3 * clean[f"{key}_stderr"], key


def test_an_offset_zero_is_a_note_not_a_misfit(clean):
    out = _fit(cases.encoder_drop("offset.csv", offset_rad=math.radians(12.0)))
    assert out["verdict"] == "good" and _kinds(out) == ["angle_offset"]
    assert out["drops"][0]["offset_deg"] == pytest.approx(12.0, abs=0.05)
    assert any("zero is off" in n for n in out["notes"])
    assert out["Cv"] == pytest.approx(clean["Cv"], rel=1e-3)


def test_a_clock_1024_times_slow_is_named_against_a_plain_pendulum():
    """A logger stamping 976.6 Hz samples as 1000 Hz: every period 2.34% short, G/I 4.86% high. With the
    plant given directly (a plain pendulum with the truth's G/I and I) the clock is named."""
    rec = cases.encoder_drop("clock.csv")
    frame = pd.DataFrame({"t_s": rec.t_s / 1.024, "theta_rad": rec.columns["theta_rad"]})
    fast = from_frame(frame, rec.meta, "clock.csv")
    I = cases.truth_inertia("free")
    settings = dataclasses.replace(IdentifyFriction(), pendulum_G_over_I=cases.TRUTH_PLANT.G / I, pendulum_I=I)
    out = _fit(fast, settings)
    assert "time_rate" in _kinds(out)
    f = next(f for f in out["faults"] if f["kind"] == "time_rate")
    assert f["estimate"] == pytest.approx(0.024, abs=0.001)
    assert "millis()" in f["reason"] and "--rate" in f["reason"]
    assert out["wheels"] == "none (plain pendulum)"


def test_a_log_zeroed_hanging_read_as_upright_is_refused_naming_the_zero():
    """The swing about 0 rad (upright) instead of pi: not 'no swing', the zero 180 deg off, and the option."""
    from pipeline.errors import UserError

    rec = cases.encoder_drop("zeroed_hanging.csv", theta0_deg=160.0)
    frame = pd.DataFrame({"t_s": rec.t_s, "theta_rad": rec.columns["theta_rad"] - math.pi})
    with pytest.raises(UserError, match=r"swings about .* [+-]1(79\.\d|80) deg from hanging.*--zero hanging"):
        _fit(from_frame(frame, rec.meta, "zeroed_hanging.csv"))
