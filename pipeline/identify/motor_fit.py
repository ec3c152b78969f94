"""Motor constants from clamped-rod voltage steps (model.md section 4, paper section II).

A voltage step ``V0 -> V1`` at ``t_s`` gives the first-order response

    w(t) = w0 + (K V1 - w0) (1 - exp(-(t - t_s - L) / tau))     for t > t_s + L

(``w0`` the speed before, ``L`` a dead time), fitted jointly over several
steps by nonlinear least squares with ``K``, ``tau`` and ``L`` shared and
``w0`` per step. From ``K`` and ``tau`` (section 4):

    Kt / Ra = K J / tau,   Kt = Kv (rated no-load speed),
    Ra = Kt tau / (K J),   b = (J / tau)(1 - K Kv)

with ``J`` the tested wheel's inertia from ``params.plant``. ``K Kv <= 1`` (a
wheel cannot outrun its no-load speed) is checked; ``K Kv`` and the drag
ratio ``b / (Kt Kv / Ra)`` are reported; a measured ``Ra`` gives ``Kt`` and
``b`` instead, compared with the no-load values. The dead time is measured
from the first sample that shows the new voltage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.errors import UserError
from pipeline.identify.lm import levenberg_marquardt
from pipeline.identify.recording import Recording
from pipeline.model.motor import kv_from_no_load
from pipeline.model.params import Params


@dataclass(frozen=True)
class MotorSettings:
    """How the step fit runs (params.yaml ``identify.motor``)."""

    min_settle_taus: float = 3.0   # the recording must run this many time constants past the step
    max_nfev: int = 200


@dataclass(frozen=True)
class StepWindow:
    """One step response prepared for the fit."""

    rec: Recording
    t_s: np.ndarray          # [s]
    omega: np.ndarray        # [rad/s]
    t_step: float            # first sample at the new voltage [s]
    v_before: float          # [V]
    v_after: float           # [V]
    noise: float             # speed noise [rad/s, 1 sigma]
    w0: float                # guess: speed before [rad/s]
    K: float                 # guesses
    tau: float
    dead: float


def prepare_step(rec: Recording, settings: MotorSettings = MotorSettings()) -> StepWindow:
    """Locate the step and guess ``K``, ``tau``, dead time from the data alone.

    Raises
    ------
    UserError
        No voltage step, no response to it, or a recording that ends before the wheel settles.
    """
    t, v, w = rec.t_s, rec.columns["voltage"], rec.columns["omega"]
    path = rec.path
    dv = np.abs(v - v[0])
    if dv.max() < 1e-6 * max(1.0, abs(v[0])):
        raise UserError(f"{path}: the voltage never changes (no step to fit)")
    k_s = int(np.argmax(dv > 0.5 * dv.max()))
    if k_s < 3:
        raise UserError(f"{path}: the step is at sample {k_s}: record at least a few samples before it")
    v_before = float(np.median(v[:k_s]))
    v_after = float(np.median(v[k_s:]))
    if np.max(np.abs(v[k_s:] - v_after)) > 0.05 * abs(v_after - v_before) + 1e-9:
        raise UserError(f"{path}: the voltage is not one step (it changes again after t = {t[k_s]:.6g} s)")
    if v_after == 0.0:
        raise UserError(f"{path}: the step ends at 0 V: K cannot be found from a step to zero")
    w0 = float(np.median(w[:k_s]))
    noise = float(np.std(np.diff(w[:k_s])) / math.sqrt(2)) if k_s > 3 else 0.0
    tail = w[int(0.9 * w.size):]
    w_end = float(np.median(tail))
    change = w_end - w0
    if abs(change) < max(5 * noise, 1e-9 + 1e-6 * abs(w0)):
        raise UserError(f"{path}: the wheel does not respond to the step (speed changes by "
                        f"{change:.3g} rad/s against noise of {noise:.3g} rad/s)")
    frac = (w[k_s:] - w0) / change
    k5 = k_s + int(np.argmax(frac > 0.05))
    k63 = k_s + int(np.argmax(frac > 1 - math.exp(-1)))
    tau = max((t[k63] - t[k5]) / (1 - 0.0513), t[1] - t[0])
    dead = max(t[k5] - t[k_s] - 0.0513 * tau, 0.0)
    after = t[-1] - t[k_s] - dead
    if after < settings.min_settle_taus * tau:
        raise UserError(f"{path}: the recording ends {after:.3g} s after the step, before the wheel settles "
                        f"(time constant about {tau:.3g} s; record at least "
                        f"{settings.min_settle_taus:g} time constants)")
    return StepWindow(rec=rec, t_s=t, omega=w, t_step=float(t[k_s]), v_before=v_before, v_after=v_after,
                      noise=noise, w0=w0, K=w_end / v_after, tau=float(tau), dead=float(dead))


def _model(s: StepWindow, K: float, tau: float, dead: float, w0: float) -> tuple[np.ndarray, ...]:
    """Response and its derivatives with respect to ``K``, ``tau``, dead time, ``w0``."""
    u = s.t_s - s.t_step - dead
    on = u > 0
    e = np.where(on, np.exp(-np.clip(u, 0, None) / tau), 1.0)
    span = K * s.v_after - w0
    w = w0 + span * (1 - e)
    dK = s.v_after * (1 - e)
    dtau = np.where(on, -span * e * u / tau**2, 0.0)
    ddead = np.where(on, -span * e / tau, 0.0)
    dw0 = e
    return w, dK, dtau, ddead, dw0


def fit_motor(recordings: list[Recording], params: Params, wheel: int, *, ra_measured: float | None = None,
              settings: MotorSettings = MotorSettings()) -> dict[str, Any]:
    """Fit ``K``, ``tau``, dead time to step responses of one wheel, then derive ``Kt``, ``Ra``, ``b``.

    Parameters
    ----------
    recordings : steps (``t`` [s], ``voltage`` [V], ``omega`` [rad/s])
    params : Params
        ``plant`` gives the wheel's inertia ``J``; ``motor`` the rated no-load
        speed (``Kv``) and the paper's values for comparison.
    wheel : 1 or 2
    ra_measured : armature resistance measured across the terminals [ohm], optional
    """
    if not recordings:
        raise UserError("fit motor: no step recordings given")
    if wheel not in (1, 2):
        raise UserError(f"--wheel {wheel}: must be 1 or 2")
    steps = [prepare_step(r, settings) for r in recordings]
    names = ", ".join(str(r.path) for r in recordings)
    x0 = np.array([np.median([s.K for s in steps]), np.median([s.tau for s in steps]),
                   np.median([s.dead for s in steps])] + [s.w0 for s in steps])
    lo = np.full(x0.size, -np.inf)
    hi = np.full(x0.size, np.inf)
    lo[1], lo[2] = 1e-6 * x0[1], 0.0

    def residuals(x: np.ndarray) -> np.ndarray:
        return np.concatenate([s.omega - _model(s, x[0], x[1], x[2], x[3 + i])[0] for i, s in enumerate(steps)])

    def jacobian(x: np.ndarray) -> np.ndarray:
        rows = []
        for i, s in enumerate(steps):
            _, dK, dtau, ddead, dw0 = _model(s, x[0], x[1], x[2], x[3 + i])
            J = np.zeros((s.t_s.size, x.size))
            J[:, 0], J[:, 1], J[:, 2], J[:, 3 + i] = -dK, -dtau, -ddead, -dw0
            rows.append(J)
        return np.vstack(rows)

    sol = levenberg_marquardt(residuals, jacobian, x0, lo, hi, max_nfev=settings.max_nfev)
    if not sol.converged or not np.all(np.isfinite(sol.x)):
        raise UserError(f"{names}: the step fit did not converge ({sol.message})")
    x, res, J = sol.x, sol.fun, sol.jac
    n, p = J.shape
    s2 = float(res @ res) / max(n - p, 1)
    cov = s2 * np.linalg.pinv(J.T @ J)
    K, tau, dead = (float(v) for v in x[:3])
    se_K, se_tau, se_dead = (float(math.sqrt(max(cov[i, i], 0.0))) for i in range(3))
    cKt = cov[:2, :2]

    def se(grad: list[float]) -> float:
        g = np.asarray(grad)
        return float(math.sqrt(max(g @ cKt @ g, 0.0)))

    pl, mo = params.plant, params.motor
    Jw = pl.J1 if wheel == 1 else pl.J2
    Kv = kv_from_no_load(mo.no_load_rpm, mo.v_rated)
    k_kv = K * Kv
    k_kv_se = se_K * Kv
    if k_kv > 1 + 2 * k_kv_se:
        raise UserError(f"{names}: K Kv = {k_kv:.4f} > 1: the wheel would run faster than the rated no-load "
                        f"speed ({mo.no_load_rpm:g} rpm at {mo.v_rated:g} V); check motor.no_load_rpm or the "
                        f"speed signal's scale")
    # Section 4, Kt = Kv from the rated no-load speed.
    Ra = Kv * tau / (K * Jw)
    b = (Jw / tau) * (1 - k_kv)
    emf = Kv * Kv / Ra
    no_load = {
        "Kt": Kv, "Kv": Kv, "Ra": Ra, "Ra_stderr": se([-Ra / K, Ra / tau]),
        "b": b, "b_stderr": se([-Jw * Kv / tau, -b / tau]),
        "drag_ratio": b / emf, "assumption": (f"Kt = Kv = v_rated / no-load speed ({mo.no_load_rpm:g} rpm at "
                                              f"{mo.v_rated:g} V), J = J{wheel} from params.plant"),
    }
    derived = dict(no_load)
    measured = None
    if ra_measured is not None:
        if not ra_measured > 0:
            raise UserError(f"--ra-measured {ra_measured!r}: must be a positive resistance [ohm]")
        Kt_m = K * Jw * ra_measured / tau
        b_m = Jw / tau - Kt_m**2 / ra_measured
        measured = {
            "Kt": Kt_m, "Kt_stderr": se([Kt_m / K, -Kt_m / tau]), "Kv": Kt_m, "Ra": ra_measured,
            "b": b_m, "b_stderr": se([-2 * Kt_m**2 / (K * ra_measured),
                                      -Jw / tau**2 + 2 * Kt_m**2 / (ra_measured * tau)]),
            "drag_ratio": b_m / (Kt_m**2 / ra_measured),
            "Kt_over_rated_Kv": Kt_m / Kv,
            "assumption": f"Ra measured ({ra_measured:g} ohm), Kv = Kt (SI), J = J{wheel} from params.plant",
        }
        derived = dict(measured)
    notes = []
    if k_kv > 1:
        notes.append(f"K Kv = {k_kv:.4f} exceeds 1 by less than 2 stderr: drag consistent with zero")
    per_step = []
    row = 0
    for i, s in enumerate(steps):
        m = s.t_s.size
        r_i = res[row:row + m]
        row += m
        per_step.append({**s.rec.source(), "t_step_s": s.t_step, "v_before_V": s.v_before,
                         "v_after_V": s.v_after, "w0_rad_s": float(x[3 + i]),
                         "rmse_rad_s": float(math.sqrt(r_i @ r_i / m)), "noise_rad_s": s.noise})
    out = {
        "wheel": wheel,
        "K": K, "K_stderr": se_K, "tau": tau, "tau_stderr": se_tau,
        "dead_time": dead, "dead_time_stderr": se_dead,
        "Kt": derived["Kt"], "Kv": derived["Kv"], "Ra": derived["Ra"], "b": derived["b"],
        "b_stderr": derived["b_stderr"], "drag_ratio": derived["drag_ratio"],
        "K_Kv": k_kv, "K_Kv_stderr": k_kv_se,
        "J": Jw, "J_assumption": f"J{wheel} = m r^2 / 2 from params.plant, taken as exact",
        "basis": "measured Ra" if measured else "rated no-load speed",
        "assumption": derived["assumption"],
        "from_no_load_speed": no_load,
        "from_measured_Ra": measured,
        "rmse_rad_s": float(math.sqrt(res @ res / res.size)), "n_samples": int(res.size),
        "stderr_method": "Jacobian at the solution scaled by the residual variance, s^2 (J^T J)^-1",
        "notes": notes,
        "solver": {"method": "Levenberg-Marquardt (normal equations)", "nfev": sol.nfev,
                   "message": sol.message, "initial": {"K": x0[0], "tau": x0[1], "dead_time": x0[2]}},
        "paper": {"K": mo.K, "tau": mo.tau, "Kt": mo.Kt, "Kv": mo.Kv, "Ra": mo.Ra},
        "steps": per_step,
        "sources": [{"file": str(r.path), "sha256": r.sha256} for r in recordings],
    }
    if measured:
        out["Kt_stderr"] = measured["Kt_stderr"]
        out["Ra_assumption"] = "measured"
        out["Kv_assumption"] = "Kv = Kt in SI units"
    else:
        out["Ra_stderr"] = no_load["Ra_stderr"]
        out["Kt_assumption"] = out["Kv_assumption"] = no_load["assumption"]
    return out
