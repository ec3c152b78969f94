"""Speed sensors that cannot follow the wheel: a clipped plateau, counts lost above a ceiling.

A plateau is genuine when the speed settles onto it as a lag settles, its slope dying
away; a sensor that saturates stops the reading at full slope. Counts lost above a
ceiling make the reading rise to it and collapse while the wheel still speeds up.
Steps at different voltages that stop at the same reading name the ceiling; a step
whose own steady speed lies just below it is not saturated.
"""

from __future__ import annotations

import numpy as np

from pipeline.identify.motor_prep import Step, smooth
from pipeline.identify.motor_solve import Fit, fit_steps


def saturation(s: Step, fit: Fit, index: int) -> None:
    """A plateau the speed reaches too abruptly for a lag: a saturating sensor. Leaves it out."""
    sign = 1.0 if fit.value("K") * s.v_after >= s.w0 else -1.0
    post = np.flatnonzero(s.used & (s.t_s >= s.t_step))
    w = sign * s.omega[post]
    t = s.t_s[post]
    sm = smooth(w, max(5, post.size // 200))
    top = float(np.max(sm))
    rise = top - sign * fit.value(f"w0_{index}")
    band = max(5 * s.noise, 0.005 * abs(rise))
    near = sm >= top - band
    k_hit = int(np.argmax(near))
    tau = fit.value("tau")
    dwell = 0.3 * tau
    k_before = int(np.searchsorted(t, t[k_hit] - dwell))
    if k_before <= 0 or np.count_nonzero(near) < 10:
        return
    approach = (top - sm[k_before]) / band   # a lag's approach: exp(0.3) = 1.35 bands in 0.3 tau
    if approach < 3.0:
        return
    # Left out from two smoothing windows before the smoothed speed first comes within two bands of the
    # plateau: cut in time, not by value, and clear of the window whose noise decided the cut, so that
    # the noise of the samples kept is not selected.
    width = max(5, post.size // 200)
    plateau_idx = post[max(int(np.argmax(sm >= top - 2 * band)) - 2 * width, 0):]
    censored = Step(**{**s.__dict__, "used": s.used.copy(), "warnings": []})
    censored.used[plateau_idx] = False
    try:
        cf = fit_steps([censored], "first")
    except (ValueError, np.linalg.LinAlgError):
        return
    w_inf = sign * cf.value("K") * s.v_after
    if w_inf - top < 2 * band + 2 * abs(s.v_after) * cf.se("K"):
        return
    s.plateau = sign * top
    s.used[plateau_idx] = False
    beyond = (w_inf - top) / max(rise, 1e-12)
    extrapolated = (f"; K V lies {beyond:.0%} beyond the last speed seen, so K rests on the shape of the rise "
                    f"alone (step below the plateau to measure it)") if beyond > 0.2 else ""
    s.warnings.append(f"{s.name}: the speed stops at a plateau of {sign * top:.4g} rad/s below K V = "
                      f"{sign * w_inf:.4g} rad/s, reached at full slope: the speed sensor saturates; "
                      f"its {plateau_idx.size} samples there are left out{extrapolated}")


