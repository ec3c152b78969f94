"""Estimated series of a recording: the causal filter or the smoother, as a table.

This is what ``rwp estimate REC.csv`` writes: on the recording's sample grid,
``theta``, ``theta_dot``, ``theta_ddot`` and their standard deviations, with a
``measured`` flag (0 where a sample was lost and the value is a prediction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline.estimate import kalman, models
from pipeline.estimate.samples import Samples
from pipeline.estimate.process_noise import known_input
from pipeline.model.params import Params


@dataclass(frozen=True)
class EstimatedSeries:
    """Estimates of one recording; angles [rad], rates [rad/s], accelerations [rad/s^2]."""

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    theta_std: np.ndarray
    theta_dot_std: np.ndarray
    theta_ddot_std: np.ndarray
    measured: np.ndarray
    kind: str                # kinematic | model
    smoothed: bool
    log_likelihood: float

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame({
            "t_s": self.t, "theta_rad": self.theta, "theta_dot_rad_s": self.theta_dot,
            "theta_ddot_rad_s2": self.theta_ddot, "theta_std_rad": self.theta_std,
            "theta_dot_std_rad_s": self.theta_dot_std, "theta_ddot_std_rad_s2": self.theta_ddot_std,
            "measured": self.measured.astype(int),
        })


def estimate(rec: Samples, params: Params, *, kind: str = "kinematic",
             smooth: bool = False) -> EstimatedSeries:
    """Filter (or smooth) ``rec`` with the ``kind`` model and ``params.estimate`` intensities.

    For the model-aided filter ``theta_ddot`` is the known input plus the
    estimated disturbance, and its standard deviation the disturbance's.
    """
    model = models.from_params(params, kind, ts=rec.ts)
    w = known_input(rec, params, kind)
    if smooth:
        filt, est = kalman.rts_smoother(model, rec.theta_meas, measured=rec.measured, w=w)
    else:       # the causal pass alone: the smoother's backward pass would be thrown away
        est = filt = kalman.kalman_filter(model, rec.theta_meas, measured=rec.measured, w=w)
    std = est.std
    thdd = est.x[:, 2] + (filt.w if kind == "model" else 0.0)
    return EstimatedSeries(t=rec.t, theta=est.x[:, 0], theta_dot=est.x[:, 1], theta_ddot=thdd,
                           theta_std=std[:, 0], theta_dot_std=std[:, 1], theta_ddot_std=std[:, 2],
                           measured=rec.measured.copy(), kind=kind, smoothed=smooth,
                           log_likelihood=filt.log_likelihood)


def first_difference(rec: Samples) -> np.ndarray:
    """Backward first difference of the measured angle [rad/s] (NaN where a sample is missing)."""
    d = np.full(rec.t.size, np.nan)
    d[1:] = np.diff(rec.theta_meas) / rec.ts
    return d


def rms(x: np.ndarray) -> float:
    """RMS over the finite values."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")
