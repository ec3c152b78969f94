"""A speed sensor's ceiling, told from a plateau the wheel really settles on.

The steps of a small DC motor like the one of another lab's log: K = 72.5 rad/(V s),
a 15 A current limit (the rise is a ramp), a 400-count encoder read at 100 Hz whose
reading stops at 662 rad/s and folds back above 690 rad/s (edges missed: a faster wheel
reads slower). At 9 V the wheel settles at 652.5 rad/s, just below the ceiling: a true
plateau. At 10 V the reading is clipped there; at 11 and 12 V it reaches the ceiling
and collapses while the wheel still speeds up.
"""

from __future__ import annotations

import pytest

from pipeline.errors import UserError
from pipeline.identify.motor_fit import fit_motor
from pipeline.identify.fit_recordings import from_frame
from pipeline.model.params import Params
from pipeline.sim.synthetic_steps import MotorTruth, synth_motor_step

TRUTH = MotorTruth.from_K_tau(72.5, 0.5, Kt=0.012, i_max=15.0)
CEILING, FOLD = 662.0, 690.0


def _step(volts):
    frame, meta = synth_motor_step(TRUTH, volts=volts, duration_s=8.0, rate_hz=100.0, sensor="encoder",
                                   counts_per_rev=400, saturate_rad_s=CEILING, lost_counts_above_rad_s=FOLD,
                                   noise_rad_s=0.5, seed=int(volts))
    return from_frame(frame, meta, f"step_{volts:g}V.csv")


@pytest.fixture(scope="module")
def all_steps():
    return fit_motor([_step(v) for v in (7.0, 8.0, 9.0, 10.0, 11.0, 12.0)], Params(), 2)


def test_a_true_plateau_just_below_the_ceiling_is_not_a_saturation():
    out = fit_motor([_step(9.0)], Params(), 2)
    assert not any("saturates" in w for w in out["warnings"])
    assert out["steps"][0]["plateau_rad_s"] is None
    assert out["K"] == pytest.approx(TRUTH.K, rel=0.015)       # the current-limit model's K, 1.5%


def test_the_shared_ceiling_is_named_and_the_steps_above_it_still_count(all_steps):
    out = all_steps
    ceiling = [w for w in out["warnings"] if "speed-sensor ceiling" in w]
    assert len(ceiling) == 1 and "10, 11, 12 V" in ceiling[0] and "step at" in ceiling[0]
    by_v = {s["v_after_V"]: s for s in out["steps"]}
    assert set(by_v) == {7.0, 8.0, 9.0, 10.0, 11.0, 12.0}       # no step refused
    assert by_v[10.0]["plateau_rad_s"] == pytest.approx(CEILING, abs=3.0)
    assert by_v[11.0]["collapse_rad_s"] == pytest.approx(CEILING, abs=3.0)
    assert by_v[9.0]["plateau_rad_s"] is None and by_v[9.0]["cut_by_sensor"] is False
    assert any("step_9V.csv" in n and "not a saturation" in n for n in out["notes"])
    # K from every step, within its stderr and 1% of the truth (the collapse no longer widens it 200 times).
    assert abs(out["K"] - TRUTH.K) < max(3 * out["K_stderr"], 0.01 * TRUTH.K)
    assert out["K_stderr"] < 0.01 * TRUTH.K


def test_a_step_that_collapses_alone_is_refused_naming_the_sensor():
    with pytest.raises(UserError, match=r"step_11V.csv: .*collapsed at 66\d.* loses counts"):
        fit_motor([_step(11.0)], Params(), 2)


def test_a_clipped_step_alone_says_k_rests_on_the_rise():
    out = fit_motor([_step(10.0)], Params(), 2)
    assert any("saturates" in w for w in out["warnings"])
    assert any("rests on the shape of the rise" in w for w in out["warnings"])


def _plateaued(level, v_after, noise=0.5, peak=None):
    from types import SimpleNamespace

    return SimpleNamespace(plateau=level, peak=peak, noise=noise, v_after=v_after)


def test_a_level_shared_by_steps_of_different_voltages_is_the_sensors_ceiling():
    from pipeline.identify.motor_ceiling import SAME_LEVEL, ceiling

    steps = [_plateaued(400.0, 6.0), _plateaued(-402.0, -9.0), _plateaued(None, 3.0), _plateaued(None, 12.0, peak=399.0)]
    c = ceiling(steps)
    assert c["steps"] == [0, 1, 3] and c["level_rad_s"] == 400.0
    assert c["band_rad_s"] == SAME_LEVEL * 400.0        # 2% of the level beats 5 noise sigmas (2.5 rad/s)
    # one voltage stopping at one level twice is the motor's steady speed, not a sensor's limit
    assert ceiling([_plateaued(400.0, 6.0), _plateaued(401.0, 6.0)]) is None
    assert ceiling([_plateaued(400.0, 6.0)]) is None
    # levels further apart than the band are no common ceiling
    assert ceiling([_plateaued(300.0, 6.0), _plateaued(400.0, 9.0)]) is None
