"""Closed-loop trials on the rig (or the virtual rig): repeats, metrics, mean and spread.

Each repeat is one capture of a trial (:func:`pipeline.rig.capture.capture`),
ingested into the processed series; its metrics (:mod:`pipeline.sim.metrics`, the
simulations' own definitions) are computed from what the rig *measured* (the ADC's
angle, the PWM's voltages), as the paper's Tables 1-2 were. A settling time is
reported only when the band is wider than the ADC's half step: inside the
quantisation "settled" cannot be seen.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pipeline import recording
from pipeline.sim.metrics import series_metrics


def trial_metrics(processed_csv: Path, meta: dict[str, Any], band_deg: float,
                  recovery_s: float = 5.0) -> dict[str, Any]:
    """Metrics of one ingested trial recording (:mod:`pipeline.sim.metrics`)."""
    rec = recording.read(processed_csv, recording.CLOSED_LOOP)
    req = meta.get("request") or {}
    t = rec.t_s - rec.t_s[0]
    m = series_metrics(t, rec["theta_rad"], rec["v_alpha_V"], rec["v_beta_V"],
                       band_deg=band_deg, rad_per_count=meta.get("rad_per_count"),
                       duration=req.get("duration_ms", 0) / 1000 or None, recovery_s=recovery_s)
    m.update({"frames_received": meta.get("frames_received"), "frames_lost": meta.get("frames_lost"),
              "frames_rejected": meta.get("frames_rejected"), "complete": meta.get("complete"),
              "end_reason": meta.get("end_reason"), "theta0_deg": float(np.degrees(rec["theta_rad"][0]))})
    return m
