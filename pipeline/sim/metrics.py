"""Performance metrics of a closed-loop run, one definition for simulations and trials.

docs/model.md section 8. Angles in degrees, times in seconds, on the samples' own times
(a simulation's ``dt`` grid, a trial's control periods; a lost frame is a gap that the
trapezoid spans, and the count of gaps is reported beside):

- ``iae`` = int |e| dt, ``itae`` = int t |e| dt: trapezoid rule; ``iae_2s``: IAE over the
  first :data:`RECOVERY_IAE_S` (the recovery);
- ``rms_v_alpha``, ``rms_v_beta``: RMS of the sample-and-hold voltages (each sample's
  voltage holds until the next, the last until the end of the run);
- ``settle_time``: the first instant after which ``|e|`` stays inside the band (None/NaN
  if it never does);
- ``overshoot_deg``: beyond zero, opposite the initial angle; ``final_error_deg``: the
  angle at the end;
- from ``recovery_s`` on, what the hardware feels once the rod is up:
  ``relay_switches_per_s`` (direction-relay sign changes of the commands, both motors
  summed, a 0 leaves a relay where it is), ``rms_v_after_recovery`` =
  ``sqrt(mean((V1^2 + V2^2) / 2))`` of the held voltages, ``upright_code_frac`` (the
  share of that time whose measured angle is the upright code, within half a count of
  the calibration's upright).

The compiled loop (:mod:`pipeline.sim.core`) accumulates the same quantities while it
integrates (a batch of runs records nothing it could score afterwards); a test checks
that :func:`series_metrics` of a recorded simulation gives its numbers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from pipeline.control.controller import REST_HALF_COUNTS
from pipeline.errors import UserError

METRIC_KEYS = ("iae", "itae", "rms_v_alpha", "rms_v_beta", "settle_time", "overshoot_deg",
               "final_error_deg", "iae_2s", "relay_switches_per_s", "rms_v_after_recovery",
               "upright_code_frac")
RECOVERY_IAE_S = 2.0    # the recovery's IAE window [s]
UPRIGHT_HALF_COUNTS = REST_HALF_COUNTS  # the upright code about the calibration, as the controller's rest


def relay_positions(v: np.ndarray) -> np.ndarray:
    """Direction relay after each sample (1: negative): a 0 V command leaves it where it was."""
    v = np.asarray(v, float)
    pos = np.where(v > 0, 0.0, np.where(v < 0, 1.0, np.nan))
    pos = pd.Series(pos).ffill().fillna(0.0).to_numpy()  # both relays start positive (reset)
    return pos


def after_recovery(t: np.ndarray, theta: np.ndarray, v_alpha: np.ndarray, v_beta: np.ndarray, *,
                   recovery_s: float, rad_per_count: float | None, end: float,
                   hold: np.ndarray | None = None) -> dict[str, float | None]:
    """What the hardware feels once the rod is up, from ``recovery_s`` to ``end``.

    ``relay_switches_per_s``: direction-relay sign changes, both motors summed, per
    second; ``rms_v_after_recovery``: ``sqrt(mean((v_alpha^2 + v_beta^2) / 2))`` over the
    time, each sample weighted by ``hold`` (how long it holds: until the next sample; equal
    weights if not given); ``upright_code_frac``: share of that time measuring the upright
    code (``theta`` within half a count of the calibration's upright). None when the
    recording ends first.
    """
    t = np.asarray(t, float)
    after = t >= recovery_s - 1e-9
    span = end - recovery_s
    if span <= 0 or not after.any():
        return {"relay_switches_per_s": None, "rms_v_after_recovery": None, "upright_code_frac": None}
    w = (np.ones(t.size) if hold is None else np.asarray(hold, float))[after]
    if not w.sum() > 0:
        return {"relay_switches_per_s": None, "rms_v_after_recovery": None, "upright_code_frac": None}
    switches = 0
    for v in (v_alpha, v_beta):
        pos = relay_positions(v)
        switches += int(np.count_nonzero(np.diff(pos)[after[1:]]))
    va, vb = np.asarray(v_alpha, float)[after], np.asarray(v_beta, float)[after]
    out = {"relay_switches_per_s": switches / span,
           "rms_v_after_recovery": float(np.sqrt(np.sum(0.5 * (va ** 2 + vb ** 2) * w) / w.sum())),
           "upright_code_frac": None}
    if rad_per_count:
        th = np.asarray(theta, float)[after]
        out["upright_code_frac"] = float(np.sum((np.abs(th) <= UPRIGHT_HALF_COUNTS * rad_per_count) * w)
                                         / w.sum())
    return out


def series_metrics(t: np.ndarray, theta: np.ndarray, v_alpha: np.ndarray, v_beta: np.ndarray,
                   *, band_deg: float = 1.0, rad_per_count: float | None = None,
                   duration: float | None = None, recovery_s: float = 5.0,
                   theta_meas: np.ndarray | None = None) -> dict[str, Any]:
    """The metrics of the module docstring for one recorded run.

    ``theta`` [rad] is scored; ``theta_meas`` [rad] (default ``theta``: a rig records only
    what it measured) is what the upright-code share counts. ``duration`` [s] is the run's
    length from ``t[0]`` (the last sample's voltage holds until then); without it the last
    sample holds one median period. With ``rad_per_count`` a settling band inside the ADC's
    half step is refused (None and a ``settle_note``): inside the quantisation "settled"
    cannot be seen.
    """
    t = np.asarray(t, float)
    if t.size < 2:
        raise UserError("a trial needs at least two samples")
    theta = np.asarray(theta, float)
    e = np.abs(np.degrees(theta))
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
    out.update(after_recovery(t - t[0], theta if theta_meas is None else theta_meas, v_alpha, v_beta,
                              recovery_s=recovery_s, rad_per_count=rad_per_count, end=span, hold=hold))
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
