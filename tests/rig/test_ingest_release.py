"""What the ingested drop's sidecar says about the start: a rest only where the log shows one."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pipeline.rig.ingest import _release

Q = 2 * math.pi * 3 / 1024          # the rig's 3-turn pot on 10 bits [rad per code]


def _log(theta: np.ndarray) -> tuple[pd.DataFrame, np.ndarray]:
    t = np.arange(theta.size) / 500.0
    released = t >= 0.2
    return pd.DataFrame({"t_s": t, "theta_rad": theta}), released


def test_a_held_start_is_a_release_from_rest():
    codes = np.r_[np.full(100, 256.0), 256.0 + np.cumsum(np.arange(1, 101)) / 50]
    out, released = _log(np.round(codes) * Q)
    meta = _release(out, released, Q)
    assert meta["starts_from_rest"] is True and meta["t_release"] is not None


def test_a_log_opening_mid_swing_does_not_claim_a_rest():
    """At up to 3 rad/s the rod sweeps about 16 codes over the 50 samples (0.1 s) before the flag."""
    t = np.arange(200) / 500.0
    out, released = _log(np.round((math.pi + 0.5 * np.sin(6.0 * t + 0.3)) / Q) * Q)
    meta = _release(out, released, Q)
    assert meta["starts_from_rest"] is False and meta["t_release"] is None
    assert "from rest" not in meta["note_release"]
