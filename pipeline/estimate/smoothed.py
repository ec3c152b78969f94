"""The offline smoothed angle and rate of a trial's recordings (the report's Figs. 7-8).

The kinematic RTS smoother run over a recording's measured angle, row by row as
recorded: a non-causal estimate the firmware could not have had, drawn beside
the rig's own rate estimate and labelled as offline. ``rwp estimate smooth``
writes one CSV per repeat of a trial result and an ``index.json`` naming, for
each processed recording, its smoothed file and the recording's sha256.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline import recording
from pipeline.errors import UserError
from pipeline.estimate import kalman, models
from pipeline.model.params import Params

def smoothed_rate(t_s: np.ndarray, theta_rad: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray] | None:
    """Smoothed angle [rad] and rate [rad/s] of the samples (None below 8 samples: no smoother to run)."""
    if t_s.size < 8:
        return None
    ts = float(np.median(np.diff(t_s)))
    model = models.kinematic(ts, params.estimate.jerk_psd, models.measurement_variance(params))
    _, sm = kalman.rts_smoother(model, theta_rad)
    return sm.x[:, 0], sm.x[:, 1]


def smooth_recording(path: Path, params: Params) -> pd.DataFrame | None:
    """``t_s, theta_smooth_rad, theta_dot_smooth_rad_s`` of the recording at ``path`` (None: too short)."""
    rec = recording.read(path, required=("t_s", "theta_rad"), min_samples=1)
    t = rec.t_s
    sm = smoothed_rate(t, np.asarray(rec.columns["theta_rad"], dtype=float), params)
    if sm is None:
        return None
    return pd.DataFrame({"t_s": t, "theta_smooth_rad": sm[0], "theta_dot_smooth_rad_s": sm[1]})


def trial_recordings(result: dict[str, Any], where: Path, root: Path = Path(".")) -> list[Path]:
    """The processed recordings a trial result names that exist (as the report reads them)."""
    if "repeats" not in result:
        raise UserError(f"{where}: not a trial result (needs `repeats`)")
    return [root / rep["processed"] for rep in result["repeats"] if (root / rep["processed"]).exists()]
