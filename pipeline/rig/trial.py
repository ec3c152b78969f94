"""Closed-loop trials on the rig (or the virtual rig): repeats, metrics, mean and spread.

Each repeat is one capture of a trial (:func:`pipeline.rig.capture.capture`),
ingested into the processed series; its metrics are computed from what the rig
*measured* (the ADC's angle, the PWM's voltages), as the paper's Tables 1-2
were. A settling time is reported only when the band is wider than the ADC's
half step: inside the quantisation "settled" cannot be seen.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.errors import UserError
from pipeline.sim.metrics import series_metrics



def trial_metrics(processed_csv: Path, meta: dict[str, Any], band_deg: float,
                  recovery_s: float = 5.0) -> dict[str, Any]:
    """Metrics of one ingested trial recording (:mod:`pipeline.sim.metrics`)."""
    df = pd.read_csv(processed_csv)
    for col in ("t", "theta", "v_alpha", "v_beta"):
        if col not in df.columns:
            raise UserError(f"{processed_csv}: missing column {col!r}")
    req = meta.get("request") or {}
    t = df["t"].to_numpy() - df["t"].iloc[0]
    m = series_metrics(t, df["theta"].to_numpy(), df["v_alpha"].to_numpy(), df["v_beta"].to_numpy(),
                       band_deg=band_deg, rad_per_count=meta.get("rad_per_count"),
                       duration=req.get("duration_ms", 0) / 1000 or None, recovery_s=recovery_s)
    m.update({"frames_received": meta.get("frames_received"), "frames_lost": meta.get("frames_lost"),
              "frames_rejected": meta.get("frames_rejected"), "complete": meta.get("complete"),
              "end_reason": meta.get("end_reason"), "theta0_deg": float(np.degrees(df["theta"].iloc[0]))})
    return m
