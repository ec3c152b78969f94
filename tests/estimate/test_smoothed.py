"""The offline smoothed angle and rate of a trial's recordings (pipeline/estimate/smoothed.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import UserError
from pipeline.estimate.smoothed import smooth_recording, smoothed_rate, trial_recordings


def test_fewer_than_eight_samples_give_no_smoother(params):
    assert smoothed_rate(np.arange(7) * 0.002, np.zeros(7), params) is None


def test_a_smoothly_swinging_rod_is_smoothed_to_its_rate(params, tmp_path):
    t = np.arange(600) * 0.002                      # 1.2 s at 500 Hz
    theta, rate = 0.1 * np.sin(2 * np.pi * t), 0.2 * np.pi * np.cos(2 * np.pi * t)
    pd.DataFrame({"t_s": t, "theta_rad": theta}).to_csv(tmp_path / "r.csv", index=False)
    sm = smooth_recording(tmp_path / "r.csv", params)
    assert list(sm.columns) == ["t_s", "theta_smooth_rad", "theta_dot_smooth_rad_s"]
    inner = slice(100, -100)                        # away from the two ends
    # noise-free input: the smoother's lag-free estimate is off only by its jerk model's bias,
    # well under a percent of the rate's amplitude (0.63 rad/s)
    assert np.max(np.abs(sm["theta_dot_smooth_rad_s"].to_numpy()[inner] - rate[inner])) < 0.01 * 0.2 * np.pi
    assert np.max(np.abs(sm["theta_smooth_rad"].to_numpy()[inner] - theta[inner])) < 1e-4


def test_a_trial_result_names_its_recordings_and_only_those_that_exist(tmp_path):
    (tmp_path / "a.csv").write_text("t_s,theta_rad\n")
    result = {"repeats": [{"processed": "a.csv"}, {"processed": "gone.csv"}]}
    assert trial_recordings(result, tmp_path / "t.json", tmp_path) == [tmp_path / "a.csv"]
    with pytest.raises(UserError, match="t.json: not a trial result"):
        trial_recordings({}, tmp_path / "t.json", tmp_path)
