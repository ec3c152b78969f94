"""Known-truth recovery of the motor constants from simulated clamped-rod steps.

The steps integrate the wheel's ODE (RK4, PWM-quantised voltage, a dead time),
not the closed form the fit uses; truth Ra = 1.3 ohm and drag b = 5e-5 N m s/rad
are not the paper's.
"""

from __future__ import annotations

import dataclasses

import pytest

from tests.identify import cases
from pipeline.identify.motor_fit import fit_motor
from pipeline.model.motor import kv_from_no_load


@pytest.fixture(scope="module", params=[1, 2], ids=lambda w: f"wheel{w}")
def fitted(request):
    recs, truth = cases.steps(request.param)
    return request.param, recs, truth, fit_motor(recs, cases.motor_truth_params(), request.param)


def test_recovers_gain_and_time_constant_within_two_percent(fitted):
    wheel, _, truth, out = fitted
    assert out["K"] == pytest.approx(truth["K"], rel=0.02)
    assert out["tau"] == pytest.approx(truth["tau"], rel=0.02)


def test_estimates_lie_within_four_stderr(fitted):
    _, _, truth, out = fitted
    for key in ("K", "tau", "dead_time"):
        assert abs(out[key] - truth[key]) < 4 * out[f"{key}_stderr"], key


def test_dead_time_within_one_sample(fitted):
    _, recs, truth, out = fitted
    dt = recs[0].t_s[1] - recs[0].t_s[0]
    assert out["dead_time"] == pytest.approx(truth["dead_time"], abs=dt)


def test_derived_constants_follow_section_4(fitted):
    """Ra and b from Kt = Kv (rated no-load speed): right up to the ratio of rated Kv to true Kt."""
    wheel, _, truth, out = fitted
    params = cases.motor_truth_params()
    kv_rated = kv_from_no_load(params.motor.no_load_rpm, params.motor.v_rated)
    assert out["Kt"] == out["Kv"] == pytest.approx(kv_rated)
    # Ra = Kt tau / (K J): with Kt assumed = kv_rated, Ra scales by kv_rated / Kt_true.
    assert out["Ra"] == pytest.approx(truth["Ra"] * kv_rated / truth["Kt"], rel=0.02)
    assert out["b"] == pytest.approx(truth["b"], rel=0.05)
    assert out["K_Kv"] == pytest.approx(out["K"] * kv_rated)
    assert out["drag_ratio"] == pytest.approx(out["b"] / (out["Kt"] * out["Kv"] / out["Ra"]))
    assert out["J"] == (params.plant.J1 if wheel == 1 else params.plant.J2)
    for key in ("K", "tau", "dead_time", "Ra", "b"):
        assert out[f"{key}_stderr"] > 0
    assert "no-load" in out["Kt_assumption"]


def test_measured_ra_gives_kt_and_b():
    recs, truth = cases.steps(2)
    out = fit_motor(recs, cases.motor_truth_params(), 2, ra_measured=truth["Ra"])
    assert out["basis"] == "measured Ra"
    assert out["Kt"] == pytest.approx(truth["Kt"], rel=0.02)
    assert out["b"] == pytest.approx(truth["b"], rel=0.05)
    assert out["from_no_load_speed"]["Ra"] != out["Ra"]   # both kept for comparison


def test_wheel_faster_than_no_load_names_the_rated_kv_assumption():
    """K Kv > 1: the wheel outruns its rated no-load speed, so b comes out negative; K and tau still
    stand, the verdict is misfit and the warning names the assumption (Kt = Kv from the rating)."""
    recs, truth = cases.steps(2)
    params = cases.motor_truth_params()
    slow = params.replace(motor=dataclasses.replace(params.motor, no_load_rpm=5000.0))
    out = fit_motor(recs, slow, 2)
    assert out["verdict"] == "misfit"
    assert out["b"] < 0
    assert any("K Kv = " in w and "> 1" in w and "no-load speed" in w and "step_w2_1.csv" in w
               for w in out["warnings"])
    assert out["K"] == pytest.approx(truth["K"], rel=0.02)
