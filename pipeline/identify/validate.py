"""A fit scored on recordings it did not see (``rwp fit friction|motor --validate OTHER.csv``).

The fitted model is held fixed; only what every recording has of its own is fitted on
the held-out one (a drop's release instant and angle, or the swing under way, and its
sensor offset; a step's speed before it). The score is MATLAB ``compare``'s normalised
fit, ``100 (1 - |y - y_model| / |y - mean(y)|)`` percent over the samples the fit would
use (100: exact; 0: no better than the mean), beside the RMS residual, the sensor's
floor or noise, and the residual's pattern: the swing-by-swing amplitude test for a
drop (:func:`pipeline.identify.drop_stats.swing_structure`), the residual's
correlation time for a step. A held-out recording that the model fits far worse than
its own recordings says the fit does not carry over (another rig state, a fault).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pipeline.errors import UserError
from pipeline.identify import lsq
from pipeline.identify.drop_fit import N_PER_DROP, SHARED, DropProblem, floor_rad
from pipeline.identify.drop_prep import prepare_drop
from pipeline.identify.drop_stats import swing_structure
from pipeline.identify.motor_models import EXTRA
from pipeline.identify.motor_prep import prepare_step
from pipeline.identify.motor_solve import StepProblem, acf_lag
from pipeline.identify.motor_words import describe
from pipeline.identify.fit_recordings import Recording
from pipeline.model.params import IdentifyFriction, IdentifyMotor

WORSE = 1.5     # a held-out RMS this many times the fit's own (and above twice the floor) does not carry over


def nrmse_fit_percent(y: np.ndarray, y_model: np.ndarray) -> float:
    """MATLAB ``compare``'s fit: ``100 (1 - |y - y_model| / |y - mean(y)|)`` [%]."""
    spread = float(np.linalg.norm(y - np.mean(y)))
    return 100.0 * (1.0 - float(np.linalg.norm(y - y_model)) / spread) if spread > 0 else -math.inf


def validate_friction(fit: dict[str, Any], recordings: list[Recording],
                      settings: IdentifyFriction = IdentifyFriction()) -> list[dict[str, Any]]:
    """Each held-out free swing under the fitted friction, its start and offset fitted alone."""
    model = fit["model"]
    shared = np.array([fit["G_over_I"], fit["Cv_over_I"], fit["Cc_over_I"], fit["Cq_over_I"]])[:len(SHARED[model])]
    out = []
    for rec in recordings:
        w = prepare_drop(rec, settle_margin_s=settings.settle_margin_s)
        prob = DropProblem(drops=[w], dt=settings.dt, n_shared=len(shared))
        x0 = np.concatenate([shared, [w.t0_s, w.theta0_rad, w.offset_rad] if w.from_rest else
                             [w.theta0_rad, w.omega0_rad_s, w.offset_rad]])
        free = slice(len(shared), len(shared) + N_PER_DROP)

        def res(z: np.ndarray) -> np.ndarray:
            return prob.residuals(np.concatenate([shared, z]))

        def jac(z: np.ndarray) -> np.ndarray:
            return prob.jacobian(np.concatenate([shared, z]))[:, free]

        z0 = x0[free]
        sol = lsq.solve(res, jac, z0, np.full(z0.size, -np.inf), np.full(z0.size, np.inf), settings.max_nfev)
        if not sol.ok:
            raise UserError(f"{rec.path}: the fitted model cannot be started on this recording ({sol.message})")
        x = np.concatenate([shared, sol.x])
        model_theta = prob.model_one(x, 0)[0]
        r = sol.fun
        floor = floor_rad([w])
        rmse = math.sqrt(float(r @ r) / r.size)
        st = swing_structure(prob, x, r)
        own = math.radians(fit["rmse_deg"])
        carries = not st["structured"] and (rmse <= WORSE * own or rmse <= 2 * floor)
        out.append({
            **rec.source(), "samples_used": int(r.size), "window_s": [float(w.t_s[0]), float(w.t_s[-1])],
            "start": w.start,
            "fit_percent": nrmse_fit_percent(w.theta_rad, model_theta),
            "rmse_deg": math.degrees(rmse), "fit_rmse_deg": fit["rmse_deg"], "sensor_floor_deg": math.degrees(floor),
            "pattern": st,
            "verdict": "carries over" if carries else "does not carry over",
            "verdict_reason": (f"RMS {math.degrees(rmse):.3g} deg against the fit's own {fit['rmse_deg']:.3g} deg "
                               f"({rmse / own:.2g} x; sensor floor {math.degrees(floor):.3g} deg), swing pattern "
                               f"p = {st['p_value']:.2g}"
                               + ("" if carries else ": the fitted friction does not describe this recording "
                                  "(another state of the rig, or a fault of this log)")),
        })
    return out


def validate_motor(fit: dict[str, Any], recordings: list[Recording],
                   settings: IdentifyMotor = IdentifyMotor()) -> list[dict[str, Any]]:
    """Each held-out step under the fitted K, tau, dead time (and extra term, dead zone), its speed
    before the step fitted alone."""
    model = fit["model"]
    extra = EXTRA[model]
    with_v0 = "V0" in fit
    shared = [fit["K"], fit["tau"], fit["dead_time"]] + ([fit[extra]] if extra else []) + \
        ([fit["V0"]] if with_v0 else [])
    out = []
    for rec in recordings:
        s = prepare_step(rec, settings)
        prob = StepProblem([s], model, len(shared), with_v0)

        def res(z: np.ndarray) -> np.ndarray:
            return prob.residuals(np.concatenate([shared, z]))

        def jac(z: np.ndarray) -> np.ndarray:
            return prob.jacobian(np.concatenate([np.asarray(shared, float), z]))[:, len(shared):]

        sol = lsq.solve(res, jac, np.array([s.w0]), np.array([-np.inf]), np.array([np.inf]), settings.max_nfev)
        r = sol.fun
        idx = np.flatnonzero(s.used)
        y = s.omega[idx]
        rmse = math.sqrt(float(r @ r) / r.size)
        _, tau_int = acf_lag(r)
        structured = tau_int > 5.0 and rmse > 2.0 * max(s.noise, 1e-12)
        own = fit["rmse_rad_s"]
        carries = not structured and (rmse <= WORSE * own or rmse <= 2.0 * s.noise)
        out.append({
            **rec.source(), "samples_used": int(r.size), "v_after_V": s.v_after,
            "fit_percent": nrmse_fit_percent(y, y - r),
            "rmse_rad_s": rmse, "fit_rmse_rad_s": own, "noise_rad_s": s.noise,
            "pattern": {"correlation_time_samples": tau_int, "structured": bool(structured)},
            "verdict": "carries over" if carries else "does not carry over",
            "verdict_reason": (f"RMS {rmse:.3g} rad/s against the fit's own {own:.3g} rad/s ({rmse / own:.2g} x; "
                               f"noise {s.noise:.3g} rad/s), residual correlation time {tau_int:.3g} samples"
                               + ("" if carries else ": the fitted motor does not describe this step (another "
                                  "voltage range, a sensor limit, or a fault of this log)")),
            "warnings": describe(s.findings)["warnings"],
        })
    return out
