"""Speed sensors that cannot follow the wheel: a clipped plateau, counts lost above a ceiling.

A plateau is genuine when the speed settles onto it as a lag settles, its slope dying
away; a sensor that saturates stops the reading at full slope. Counts lost above a
ceiling make the reading rise to it and collapse while the wheel still speeds up.
Steps at different voltages that stop at the same reading name the ceiling; a step
whose own steady speed lies just below it is not saturated.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.identify.motor_findings import MotorFinding
from pipeline.identify.motor_prep import Step, arrival_slope, smooth
from pipeline.identify.motor_solve import Fit


CLIP_SLOPE = 0.45   # a plateau arrived at without slowing (arrival_slope over 0.45; a lag's is 1/4) is the sensor's
SAME_LEVEL = 0.02   # readings within 2% (and 5 noise sigmas) of each other stop at one ceiling


def saturation(s: Step, fit: Fit, index: int) -> None:
    """A plateau the speed arrives at with its slope undiminished: a saturating sensor. Leaves it out
    (a ``sensor_saturates`` finding in ``s.findings``).

    ``fit`` (a first-order fit of the steps) gives only the direction of the step and the
    speed before it: the shape of the arrival decides (:func:`arrival_slope`: does the rise
    slow as it nears the top?), so a rise that is not first order (a current limit's
    ramp) does not make a lag's genuine plateau look abrupt. A plateau is at least ten samples of the smoothed speed within
    ``band`` (5 noise sigmas, 0.5% of the rise) of its top.
    """
    sign = 1.0 if fit.value("K") * s.v_after >= s.w0 else -1.0
    post = np.flatnonzero(s.used & (s.t_s >= s.t_step))
    w = sign * s.omega[post]
    t = s.t_s[post]
    width = max(5, post.size // 200)
    sm = smooth(w, width)
    top = float(np.max(sm))
    rise = top - sign * fit.value(f"w0_{index}")
    band = max(5 * s.noise, 0.005 * abs(rise))
    near = sm >= top - band
    if np.count_nonzero(near) < 10:
        return
    slope = arrival_slope(t, sm, top, band, width)
    if slope <= CLIP_SLOPE:
        return
    # Left out from two smoothing windows before the smoothed speed first comes within two bands of the
    # plateau: cut in time, not by value, and clear of the window whose noise decided the cut, so that
    # the noise of the samples kept is not selected.
    plateau_idx = post[max(int(np.argmax(sm >= top - 2 * band)) - 2 * width, 0):]
    s.plateau = sign * top
    s.used[plateau_idx] = False
    s.findings.append(MotorFinding("sensor_saturates", s.name, {
        "plateau_rad_s": s.plateau, "arrival_slope": slope, "samples_left_out": int(plateau_idx.size)}))


def ceiling(steps: list[Step]) -> dict[str, Any] | None:
    """The reading two or more steps stop at (clipped plateaus, collapses while rising): a sensor's limit.

    Steps at different voltages have different steady speeds: the same last reading in
    several is the sensor's, not the motor's. Returns the level [rad/s] and the steps
    that reach it, or None.
    """
    levels = [(abs(s.plateau), i) for i, s in enumerate(steps) if s.plateau is not None]
    levels += [(abs(s.peak), i) for i, s in enumerate(steps) if s.peak is not None]
    if len(levels) < 2:
        return None
    values = np.array([v for v, _ in levels])
    level = float(np.median(values))
    noise = float(np.median([s.noise for s in steps]))
    same = [i for v, i in levels if abs(v - level) <= max(SAME_LEVEL * level, 5 * noise)]
    if len({round(steps[i].v_after, 6) for i in same}) < 2:
        return None
    return {"level_rad_s": level, "steps": sorted(set(same)), "band_rad_s": max(SAME_LEVEL * level, 5 * noise)}


def below_ceiling(steps: list[Step], ceil: dict[str, Any]) -> list[int]:
    """Steps whose genuine plateau lies just below the ceiling (within twice its band): kept, and noted."""
    out = []
    for i, s in enumerate(steps):
        if s.plateau is not None or s.peak is not None or i in ceil["steps"]:
            continue
        post = s.used & (s.t_s >= s.t_step)
        top = float(np.max(np.abs(smooth(s.omega[post], max(5, int(post.sum()) // 200)))))
        if 0 <= ceil["level_rad_s"] - top <= 2 * ceil["band_rad_s"]:
            s.near_ceiling = top
            out.append(i)
    return out
