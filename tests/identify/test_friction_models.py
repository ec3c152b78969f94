"""Known-truth free swings of the shapes real rigs give: drag, any start, any end, any sensor.

Each recording is simulated by the project's plant with the quadratic drag
``Cq`` where the case says, read through a 4000-count encoder or the ADC of a
potentiometer, and cut the way real logs are (truncated while swinging, started
mid-swing or from a hand). The fit is told the masses only.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tests.identify import cases
from pipeline.errors import UserError
from pipeline.identify.friction import fit_friction
from pipeline.identify.fit_recordings import angle_quantum, from_frame
from pipeline.sim.synthetic import synth_drop

TRUTH_CQ = 0.0012     # N m s^2/rad^2: at the 90-deg drop's top speed (~6 rad/s) as large as Cv's torque


def _params(cq: float, pot_turns: float = 3.0, noise: float = 0.3):
    p = cases.truth_params(pot_turns, noise)
    return p.replace(friction=dataclasses.replace(p.friction, Cq=cq))


def _fit(frame, meta, name="swing.csv", **kw):
    return fit_friction([from_frame(frame, meta, name)], cases.fit_params(), **kw)


@pytest.fixture(scope="module")
def drag_truncated():
    """A 12-s encoder log (4000 counts/rev, 500 Hz) of a rod with drag, still swinging at the end."""
    frame, meta = synth_drop(_params(TRUTH_CQ), theta0_deg=80.0, duration_s=12.0, t_release_s=0.3,
                             offset_rad=0.004, counts_per_rev=4000, noise_counts=0.3, seed=11)
    return frame, meta, _fit(frame, meta)


def test_drag_is_found_and_chosen_on_a_truncated_encoder_log(drag_truncated):
    frame, meta, out = drag_truncated
    assert not out["drops"][0]["settled"]
    assert out["model"] == "vcq", out["choice"]
    assert out["verdict"] == "good", out["verdict_reason"]
    # Tolerances: 3 HAC stderr (the stderr is the test of itself: benchmarks/friction_coverage.py).
    for key, true in (("Cq", TRUTH_CQ), ("Cv", cases.TRUTH_CV), ("Cc", cases.TRUTH_CC)):
        assert abs(out[key] - true) < 3 * out[f"{key}_stderr"], (key, out[key], out[f"{key}_stderr"])
    assert out["I"] == pytest.approx(cases.truth_inertia("free"), rel=0.01)


def test_every_candidate_is_listed_with_its_figures(drag_truncated):
    *_, out = drag_truncated
    models = {c["model"]: c for c in out["candidates"]}
    assert set(models) == {"vc", "vcq"}
    for c in models.values():
        assert {"values", "stderr", "rmse_deg", "bic"} <= set(c)
    assert "Cq" in models["vcq"]["values"] and "Cq" not in models["vc"]["values"]
    assert models["vcq"]["bic"] < models["vc"]["bic"]
    assert models["vcq"]["rmse_deg"] <= models["vc"]["rmse_deg"]   # vc is vcq with Cq = 0
    assert out["swings_used"] >= 2


def test_viscous_coulomb_forced_on_drag_data_is_a_misfit_naming_the_remedy(drag_truncated):
    frame, meta, _ = drag_truncated
    out = _fit(frame, meta, model="vc")
    assert out["model"] == "vc"
    assert out["verdict"] == "misfit"
    assert "vcq" in out["verdict_reason"]


def test_no_drag_in_the_data_keeps_vc_or_finds_cq_near_zero():
    frame, meta = synth_drop(_params(0.0), theta0_deg=90.0, duration_s=12.0, t_release_s=0.3,
                             counts_per_rev=4000, noise_counts=0.3, seed=12)
    out = _fit(frame, meta)
    vcq = next(c for c in out["candidates"] if c["model"] == "vcq")
    assert out["model"] == "vc" or vcq["values"]["Cq"] < 3 * vcq["stderr"]["Cq"]
    assert out["Cv"] == pytest.approx(cases.TRUTH_CV, rel=0.05)


@pytest.mark.parametrize("seed", [0, 3])
def test_no_drag_fitted_with_drag_puts_cq_on_its_bound_with_a_one_sided_limit(seed):
    """No drag in the truth, vcq told: these two recordings' fits end with Cq on its bound 0.

    Cq = 0 is a physical answer, not a failure: the verdict stays good, Cq is
    listed in ``at_bounds`` with an upper limit 2 stderr above 0 that holds the
    truth, and its stderr is the unconstrained problem's (never 0). Terms off
    their bound get no one-sided limit.
    """
    frame, meta = synth_drop(_params(0.0), theta0_deg=80.0, duration_s=20.0, t_release_s=0.4, offset_rad=0.02,
                             quantised=True, noise_counts=0.3, seed=seed)
    out = _fit(frame, meta, model="vcq")
    assert out["verdict"] == "good" and out["at_bounds"] == ["Cq"]
    assert out["Cq_stderr"] > 0 and out["Cq_upper"] == pytest.approx(out["Cq"] + 2 * out["Cq_stderr"])
    assert "Cv_upper" not in out and "Cc_upper" not in out
    assert any("Cq is at its bound 0" in n for n in out["notes"])


def test_cq_is_not_given_a_stderr_when_the_model_has_no_drag():
    frame, meta = synth_drop(_params(0.0), theta0_deg=80.0, duration_s=12.0, t_release_s=0.4,
                             quantised=True, noise_counts=0.3, seed=1)
    out = _fit(frame, meta, model="vc")
    assert out["Cq"] == 0.0 and out["Cq_stderr"] is None and out["at_bounds"] == []


@pytest.mark.parametrize("case", ["mid-swing", "hand-held"])
def test_any_start(case):
    """A log that begins 1.3 s after the release (no rest, no release in it), and one whose
    first 0.4 s is a hand carrying the rod 20 deg to the release angle (no hold)."""
    kw = {"start_s": 1.3} if case == "mid-swing" else {"hand_s": 0.4}
    frame, meta = synth_drop(_params(0.0), theta0_deg=95.0, duration_s=10.0, t_release_s=0.5,
                             offset_rad=0.004, counts_per_rev=4000, noise_counts=0.3, seed=13, **kw)
    out = _fit(frame, meta)
    d = out["drops"][0]
    assert d["start"] == ("under way" if case == "mid-swing" else "first turning point")
    assert d["window_s"][0] >= (1.3 if case == "mid-swing" else 0.5) - 0.01
    for key, true in (("Cv", cases.TRUTH_CV), ("Cc", cases.TRUTH_CC)):
        assert abs(out[key] - true) < 3 * out[f"{key}_stderr"], key
    assert out["I"] == pytest.approx(cases.truth_inertia("free"), rel=0.01)
    # The offset of the resting angle is fitted: within a tenth of the encoder's step.
    assert d["offset_deg"] == pytest.approx(math.degrees(0.004), abs=0.1 * 360 / 4000)


@pytest.mark.parametrize("rate_hz,jitter", [(20.0, 0.3), (2000.0, 0.0)])
def test_any_rate_and_irregular_time_stamps(rate_hz, jitter):
    """20 Hz with time stamps moved by up to 30% of a period, and 2 kHz (a 10-bit 3-turn pot)."""
    frame, meta = synth_drop(_params(0.0), theta0_deg=90.0, duration_s=8.0, t_release_s=0.3,
                             rate_hz=rate_hz, time_jitter=jitter, offset_rad=0.004, seed=14)
    assert jitter == 0 or np.ptp(np.diff(frame["t_s"])) > 0.4 / rate_hz
    out = _fit(frame, meta)
    for key, true in (("Cv", cases.TRUTH_CV), ("Cc", cases.TRUTH_CC)):
        assert abs(out[key] - true) < 3 * out[f"{key}_stderr"], key
    assert out["I"] == pytest.approx(cases.truth_inertia("free"), rel=0.01)


@pytest.mark.parametrize("meta,step_deg", [({"counts_per_rev": 4000}, 0.09),
                                           ({"adc_bits": 10, "pot_turns": 3}, 1.0546875)])
def test_sensor_step_from_the_sidecar_sets_the_floor(meta, step_deg):
    """Encoder: 360/4000 deg; pot: 3 turns over 1024 codes. The floor is the step / sqrt(12)."""
    theta = np.full(500, math.pi)
    assert math.degrees(angle_quantum(theta, meta)) == pytest.approx(step_deg)


def test_too_short_is_unusable():
    """A log of one swing and a bit (1.7 s, period ~1.2 s) is refused, saying how many swings."""
    frame, meta = synth_drop(_params(0.0), theta0_deg=90.0, duration_s=1.7, t_release_s=0.1,
                             counts_per_rev=4000, seed=15)
    with pytest.raises(UserError, match="full swings"):
        _fit(frame, meta)


def test_no_motion_is_unusable():
    frame = synth_drop(_params(0.0), theta0_deg=180.0, duration_s=5.0, counts_per_rev=4000, seed=16)[0]
    with pytest.raises(UserError, match="never moves"):
        _fit(frame, {"counts_per_rev": 4000})
