"""Closed-loop trials on the rig (or the virtual rig): repeats, metrics, mean and spread.

Each repeat is one capture of a trial (:func:`pipeline.rig.capture.capture`),
ingested into the processed series; its metrics are computed from what the rig
*measured* (the ADC's angle, the PWM's voltages), as the paper's Tables 1-2
were. A settling time is reported only when the band is wider than the ADC's
half step: inside the quantisation "settled" cannot be seen.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.errors import UserError

METRIC_KEYS = ("iae", "itae", "rms_v_alpha", "rms_v_beta", "settle_time", "overshoot_deg",
               "final_error_deg", "iae_2s", "relay_switches_per_s", "rms_v_after_recovery",
               "upright_code_frac")
RECOVERY_IAE_S = 2.0    # the recovery's IAE window [s] (pipeline.sim.core.RECOVERY_IAE_S)
UPRIGHT_HALF_COUNTS = 0.5 + 1e-3  # the upright code about the calibration (controller.REST_HALF_COUNTS)


def relay_positions(v: np.ndarray) -> np.ndarray:
    """Direction relay after each sample (1: negative): a 0 V command leaves it where it was."""
    v = np.asarray(v, float)
    pos = np.where(v > 0, 0.0, np.where(v < 0, 1.0, np.nan))
    pos = pd.Series(pos).ffill().fillna(0.0).to_numpy()  # both relays start positive (reset)
    return pos


def after_recovery(t: np.ndarray, theta: np.ndarray, v_alpha: np.ndarray, v_beta: np.ndarray, *,
                   recovery_s: float, rad_per_count: float | None, end: float) -> dict[str, float | None]:
    """What the hardware feels once the rod is up, from ``recovery_s`` to ``end``.

    ``relay_switches_per_s``: direction-relay sign changes, both motors summed, per
    second; ``rms_v_after_recovery``: ``sqrt(mean((v_alpha^2 + v_beta^2) / 2))`` over the
    samples; ``upright_code_frac``: share of samples measuring the upright code (within
    half a count of the calibration's upright). None when the recording ends first.
    """
    t = np.asarray(t, float)
    after = t >= recovery_s - 1e-9
    span = end - recovery_s
    if span <= 0 or not after.any():
        return {"relay_switches_per_s": None, "rms_v_after_recovery": None, "upright_code_frac": None}
    switches = 0
    for v in (v_alpha, v_beta):
        pos = relay_positions(v)
        switches += int(np.count_nonzero(np.diff(pos)[after[1:]]))
    va, vb = np.asarray(v_alpha, float)[after], np.asarray(v_beta, float)[after]
    out = {"relay_switches_per_s": switches / span,
           "rms_v_after_recovery": float(np.sqrt(np.mean(0.5 * (va ** 2 + vb ** 2)))),
           "upright_code_frac": None}
    if rad_per_count:
        th = np.asarray(theta, float)[after]
        out["upright_code_frac"] = float(np.mean(np.abs(th) <= UPRIGHT_HALF_COUNTS * rad_per_count))
    return out


def series_metrics(t: np.ndarray, theta: np.ndarray, v_alpha: np.ndarray, v_beta: np.ndarray,
                   *, band_deg: float = 1.0, rad_per_count: float | None = None,
                   duration: float | None = None, recovery_s: float = 5.0) -> dict[str, Any]:
    """IAE [deg s], ITAE [deg s^2], RMS volts, settling, overshoot, final error of a recording.

    Beside them ``iae_2s`` (IAE over the first 2 s, the recovery) and the after-recovery
    counts of :func:`after_recovery` from ``recovery_s`` on.

    The same definitions as the simulator's (``pipeline.sim.core``): trapezoid
    rule for IAE/ITAE on the samples' own times (a lost frame is a gap that the
    trapezoid spans, and the count of gaps is reported beside), RMS of the
    sample-and-hold voltages over the recording, settling as the first instant
    after which ``|e|`` stays inside the band.
    """
    t = np.asarray(t, float)
    if t.size < 2:
        raise UserError("a trial needs at least two samples")
    e = np.abs(np.degrees(np.asarray(theta, float)))
    dt = np.diff(t)
    iae = float(np.sum(0.5 * (e[:-1] + e[1:]) * dt))
    itae = float(np.sum(0.5 * (t[:-1] * e[:-1] + t[1:] * e[1:]) * dt))
    # each sample's voltage holds until the next; the last one until the end of the trial
    last = max(0.0, t[0] + duration - t[-1]) if duration is not None else float(np.median(dt))
    hold = np.append(dt, last)
    span = float(hold.sum())
    rms = [float(math.sqrt(np.sum(np.asarray(v, float) ** 2 * hold) / span)) for v in (v_alpha, v_beta)]
    sign0 = np.sign(theta[0])
    overshoot = float(max(0.0, np.max(-sign0 * np.degrees(theta)))) if sign0 != 0 else float(e.max())
    out: dict[str, Any] = {"iae": iae, "itae": itae, "rms_v_alpha": rms[0], "rms_v_beta": rms[1],
                           "overshoot_deg": overshoot, "final_error_deg": float(np.degrees(theta[-1])),
                           "gaps": int(np.count_nonzero(dt > 1.5 * np.median(dt)))}
    first = t[1:] <= t[0] + RECOVERY_IAE_S + 1e-9
    out["iae_2s"] = float(np.sum((0.5 * (e[:-1] + e[1:]) * dt)[first]))
    out.update(after_recovery(t - t[0], theta, v_alpha, v_beta, recovery_s=recovery_s,
                              rad_per_count=rad_per_count, end=float(hold.sum())))
    half_step_deg = math.degrees(rad_per_count) / 2 if rad_per_count else 0.0
    outside = np.flatnonzero(e > band_deg)
    if band_deg <= half_step_deg:
        out["settle_time"] = None
        out["settle_note"] = (f"band {band_deg:g} deg is inside the ADC's half step "
                              f"{half_step_deg:.3g} deg: settling cannot be observed")
    elif outside.size == 0:
        out["settle_time"] = float(t[0])
    elif outside[-1] == e.size - 1:
        out["settle_time"] = None
    else:
        out["settle_time"] = float(t[outside[-1] + 1])
    return out


def summarise(per_repeat: list[dict[str, Any]]) -> dict[str, dict[str, float | None]]:
    """Mean, standard deviation, min and max of each metric over the repeats."""
    out = {}
    for key in METRIC_KEYS:
        vals = np.array([m[key] for m in per_repeat if m.get(key) is not None], float)
        if vals.size == 0:
            out[key] = {"mean": None, "std": None, "min": None, "max": None, "n": 0}
            continue
        out[key] = {"mean": float(vals.mean()), "std": float(vals.std(ddof=1)) if vals.size > 1 else 0.0,
                    "min": float(vals.min()), "max": float(vals.max()), "n": int(vals.size)}
    return out


def trial_metrics(processed_csv: Path, meta: dict[str, Any], band_deg: float,
                  recovery_s: float = 5.0) -> dict[str, Any]:
    """Metrics of one ingested trial recording."""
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
