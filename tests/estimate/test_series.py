"""A recording's estimated series (pipeline/estimate/series.py): filter or smoother, as a table."""

from __future__ import annotations

import math

import numpy as np

from pipeline.estimate.samples import from_arrays
from pipeline.estimate.series import estimate, first_difference, rms
from pipeline.model.sensor import quantise

TS = 0.002        # the estimator's 500 Hz


def _ramp(params, rate_rad_s=0.5, n=800, lost=(400, 401, 402)):
    """A rod turning at a constant rate, read through the pot's ADC, with three frames lost."""
    t = np.arange(n) * TS
    theta = 0.05 + rate_rad_s * t
    q, up = params.sensor.rad_per_count, params.sensor.upright_counts
    meas = (quantise(theta, q, up) - up) * q
    keep = np.setdiff1d(np.arange(n), lost)
    return from_arrays(t[keep], meas[keep], ts=TS, truth_theta=theta[keep]), theta


def test_the_smoother_follows_a_constant_rate_and_marks_the_lost_frames(params):
    rec, theta = _ramp(params)
    est = estimate(rec, params, smooth=True)
    frame = est.to_frame()
    assert list(frame["measured"].to_numpy()[399:404]) == [1, 0, 0, 0, 1]
    q = params.sensor.rad_per_count
    inner = slice(150, -150)                  # away from the smoother's two ends
    # angle within one ADC step of the truth; the rate within a step per 0.1 s (the grid's averaging)
    assert np.max(np.abs(est.theta[inner] - theta[inner])) < q
    assert np.max(np.abs(est.theta_dot[inner] - 0.5)) < q / 0.1
    assert est.smoothed and est.kind == "kinematic" and math.isfinite(est.log_likelihood)
    assert np.all(est.theta_std > 0)


def test_first_difference_is_the_backward_difference_and_nan_across_a_gap(params):
    rec, _ = _ramp(params)
    fd = first_difference(rec)
    assert math.isnan(fd[0]) and math.isnan(fd[401]) and math.isnan(fd[403])
    np.testing.assert_allclose(fd[10], (rec.theta_meas[10] - rec.theta_meas[9]) / TS, rtol=1e-15)


def test_rms_ignores_what_is_not_finite():
    assert rms(np.array([3.0, np.nan, -4.0, np.inf])) == math.sqrt(12.5)
    assert math.isnan(rms(np.array([np.nan])))
