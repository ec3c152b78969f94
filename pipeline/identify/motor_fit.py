"""Motor constants from clamped-rod voltage steps (docs/model.md section 4, paper section II).

A voltage step ``V0 -> V1`` at ``t_s`` gives, to first order, the response

    w(t) = w0 + (K V1 - w0) (1 - exp(-(t - t_s - L) / tau))     for t > t_s + L

(``w0`` the speed before, ``L`` a dead time), fitted jointly over several
steps (:func:`scipy.optimize.least_squares`, bounded, ``x_scale='jac'``, a
robust first pass against outlier samples) with ``K``, ``tau``, ``L`` shared
and ``w0`` per step. Two second-order alternatives are fitted beside it
(:mod:`pipeline.identify.motor_models`: an electrical time constant, a current
limit) and the information criterion (BIC, on the effective number of
independent samples) says which the data support. From ``K`` and ``tau``
(section 4):

    Kt / Ra = K J / tau,   Kt = Kv (rated no-load speed),
    Ra = Kt tau / (K J),   b = (J / tau)(1 - K Kv)

with ``J`` the tested wheel's inertia from ``params.plant``; a measured ``Ra``
gives ``Kt`` and ``b`` instead. Derived values carry the fit's covariance
through (the ``uncertainties`` package).

The fit knows when it is wrong. It reads a pulse tachometer as one (the mean
speed over each pulse interval, held), cuts a step where the speed falls
against the step (a slip, a brown-out, a corrupt log), leaves out a plateau
that the speed reaches too abruptly (a saturating sensor), and warns, each
warning naming its cause: a parameter at a bound, those three, structured
residuals (a second-order model fits better), a gain ``K`` that depends on the
voltage (a dead zone: ``w_ss = K (V - V0)``), steps that disagree, a negative
derived ``b`` or ``Ra`` and the assumption that makes it so. Each check returns a
:class:`~pipeline.identify.motor_findings.MotorFinding` (its kind and numbers), kept on the
result as ``findings`` and worded in :mod:`pipeline.identify.motor_words`. Standard errors
are HAC (Newey-West, :mod:`statsmodels`) over each step's residuals, widened
by the scatter between steps when they disagree. A result with no value to
trust (no usable step, ``K`` or ``tau`` at a bound, no convergence) is a
:class:`~pipeline.errors.UserError` (exit 2, nothing written); otherwise the
result carries ``verdict`` ``good`` or ``misfit`` and its ``warnings``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence, cast

import numpy as np
from scipy.special import chdtrc

from pipeline.errors import UserError
from pipeline.identify import motor_models as mm
from pipeline.identify.fit_results import MotorFit
from pipeline.identify.motor_ceiling import below_ceiling, ceiling, saturation
from pipeline.identify.motor_findings import MotorFinding
from pipeline.identify.motor_prep import CollapsedStep, Step, prepare_step
from pipeline.identify.motor_solve import Fit, acf_lag, at_bound, bic, collapse_extra, fit_steps, undetermined
from pipeline.identify.motor_words import describe, verdict_reason
from pipeline.identify.fit_recordings import Recording
from pipeline.model.motor import kv_from_no_load
from pipeline.model.params import IdentifyMotor, Motor, Params

MotorSettings = IdentifyMotor   # how the step fit runs: identify.motor (a name others import from here)
BIC_DECISIVE = 10.0      # a BIC difference above this is "very strong" evidence (Kass & Raftery 1995)
Z_WARN = 3.0             # a discrepancy beyond this many standard errors is reported


def _derived(K_u: Any, tau_u: Any, Jw: float, Kv: float, ra_measured: float | None, wheel: int,
             mo: Motor) -> dict[str, Any]:
    """Ra, Kt, b, K Kv with propagated uncertainty, and the assumption each rests on."""
    k_kv = K_u * Kv
    Ra = Kv * tau_u / (K_u * Jw)
    b = (Jw / tau_u) * (1 - k_kv)
    emf = Kv * Kv / Ra
    rated = (f"Kt = Kv = v_rated / no-load speed ({mo.no_load_rpm:g} rpm at {mo.v_rated:g} V), "
             f"J = J{wheel} from params.plant")
    no_load = {"Kt": Kv, "Kv": Kv, "Ra": Ra.n, "Ra_stderr": Ra.s, "b": b.n, "b_stderr": b.s,
               "drag_ratio": (b / emf).n, "assumption": rated}
    measured = None
    if ra_measured is not None:
        Kt_m = K_u * Jw * ra_measured / tau_u
        b_m = Jw / tau_u - Kt_m**2 / ra_measured
        measured = {"Kt": Kt_m.n, "Kt_stderr": Kt_m.s, "Kv": Kt_m.n, "Ra": ra_measured, "b": b_m.n,
                    "b_stderr": b_m.s, "drag_ratio": (b_m / (Kt_m**2 / ra_measured)).n,
                    "Kt_over_rated_Kv": (Kt_m / Kv).n,
                    "assumption": f"Ra measured ({ra_measured:g} ohm), Kv = Kt (SI), J = J{wheel} from params.plant"}
    return {"K_Kv": k_kv, "no_load": no_load, "measured": measured}


def _sensor_limits(steps: list[Step], ceil: dict[str, Any] | None, near: list[int], K: float, se_K: float,
                   names: str) -> list[MotorFinding]:
    """What the speed sensor's limits did: the ceiling the steps share (and the voltage to step at to
    stay below it), K extrapolated beyond the speeds seen, and the plateaus kept just below the ceiling."""
    found = []
    if ceil:
        level = ceil["level_rad_s"]
        v_safe = level / abs(K) if K else math.inf
        counts = [s.rec.meta.get("counts_per_rev") for s in steps if s.rec.meta.get("counts_per_rev")]
        found.append(MotorFinding("sensor_ceiling", names, {
            "level_rad_s": level,
            "count_rate_per_s": level * counts[0] / (2 * math.pi) if counts else None,
            "counts_per_rev": counts[0] if counts else None,
            "voltages_V": [steps[i].v_after for i in ceil["steps"]], "v_max_V": 0.97 * v_safe}))
    for s in steps:
        last = s.plateau if s.plateau is not None else s.peak
        if last is None:
            continue
        beyond = (abs(K * s.v_after) - abs(last)) / max(abs(last - s.w0), 1e-12)
        if beyond > 0.2 and all(x.plateau is not None or x.peak is not None for x in steps):
            found.append(MotorFinding("k_extrapolated", s.name, {
                "kv_rad_s": K * s.v_after, "beyond": beyond, "last_rad_s": last}))
    for i in near:    # near the ceiling: there is one
        ceiling_level = cast(dict[str, Any], ceil)["level_rad_s"]
        s = steps[i]
        found.append(MotorFinding("plateau_below_ceiling", s.name, {
            "plateau_rad_s": s.near_ceiling, "ceiling_rad_s": ceiling_level, "kv_rad_s": K * s.v_after,
            "kv_stderr_rad_s": abs(s.v_after) * se_K}))
    return found


def _ufloats(fit: Fit) -> Sequence[Any]:   # (K, tau) as uncertainties' (untyped) correlated values
    from uncertainties import correlated_values, ufloat

    x = [fit.value("K"), fit.value("tau")]
    c = fit.cov[:2, :2]
    try:
        values: Sequence[Any] = correlated_values(x, c)
        return values
    except Exception:   # a singular covariance: no correlation to carry
        return ufloat(x[0], math.sqrt(max(c[0, 0], 0))), ufloat(x[1], math.sqrt(max(c[1, 1], 0)))


def _voltage_check(per_step: list[dict[str, Any]]) -> dict[str, Any] | None:
    """``w_ss = K (V - V0)`` over the steps' own steady states, weighted; None below two voltages."""
    V = np.array([p["v_after_V"] for p in per_step])
    if np.unique(np.round(V, 6)).size < 2:
        return None
    wss = np.array([p["w_ss_rad_s"] for p in per_step])
    se = np.array([max(p["w_ss_stderr"], 1e-12) for p in per_step])
    A = np.column_stack([V, -np.ones_like(V)]) / se[:, None]
    coef, *_ = np.linalg.lstsq(A, wss / se, rcond=None)
    cov = np.linalg.pinv(A.T @ A)
    dof = V.size - 2
    chi2 = float(np.sum(((wss - (coef[0] * V - coef[1])) / se) ** 2))
    if dof > 0:
        cov = cov * max(1.0, chi2 / dof)
    K1, KV0 = coef
    V0 = KV0 / K1
    # delta method for V0 = (K V0) / K
    g = np.array([-KV0 / K1**2, 1.0 / K1])
    se_V0 = float(math.sqrt(max(g @ cov @ g, 0.0)))
    return {"K": float(K1), "K_stderr": float(math.sqrt(cov[0, 0])), "V0": float(V0), "V0_stderr": se_V0,
            "chi2": chi2, "dof": dof}


# ----------------------------------------------------------------------------- the command's core
def fit_motor(recordings: list[Recording], params: Params, wheel: int, *, ra_measured: float | None = None,
              settings: MotorSettings = MotorSettings()) -> MotorFit:
    """See :func:`_fit_motor`; BLAS runs on one thread (on a shared 2-core machine a threaded SVD of
    the tall Jacobian costs five times more than one thread: benchmarks/coverage_motor.py)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _fit_motor(recordings, params, wheel, ra_measured=ra_measured, settings=settings)


def _fit_motor(recordings: list[Recording], params: Params, wheel: int, *, ra_measured: float | None = None,
               settings: MotorSettings = MotorSettings()) -> MotorFit:
    """Fit ``K``, ``tau``, dead time to step responses of one wheel, then derive ``Kt``, ``Ra``, ``b``.

    Parameters
    ----------
    recordings : steps (``t_s`` [s], ``voltage_V`` [V], ``omega_rad_s`` [rad/s])
    params : Params
        ``plant`` gives the wheel's inertia ``J``; ``motor`` the rated no-load
        speed (``Kv``) and the paper's values for comparison.
    wheel : 1 or 2
    ra_measured : armature resistance measured across the terminals [ohm], optional

    Raises
    ------
    UserError
        When no value of the result can be trusted (exit 2, nothing written).
    """
    if not recordings:
        raise UserError("fit motor: no step recordings given")
    if wheel not in (1, 2):
        raise UserError(f"--wheel {wheel}: must be 1 or 2")
    if ra_measured is not None and not ra_measured > 0:
        raise UserError(f"--ra-measured {ra_measured!r}: must be a positive resistance [ohm]")
    if settings.model not in ("auto",) + mm.MODELS:
        raise UserError(f"identify.motor.model = {settings.model!r}: must be auto, {', '.join(mm.MODELS)}")
    steps, ceil, found = _usable_steps(recordings, settings)
    names = ", ".join(s.name for s in steps)
    near = below_ceiling(steps, ceil) if ceil else []
    for s in steps:
        found.extend(s.findings)
    fit, fits, bics, chosen, start, n_eff = _chosen_model(steps, settings, names, found)
    fit, per_step, spread, vcheck, dead_zone = _steps_and_scatter(steps, fit, chosen, settings, start, names,
                                                                  found)
    return _motor_result(steps, fit, fits, bics, chosen, n_eff, spread, vcheck, dead_zone, per_step, ceil, near,
                         params, wheel, ra_measured, names, found)


def _usable_steps(recordings: list[Recording], settings: MotorSettings) -> tuple[list[Step], dict[str, Any] | None,
                                                                                  list[MotorFinding]]:
    """The steps that can be fitted (saturation judged, a collapse at the sensor's ceiling kept below it),
    the sensor's ceiling, and a finding for each step left out; no usable step is a :class:`UserError`."""
    steps: list[Step] = []
    refused: list[tuple[str, str]] = []    # (the recording, why it is refused)
    collapsed: list[CollapsedStep] = []
    for r in recordings:
        try:
            steps.append(prepare_step(r, settings))
        except CollapsedStep as exc:
            collapsed.append(exc)
        except UserError as exc:
            if len(recordings) == 1:
                raise
            refused.append((str(r.path), str(exc)))
    if steps:
        # Saturation: judged on the shape of each step's arrival, which then leaves the plateau out.
        pre = fit_steps(steps, "first", settings)
        for i, s in enumerate(steps):
            saturation(s, pre, i)
    # A reading several steps stop at is the sensor's ceiling; a step that collapsed there while
    # rising (too early to fit alone) keeps its rise below it.
    ceil = ceiling(steps + [c.step for c in collapsed])
    first_collapsed = len(steps)
    for k, c in enumerate(collapsed):
        if ceil and first_collapsed + k in ceil["steps"]:
            steps.append(c.step)
        elif len(recordings) == 1:
            raise c
        else:
            refused.append((c.step.name, str(c)))
    if not steps:
        raise UserError("fit motor: no step is usable: " + "; ".join(why for _, why in refused))
    ceil = ceiling(steps)
    return steps, ceil, [MotorFinding("step_left_out", name, {"refusal": why}) for name, why in refused]


def _chosen_model(steps: list[Step], settings: MotorSettings, names: str,
                  found: list[MotorFinding]) -> tuple[Fit, dict[str, Fit], dict[str, float], str, dict[str, float], float]:
    """Every candidate model fitted, the one the BIC supports kept, and the checks that refuse a fit
    with nothing to trust (``K`` or ``tau`` pinned) or warn of one that stopped short or sits at a bound."""
    pre = fit_steps(steps, "first", settings)

    models = mm.MODELS if settings.model == "auto" else (settings.model,)
    start = {"K": pre.value("K"), "tau": pre.value("tau"), "dead_time": pre.value("dead_time")}
    fits = {m: fit_steps(steps, m, settings, start) for m in models}
    if "first" in fits:
        fits = {m: collapse_extra(fits["first"], f) for m, f in fits.items()}
    best_rss = min(fits.values(), key=lambda f: f.rss)     # "first" on a tie (a collapsed candidate)
    tau_int = float(np.mean([acf_lag(r)[1] for r in best_rss.resid]))
    n_eff = float(max(round(best_rss.n / tau_int), 10))    # whole samples: no last-digit noise in the BICs
    bics = {m: bic(f, n_eff) for m, f in fits.items()}
    chosen = "first" if "first" in fits else models[0]
    alt = min((m for m in fits if m != chosen), key=lambda m: bics[m], default=None)
    if alt is not None and bics[chosen] - bics[alt] > BIC_DECISIVE:
        found.append(MotorFinding("structured_residual", names, {
            "model": alt, "bic_gap": bics[chosen] - bics[alt], "n_effective": n_eff}))
        chosen = alt
    fit = fits[chosen]
    if not fit.success or not np.all(np.isfinite(fit.x)):
        raise UserError(f"{names}: the step fit did not converge ({fit.message})")
    if not fit.converged:
        found.append(MotorFinding("not_converged", names, {"gain_variances": fit.gap}))
    for key, why in (("K", "the speed does not follow the voltage"),
                     ("tau", "the response is a jump, faster than the samples can show (a corrupt log, "
                             "or the speed sensor's own filter)")):
        below_sample = key == "tau" and fit.value(key) < min(x.dt for x in steps)
        pinned = at_bound(fit, key) or fit.se(key) == 0 or below_sample
        if pinned:
            raise UserError(f"{names}: {key} = {fit.value(key):.4g} is pinned at its bound (or below one "
                            f"sample): {why}; "
                            f"no value of the fit can be trusted")
    if at_bound(fit, "dead_time") and fit.value("dead_time") > 0:
        found.append(MotorFinding("dead_time_at_upper", names, {"dead_time_s": fit.value("dead_time")}))
    elif at_bound(fit, "dead_time") and fit.value("dead_time") < 0:
        found.append(MotorFinding("dead_time_at_lower", names))
    return fit, fits, bics, chosen, start, n_eff


def _steps_and_scatter(steps: list[Step], fit: Fit, chosen: str, settings: MotorSettings, start: dict[str, float],
                       names: str, found: list[MotorFinding]) -> tuple[Fit, list[dict[str, Any]], dict[str, Any] | None,
                                                                 dict[str, Any] | None, bool]:
    """Each step's own fit, the voltage check (a dead zone refits with ``V0``), and the steps' scatter:
    where they disagree beyond chance the joint fit's covariance is widened by the Birge ratio."""
    # Per-step fits and the scatter between them.
    per_step_fits = [fit] if len(steps) == 1 else [fit_steps([s], chosen, settings, start) for s in steps]
    per_step = []
    for i, s in enumerate(steps):
        f1 = per_step_fits[i]
        wi = 0 if len(steps) > 1 else i
        r_i = fit.resid[i]
        Ki, se_Ki = f1.value("K"), f1.se("K")
        per_step.append({
            **s.rec.source(), "t_step_s": s.t_step, "v_before_V": s.v_before, "v_after_V": s.v_after,
            "w0_rad_s": float(fit.value(f"w0_{i}")), "w0_stderr": fit.se(f"w0_{i}"),
            "K": Ki, "K_stderr": se_Ki, "tau": f1.value("tau"), "tau_stderr": f1.se("tau"),
            "dead_time": f1.value("dead_time"), "dead_time_stderr": f1.se("dead_time"), "w_ss_rad_s": Ki * s.v_after, "w_ss_stderr": abs(se_Ki * s.v_after),
            "rmse_rad_s": float(math.sqrt(r_i @ r_i / max(r_i.size, 1))), "noise_rad_s": s.noise,
            "samples_used": int(r_i.size), "hac_lag_samples": f1.lags[wi],
            "sensor": (f"pulse tachometer, {s.step_rad:.4g} rad per pulse (from the hold times)"
                       if s.step_rad else "speed read as sampled"),
            "t_cut_s": s.t_cut, "plateau_rad_s": s.plateau, "collapse_rad_s": s.peak,
            "cut_by_sensor": s.plateau is not None or s.peak is not None,
            "warnings": describe(s.findings)["warnings"],
        })
    inflate = {"K": 1.0, "tau": 1.0}
    spread = None
    vcheck = _voltage_check(per_step) if len(steps) >= 2 else None
    dead_zone = bool(vcheck and abs(vcheck["V0"]) > Z_WARN * vcheck["V0_stderr"])
    if dead_zone:
        fit_v0 = fit_steps(steps, chosen, settings, start, with_v0=True)
        # The steps' own steady speeds said V0; the joint fit with V0 must say it too.
        dead_zone = abs(fit_v0.value("V0")) > Z_WARN * fit_v0.se("V0")
    if dead_zone:
        fit = fit_v0
        found.append(MotorFinding("dead_zone", names, {"V0_V": fit.value("V0"), "V0_stderr_V": fit.se("V0")}))
    # The steps' scatter, over the steps whose own fit measures K: a step cut short by the sensor (a
    # plateau left out, a collapse) gives K only by extrapolating its rise, and joins the joint fit alone.
    whole = [i for i, st in enumerate(steps) if st.plateau is None and st.peak is None]
    if len(whole) >= 2:
        spread = {}
        dof = len(whole) - 1
        for key in ("K", "tau"):
            vals = np.array([per_step[i][key] for i in whole])
            ses = np.array([max(per_step[i][f"{key}_stderr"], 1e-300) for i in whole])
            chi2 = float(np.sum(((vals - fit.value(key)) / ses) ** 2))
            birge = math.sqrt(chi2 / dof)
            p_value = float(chdtrc(dof, chi2))     # scipy.stats.chi2.sf's own function (chi2 >= 0)
            spread[key] = {"std": float(np.std(vals, ddof=1)), "chi2": chi2, "dof": dof,
                           "birge_ratio": birge, "p_value": p_value,
                           "steps": [steps[i].name for i in whole]}
            if p_value < 0.01 and not (key == "K" and dead_zone):
                inflate[key] = birge
                found.append(MotorFinding("steps_disagree", names, {
                    "parameter": key, "values": [float(v) for v in vals], "birge_ratio": birge, "p_value": p_value}))
    cov = fit.cov.copy()
    for j, key in enumerate(("K", "tau")):
        cov[j, :] *= inflate[key]
        cov[:, j] *= inflate[key]
    fit.cov = cov
    return fit, per_step, spread, vcheck, dead_zone


def _motor_result(steps: list[Step], fit: Fit, fits: dict[str, Fit], bics: dict[str, float], chosen: str,
                  n_eff: float, spread: dict[str, Any] | None, vcheck: dict[str, Any] | None,
                  dead_zone: bool, per_step: list[dict[str, Any]],
                  ceil: dict[str, Any] | None, near: list[int], params: Params, wheel: int,
                  ra_measured: float | None, names: str, found: list[MotorFinding]) -> MotorFit:
    """``K``, ``tau``, the dead time and the values derived from them on the stated basis, what the
    derived values show (a negative drag or resistance), and the verdict: as one :class:`MotorFit`.

    One body because the result's fields are the file's, in its order (written where the numbers are
    made); the words are the checks' findings put by :mod:`pipeline.identify.motor_words`, the first
    warning the verdict's reason.
    """
    # The result: K, tau with HAC stderr (widened by the steps' scatter), the derived values.
    K, tau, dead = fit.value("K"), fit.value("tau"), fit.value("dead_time")
    se_K, se_tau, se_dead = fit.se("K"), fit.se("tau"), fit.se("dead_time")
    pl, mo = params.plant, params.motor
    Jw = pl.J1 if wheel == 1 else pl.J2
    dv = _derived_checked(fit, chosen, steps, ceil, near, params, wheel, ra_measured, names, found)
    no_load, measured, derived = dv["no_load"], dv["measured"], dv["derived"]
    k_kv, k_kv_se, findings = dv["K_Kv"], dv["K_Kv_stderr"], dv["findings"]
    words = describe(findings)
    extra, extra_se = dv["extra"], dv["extra_se"]
    candidates = [{"model": m, "values": {k: f.value(k) for k in f.names if not k.startswith("w0_")},
                   "stderr": {k: (f.se(k) or None) for k in f.names if not k.startswith("w0_")},
                   "rmse_rad_s": math.sqrt(f.rss / f.n), "bic": bics[m]} for m, f in fits.items()]
    out = {
        "wheel": wheel,
        "verdict": "misfit" if any(not f.is_note for f in findings) else "good",
        "verdict_reason": verdict_reason(findings, math.sqrt(fit.rss / fit.n)),
        "warnings": words["warnings"],
        "model": chosen, "model_description": mm.DESCRIBE[chosen],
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
        "rmse_rad_s": float(math.sqrt(fit.rss / fit.n)), "n_samples": fit.n,
        "n_effective": n_eff,
        "stderr_method": ("HAC (AR(1)-prewhitened Newey-West, Bartlett window per step from the residuals' "
                          "autocorrelation, statsmodels S_hac_simple) sandwich on the Jacobian, never below the "
                          "textbook s^2 (J^T J)^-1 one, widened by the Birge ratio "
                          "of the steps' scatter when they disagree (chi-square p < 0.01), plus the optimiser's own "
                          "uncertainty where the stop failed the cost test (stderr_optimiser); derived values by the "
                          "uncertainties package"),
        "stderr_iid": {k: float(math.sqrt(max(fit.cov_iid[i, i], 0))) for i, k in enumerate(fit.names[:3])},
        "stderr_optimiser": {k: float(fit.optimiser[i]) if fit.optimiser is not None else 0.0
                             for i, k in enumerate(fit.names[:3])},
        "hac_lag_samples": fit.lags,
        "notes": words["notes"],
        "candidates": candidates,
        "between_steps": spread,
        "voltage_check": vcheck,
        "solver": {"method": ("scipy.optimize.least_squares (trf, x_scale='jac'; soft_l1 first pass) with a "
                              "complex-step Jacobian, then Gauss-Newton polishing; converged when a Gauss-Newton "
                              "step would lower the cost by under 1e-6 residual variances"),
                   # no evaluation count, cost-test figure or solver message: they are the search's
                   # path, not its answer, and move with the data's last bits where the answer does not
                   "converged": fit.converged,
                   "initial": {"K": float(np.median([s.K for s in steps])),
                               "tau": float(np.median([s.tau for s in steps])),
                               "dead_time": float(np.median([s.dead for s in steps]))}},
        "paper": {"K": mo.K, "tau": mo.tau, "Kt": mo.Kt, "Kv": mo.Kv, "Ra": mo.Ra},
        "steps": per_step,
        "sources": [{"file": str(s.rec.path), "sha256": s.rec.sha256} for s in steps],
    }
    if dead_zone:
        out["V0"], out["V0_stderr"] = fit.value("V0"), fit.se("V0")
    if extra:
        out[extra] = fit.value(extra)
        out[extra + "_stderr"] = extra_se      # None, never 0, when the term sits at its bound
    if measured:
        out["Kt_stderr"] = measured["Kt_stderr"]
        out["Ra_assumption"] = "measured"
        out["Kv_assumption"] = "Kv = Kt in SI units"
    else:
        out["Ra_stderr"] = no_load["Ra_stderr"]
        out["Kt_assumption"] = out["Kv_assumption"] = no_load["assumption"]
    return dataclasses.replace(MotorFit.from_dict(out), findings=tuple(findings))


def _derived_checked(fit: Fit, chosen: str, steps: list[Step], ceil: dict[str, Any] | None, near: list[int],
                     params: Params, wheel: int, ra_measured: float | None, names: str,
                     found: list[MotorFinding]) -> dict[str, Any]:
    """``Kt``, ``Ra``, ``b`` on both bases, and the ``findings``: the sensor's limits first, then ``found``
    (the earlier checks'), then a negative drag or resistance, an undetermined extra term."""
    K, se_K = fit.value("K"), fit.se("K")
    pl, mo = params.plant, params.motor
    Jw = pl.J1 if wheel == 1 else pl.J2
    Kv = kv_from_no_load(mo.no_load_rpm, mo.v_rated)
    K_u, tau_u = _ufloats(fit)
    d = _derived(K_u, tau_u, Jw, Kv, ra_measured, wheel, mo)
    no_load, measured = d["no_load"], d["measured"]
    k_kv, k_kv_se = d["K_Kv"].n, d["K_Kv"].s
    findings = _sensor_limits(steps, ceil, near, K, se_K, names) + found
    if k_kv > 1 + 2 * k_kv_se:
        findings.append(MotorFinding("drag_negative_rated", names, {
            "K_Kv": k_kv, "b": no_load["b"], "no_load_rpm": mo.no_load_rpm, "v_rated_V": mo.v_rated}))
    elif k_kv > 1:
        findings.append(MotorFinding("drag_near_zero", names, {"K_Kv": k_kv}))
    if measured and measured["b"] < -2 * measured["b_stderr"]:
        findings.append(MotorFinding("drag_negative_measured", names, {"b": measured["b"], "Ra_measured": ra_measured}))
    derived = measured or no_load
    if derived["Ra"] <= 0:
        findings.append(MotorFinding("ra_not_positive", names, {"Ra": derived["Ra"], "assumption": derived["assumption"]}))
    extra = mm.EXTRA[chosen]
    extra_se = fit.se(extra) if extra else None
    if extra and undetermined(fit, extra):
        findings.append(MotorFinding("extra_undetermined", names, {
            "term": extra, "value": fit.value(extra), "model": chosen}))
        extra_se = None
    return {"no_load": no_load, "measured": measured, "derived": derived, "K_Kv": k_kv, "K_Kv_stderr": k_kv_se,
            "findings": findings, "extra": extra, "extra_se": extra_se}
