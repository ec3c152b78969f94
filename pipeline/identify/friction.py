"""Friction and rod inertia from drop tests (model.md section 3, paper eq. 8-9, Fig. 2).

Several drops are fitted jointly by nonlinear least squares
(:func:`pipeline.identify.lm.levenberg_marquardt`): the shared ratios ``G/I``, ``Cv/I``,
``Cc/I`` of the free response, and for each drop its release instant ``t0``,
release angle ``theta0`` and the sensor's angle offset. With ``G`` from the
masses (``params.plant``) the ratios give the rod's effective inertia ``I``,
``Cv`` and ``Cc``; ``I`` is compared with ``I_arm`` (wheels free) and ``I_eq``
(wheels locked) to say which hypothesis the data support.

Standard errors come from the Jacobian at the solution scaled by the
residual. Residuals of a quantised angle are not independent from sample to
sample (the rounding error of a slow swing persists for many samples), so
the covariance is the sandwich form with a Bartlett-weighted (Newey-West)
estimate of the residuals' correlation; with white residuals it reduces to
the textbook ``s^2 (J^T J)^-1``. Both are reported.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.errors import UserError
from pipeline.identify.drop_model import free_response, response_and_sensitivities, scaled_plant
from pipeline.identify.drop_prep import DropWindow, prepare_drop
from pipeline.identify.lm import levenberg_marquardt
from pipeline.identify.recording import Recording
from pipeline.model.params import Params
from pipeline.model.plant import CC as CC_SLOT
from pipeline.model.plant import CV as CV_SLOT
from pipeline.model.plant import G as G_SLOT

N_SHARED = 3          # G/I, Cv/I, Cc/I
N_PER_DROP = 3        # t0, theta0, offset


@dataclass(frozen=True)
class FrictionSettings:
    """How the drop fit runs (params.yaml ``identify.friction``)."""

    dt: float = 1e-3               # model RK4 step [s] (the simulator's)
    rest_check_s: float = 1.0      # the last stretch that must be at rest [s]
    settle_margin_s: float = 0.1   # samples kept after the rod stops [s]
    max_nfev: int = 200            # least-squares evaluations before "did not converge"
    rel_step: float = 1e-3         # relative finite-difference step for the ratios
    hac_lag_s: float = 0.05        # Bartlett window of the residual correlation [s]


@dataclass
class _Problem:
    drops: list[DropWindow]
    settings: FrictionSettings
    plant: np.ndarray
    cache_x: np.ndarray | None = None
    cache: list[np.ndarray] | None = None

    def evaluate(self, x: np.ndarray) -> list[np.ndarray]:
        """Model and sensitivities of every drop at ``x`` (cached: the Jacobian asks twice)."""
        if self.cache_x is not None and np.array_equal(x, self.cache_x):
            return self.cache
        a, c, d = x[:N_SHARED]
        outs = []
        for i, w in enumerate(self.drops):
            t0, th0, _ = x[N_SHARED + N_PER_DROP * i: N_SHARED + N_PER_DROP * (i + 1)]
            out = np.empty((6, w.t_s.size))
            response_and_sensitivities(self.plant, a, c, d, th0, w.t_s - t0, self.settings.dt,
                                       self.settings.rel_step, out)
            outs.append(out)
        self.cache_x, self.cache = x.copy(), outs
        return outs

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Recorded minus modelled angle of every drop in the window [rad]."""
        a, c, d = x[:N_SHARED]
        self.plant[G_SLOT], self.plant[CV_SLOT], self.plant[CC_SLOT] = a, c, d
        res = []
        for i, w in enumerate(self.drops):
            t0, th0, off = x[N_SHARED + N_PER_DROP * i: N_SHARED + N_PER_DROP * (i + 1)]
            theta = np.empty(w.t_s.size)
            omega = np.empty(w.t_s.size)
            free_response(self.plant, th0, w.t_s - t0, self.settings.dt, theta, omega)
            res.append(w.theta_rad - theta - off)
        return np.concatenate(res)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        outs = self.evaluate(x)
        n = sum(w.t_s.size for w in self.drops)
        J = np.zeros((n, x.size))
        row = 0
        for i, (w, out) in enumerate(zip(self.drops, outs)):
            m = w.t_s.size
            col = N_SHARED + N_PER_DROP * i
            J[row:row + m, :N_SHARED] = -out[2:5].T
            J[row:row + m, col] = out[1]          # d(-theta(t - t0))/dt0 = +omega
            J[row:row + m, col + 1] = -out[5]
            J[row:row + m, col + 2] = -1.0
            row += m
        return J


def _initial_guesses(drops: list[DropWindow], params: Params) -> list[tuple[str, np.ndarray]]:
    """Starts for the fit: the envelope's split of the decay, then all viscous, then all Coulomb."""
    finite = [w.g_over_i for w in drops if math.isfinite(w.g_over_i)]
    # No full half swing anywhere: the masses' value (with free wheels) as the start.
    a = float(np.median(finite)) if finite else params.plant.G / params.plant.I_arm

    def med(values: list[float], default: float) -> float:
        values = [v for v in values if math.isfinite(v)]
        return float(np.median(values)) if values else default

    c_floor, d_floor = 1e-4 * math.sqrt(a), 1e-4 * a
    starts = [
        ("envelope split", med([w.cv_over_i for w in drops], 0.1 * math.sqrt(a)),
         med([w.cc_over_i for w in drops], 0.01 * a)),
        ("all viscous", med([w.cv_only_over_i for w in drops], 0.1 * math.sqrt(a)), 0.0),
        ("all Coulomb", 0.0, med([w.cc_only_over_i for w in drops], 0.01 * a)),
    ]
    out = []
    for label, c, d in starts:
        x0 = [a, max(c, c_floor), max(d, d_floor)]
        for w in drops:
            x0 += [w.t0_s, w.theta0_rad, w.offset_rad]
        out.append((label, np.array(x0, dtype=float)))
    return out


def _hac_meat(G: np.ndarray, lags: int) -> np.ndarray:
    """Newey-West estimate of ``sum_t sum_s g_t g_s^T`` with Bartlett weights up to ``lags``."""
    S = G.T @ G
    for lag in range(1, min(lags, G.shape[0] - 1) + 1):
        w = 1.0 - lag / (lags + 1.0)
        C = G[lag:].T @ G[:-lag]
        S += w * (C + C.T)
    return S


def _covariances(prob: _Problem, x: np.ndarray, res: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    J = prob.jacobian(x)
    n, p = J.shape
    dof = max(n - p, 1)
    s2 = float(res @ res) / dof
    JtJ_inv = np.linalg.pinv(J.T @ J)
    cov_iid = s2 * JtJ_inv
    meat = np.zeros((p, p))
    row = 0
    for w in prob.drops:
        m = w.t_s.size
        rate = (m - 1) / (w.t_s[-1] - w.t_s[0])
        lags = max(1, int(round(prob.settings.hac_lag_s * rate)))
        G = J[row:row + m] * res[row:row + m, None]
        meat += _hac_meat(G, lags)
        row += m
    cov_hac = JtJ_inv @ meat @ JtJ_inv * (n / dof)
    return cov_iid, cov_hac, s2


def _stderr(cov: np.ndarray, grad: np.ndarray) -> float:
    return float(math.sqrt(max(grad @ cov @ grad, 0.0)))


def fit_friction(recordings: list[Recording], params: Params,
                 settings: FrictionSettings = FrictionSettings()) -> dict[str, Any]:
    """Fit ``Cv``, ``Cc`` and the rod's inertia to drop recordings, jointly.

    Parameters
    ----------
    recordings : drop tests (``t`` [s], ``theta`` [rad])
    params : Params
        ``plant`` supplies ``G`` (assumed exact) and the two inertia hypotheses;
        ``friction`` only the paper's values for comparison.

    Returns
    -------
    dict
        JSON-ready: ``Cv`` [N m s/rad], ``Cc`` [N m], ``I`` [kg m^2] with their
        ``*_stderr``; ``G_over_I``, ``Cv_over_I``, ``Cc_over_I`` (what the free
        response depends on); ``wheels`` (nearer hypothesis) with
        ``wheels_verdict`` and ``wheel_hypotheses``; ``correlation``;
        ``rmse_deg``, ``n_samples``; ``notes`` (what the data cannot give);
        ``drops`` (per recording: release instant, angle, offset, window,
        residual, sidecar); ``sources`` with sha256; ``assumptions``; ``solver``.
    """
    if not recordings:
        raise UserError("fit friction: no drop recordings given")
    params = _masses_only(params)
    drops = [prepare_drop(r, rest_check_s=settings.rest_check_s, settle_margin_s=settings.settle_margin_s)
             for r in recordings]
    prob = _Problem(drops=drops, settings=settings, plant=scaled_plant(1.0, 0.0, 0.0))
    lo = np.full(3 + N_PER_DROP * len(drops), -np.inf)
    hi = np.full(lo.size, np.inf)
    names = ", ".join(str(r.path) for r in recordings)
    noise_floor = max(math.sqrt(np.mean([w.quantum_rad**2 / 12 + w.noise_rad**2 for w in drops])), 1e-9)
    rmse_limit = 3 * noise_floor + math.radians(0.05)   # a fit that matches leaves the sensor floor
    best = None
    for label, x0 in _initial_guesses(drops, params):
        lo[:N_SHARED] = [1e-6 * x0[0], 0.0, 0.0]
        sol = levenberg_marquardt(prob.residuals, prob.jacobian, x0, lo, hi, max_nfev=settings.max_nfev)
        ok = sol.converged and np.all(np.isfinite(sol.x)) and np.all(np.isfinite(sol.fun))
        rmse = math.sqrt(float(sol.fun @ sol.fun) / sol.fun.size) if ok else math.inf
        if best is None or rmse < best[1]:
            best = (sol, rmse, x0, label)
        if ok and rmse <= rmse_limit:
            break
    sol, rmse, x0, start = best
    res = sol.fun
    if not math.isfinite(rmse):
        raise UserError(f"{names}: the friction fit did not converge ({sol.message})")
    if rmse > rmse_limit:
        raise UserError(f"{names}: the friction fit did not converge to the data (RMS error "
                        f"{math.degrees(rmse):.3g} deg against a sensor floor of "
                        f"{math.degrees(noise_floor):.3g} deg)")
    x = sol.x
    cov_iid, cov_hac, _ = _covariances(prob, x, res)
    a, c, d = x[:N_SHARED]
    G = params.plant.G
    I = G / a
    g_I = np.zeros(x.size)
    g_I[0] = -G / a**2
    g_Cv = np.zeros(x.size)
    g_Cv[0], g_Cv[1] = -c * G / a**2, G / a
    g_Cc = np.zeros(x.size)
    g_Cc[0], g_Cc[2] = -d * G / a**2, G / a
    se = {k: _stderr(cov_hac, g) for k, g in (("I", g_I), ("Cv", g_Cv), ("Cc", g_Cc))}
    se_iid = {k: _stderr(cov_iid, g) for k, g in (("I", g_I), ("Cv", g_Cv), ("Cc", g_Cc))}
    hyp = wheel_hypothesis(I, se["I"], params)
    grads = {"Cv": g_Cv, "Cc": g_Cc, "I": g_I}
    corr = {f"{p}_{q}": float((grads[p] @ cov_hac @ grads[q]) / (se[p] * se[q])) if se[p] * se[q] > 0 else 0.0
            for p, q in (("Cv", "Cc"), ("Cv", "I"), ("Cc", "I"))}
    notes = _notes(c * I, d * I, se, corr, hyp, drops)
    per_drop = []
    row = 0
    for i, w in enumerate(drops):
        m = w.t_s.size
        r_i = res[row:row + m]
        row += m
        t0, th0, off = x[N_SHARED + N_PER_DROP * i: N_SHARED + N_PER_DROP * (i + 1)]
        k = N_SHARED + N_PER_DROP * i
        per_drop.append({
            **w.rec.source(),
            "samples_used": m, "window_s": [float(w.t_s[0]), float(w.t_s[-1])],
            "t_release_s": float(t0), "t_release_stderr_s": float(math.sqrt(cov_hac[k, k])),
            "theta0_deg": math.degrees(th0), "offset_deg": math.degrees(off),
            "offset_stderr_deg": math.degrees(math.sqrt(cov_hac[k + 2, k + 2])),
            "rmse_deg": math.degrees(math.sqrt(float(r_i @ r_i) / m)),
            "quantum_deg": math.degrees(w.quantum_rad), "noise_deg": math.degrees(w.noise_rad),
            "initial_guess": {"G_over_I": w.g_over_i, "Cv_over_I": w.cv_over_i, "Cc_over_I": w.cc_over_i},
        })
    return {
        "Cv": float(c * I), "Cv_stderr": se["Cv"], "Cc": float(d * I), "Cc_stderr": se["Cc"],
        "I": float(I), "I_stderr": se["I"],
        "G_over_I": float(a), "G_over_I_stderr": float(math.sqrt(cov_hac[0, 0])),
        "Cv_over_I": float(c), "Cc_over_I": float(d),
        "wheels": hyp["supported"], "wheels_verdict": hyp["verdict"], "wheel_hypotheses": hyp,
        "rmse_deg": math.degrees(rmse), "n_samples": int(res.size), "n_drops": len(drops),
        **_adc_noise(rmse, drops),
        "stderr_method": ("Jacobian at the solution, sandwich covariance with a Newey-West "
                          f"(Bartlett, {settings.hac_lag_s:g} s) estimate of the residual correlation"),
        "stderr_iid": {"Cv": se_iid["Cv"], "Cc": se_iid["Cc"], "I": se_iid["I"]},
        "assumptions": {
            "G": G, "G_from": "params.plant masses: (m1 - m2) g l / 2, taken as exact",
            "model": "free response I thdd = G sin(theta) - sgn(thd)(Cv |thd| + Cc), Karnopp stick "
                     "zone, RK4 at dt (pipeline.model.plant.step)",
            "dt": settings.dt,
        },
        "correlation": corr,
        "at_bounds": [n for n, v in (("Cv", c), ("Cc", d)) if v <= 0.0],
        "notes": notes,
        "solver": {"method": "Levenberg-Marquardt (normal equations, Marquardt scaling)",
                   "nfev": sol.nfev, "njev": sol.njev, "message": sol.message,
                   "start": start,
                   "initial": {"G_over_I": x0[0], "Cv_over_I": x0[1], "Cc_over_I": x0[2]}},
        "paper": {"Cv": params.friction.Cv, "Cc": params.friction.Cc},
        "drops": per_drop,
        "sources": [{"file": str(r.path), "sha256": r.sha256} for r in recordings],
    }


def _notes(cv: float, cc: float, se: dict[str, float], corr: dict[str, float], hyp: dict[str, Any],
           drops: list[DropWindow]) -> list[str]:
    """What a user should know before trusting the numbers (empty when nothing stands out)."""
    notes = []
    for name, value in (("Cv", cv), ("Cc", cc)):
        if value <= 0.0:
            notes.append(f"{name} is at its bound 0: the recordings show no {name} (or cannot tell it apart)")
        elif se[name] > 0.25 * value:
            size = f"{100 * se[name] / value:.0f}% of it" if se[name] < value else "larger than the value"
            notes.append(f"{name} is poorly determined (stderr {size}): "
                         "record more drops, from larger angles, until the rod rests")
    if abs(corr["Cv_Cc"]) > 0.98:
        notes.append(f"Cv and Cc are nearly inseparable in these recordings (correlation {corr['Cv_Cc']:+.3f}); "
                     "their stderrs say how much each could trade for the other")
    if hyp["verdict"] == "undetermined":
        notes.append("the recordings cannot tell free from locked wheels (both inertias within 2 stderr)")
    if hyp["verdict"] == "neither":
        notes.append("the inertia matches neither wheel hypothesis within their difference: "
                     "check the masses in params.plant (G = (m1 - m2) g l / 2 is taken as exact)")
    if not any(np.isfinite(w.g_over_i) for w in drops):
        notes.append("no drop shows a full half swing: the start for G/I came from the masses")
    return notes


def _adc_noise(rmse_rad: float, drops: list) -> dict[str, Any]:
    """The ADC's noise before quantisation [counts, 1 sigma] from the fit's residual.

    A swinging rod's quantisation error is uniform over one step, variance
    ``q^2/12``; what the residual has beyond it is taken as noise. An upper
    bound: model error counts as noise. ``nan`` without a quantised sensor.
    """
    q = float(np.mean([w.quantum_rad for w in drops]))
    if q <= 0:
        return {"adc_noise_counts": math.nan}
    excess = max(rmse_rad**2 - q**2 / 12, 0.0)
    return {"adc_noise_counts": math.sqrt(excess) / q,
            "adc_noise_from": "sqrt(rmse^2 - q^2/12) / q: the residual beyond quantisation (an upper bound)"}


def _masses_only(params: Params) -> Params:
    """``params`` with any identified rod inertia removed: the hypotheses come from the masses."""
    if getattr(params.plant, "I_arm_fit", 0.0):
        return params.replace(plant=dataclasses.replace(params.plant, I_arm_fit=0.0))
    return params


def wheel_hypothesis(I: float, I_stderr: float, params: Params) -> dict[str, Any]:
    """Which drop-test hypothesis (model.md section 3) the fitted inertia ``I`` supports.

    ``free``: wheels keep their orientation, ``I = I_arm``; ``locked``: they
    turn with the rod, ``I = I_eq``. ``supported`` is the nearer one; its
    ``verdict`` is ``supported`` if the other lies beyond 2 stderr,
    ``undetermined`` if not, and ``neither`` if ``I`` is farther from both
    than they are from each other (the masses in ``params.plant`` are then
    suspect).
    """
    pl = _masses_only(params).plant
    cand = {"free": pl.I_arm, "locked": pl.I_eq}
    dist = {k: abs(I - v) for k, v in cand.items()}
    best = min(dist, key=dist.get)
    other = "locked" if best == "free" else "free"
    gap = abs(pl.I_eq - pl.I_arm)
    if dist[best] > gap:
        verdict = "neither"
    elif dist[other] <= 2 * I_stderr:
        verdict = "undetermined"   # the other hypothesis lies within 2 stderr too
    else:
        verdict = "supported"
    return {
        "supported": best, "verdict": verdict,
        "I_free": pl.I_arm, "I_locked": pl.I_eq,
        "rel_dev_free": (I - pl.I_arm) / pl.I_arm, "rel_dev_locked": (I - pl.I_eq) / pl.I_eq,
        "z_free": (I - pl.I_arm) / I_stderr if I_stderr > 0 else math.inf,
        "z_locked": (I - pl.I_eq) / I_stderr if I_stderr > 0 else math.inf,
    }
