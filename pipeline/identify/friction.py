"""Friction and rod inertia from free swings (docs/model.md section 3, paper eq. 8-9, Fig. 2).

Several recordings are fitted jointly (:mod:`pipeline.identify.drop_fit`): the shared
ratios ``G/I``, ``Cv/I``, ``Cc/I`` (and ``Cq/I`` for the ``vcq`` model) of the free
response, and for each recording its start (a release instant from rest, or the angle
and rate of a swing already under way) and the sensor's angle offset, with an exact
(complex-step) Jacobian, to the model's optimum: a stop the cost test does not accept
is restarted from perturbed starts. With ``G`` from the masses (``params.plant``), or a
plain pendulum's ``G/I`` and ``I`` given (``identify.friction.pendulum_*``), the ratios
give the rod's effective inertia ``I``, ``Cv``, ``Cc`` and ``Cq``; ``I`` is compared with
``I_arm`` (wheels free) and ``I_eq`` (wheels locked), or with the pendulum's own ``I``,
to say which hypothesis the data support.

Two friction models are candidates: ``vc`` (viscous + Coulomb, the paper's) and
``vcq`` (plus quadratic drag). ``auto`` fits both on the same samples and compares
them under the same noise model (:func:`pipeline.identify.drop_stats.compare`), and
keeps ``vcq`` only if its BIC is lower and ``Cq`` is above ``sqrt(ln n_eff)`` (at least
2) standard errors (see :func:`_choose`), or if ``vc`` leaves a structured residual
that ``vcq`` removes; the evidence is in the output (``comparison``).

Verdicts (:mod:`pipeline.identify.drop_verdict`, worded by :mod:`pipeline.identify.drop_words`):
``good``; ``misfit`` (exit 0, with the cause it can name and the remedy in one line); ``unusable``
(:class:`~pipeline.errors.UserError`, exit 2, no output): fewer than two full swings,
no motion, not converged, ``G/I`` at its bound (an artificial box edge), a stderr of 0.
A friction term on its natural bound 0 ("no such friction") is not a failure: it is
listed in ``at_bounds`` with a one-sided upper limit ``<name>_upper`` instead of a
symmetric interval.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np
from threadpoolctl import threadpool_limits

from pipeline.errors import UserError
from pipeline.identify import drop_stats as ds
from pipeline.identify.drop_fit import MODELS, N_PER_DROP, SHARED, Candidate, fit_candidate, floor_rad
from pipeline.identify.drop_prep import DropWindow, prepare_drop
from pipeline.identify.drop_faults import find_faults
from pipeline.identify.drop_verdict import judge
from pipeline.identify.drop_words import fit_words, verdict_words
from pipeline.identify.fit_recordings import Recording
from pipeline.identify.fit_results import FrictionFit
from pipeline.model.params import IdentifyFriction, Params

FrictionSettings = IdentifyFriction   # how the drop fit runs: the schema's identify.friction


def _sd(var: float, unit: Callable[[float], float] = float) -> float | None:
    """A nuisance parameter's standard error (in ``unit``), or None where rounding left its variance below 0."""
    return unit(math.sqrt(var)) if var >= 0 else None


def _find_release(w: DropWindow, settings: FrictionSettings, names: str) -> DropWindow:
    """Where a log that opens moving really starts: its first sample, or a turning point.

    Candidates: the first sample (the log opens mid-swing, the rod free), the
    first turning point (a hand carried the rod there), and the next two (the
    hand let go later). Each is fitted (vcq) and judged on the samples they all
    share, after the latest start: the earliest start whose fit there is within
    half again of the best one's RMS, and whose own lead (the samples before the
    next candidate's start) fits as well, is the release. A hand on the rod makes
    the fit from before its release contort and miss the later swings, or leaves
    the carry itself misfitted.
    """
    if w.start != "first turning point":
        return w
    cands = []
    for kw in ({"from_first_sample": True}, {}, {"skip_half_swings": 1}, {"skip_half_swings": 2}):
        try:
            cands.append(prepare_drop(w.rec, settle_margin_s=settings.settle_margin_s, **kw))
        except UserError:
            break
    if len(cands) < 2:
        return w
    t_common = max(c.t_s[0] for c in cands)
    rms, rms_lead = [], []
    for k, c in enumerate(cands):
        try:
            f = fit_candidate([c], "vcq", settings, {}, names)
        except UserError:
            rms.append(math.inf)
            rms_lead.append(math.inf)
            continue
        keep = c.t_s >= t_common
        rms.append(math.sqrt(float(np.mean(f.res[keep] ** 2))))
        # Its own lead: the samples before the next candidate's start.
        lead = c.t_s < (cands[k + 1].t_s[0] if k + 1 < len(cands) else c.t_s[0])
        rms_lead.append(math.sqrt(float(np.mean(f.res[lead] ** 2))) if lead.any() else 0.0)
    best = min(rms)
    for c, r, r_lead in zip(cands, rms, rms_lead):
        # As good on the shared swings, and its own lead as well fitted as they are.
        if r <= 1.5 * best and r_lead <= 1.5 * max(r, floor_rad([c])):
            return c
    return w


def plant_hypotheses(params: Params, settings: FrictionSettings) -> dict[str, Any]:
    """``G`` [N m] and the inertia hypotheses [kg m^2] the fitted ``G/I`` is judged against.

    The 2-RWP: ``G = (m1 - m2) g l / 2`` from ``params.plant``, ``free`` (``I_arm``) and
    ``locked`` (``I_eq``). A plain pendulum given directly (``pendulum_G_over_I``,
    ``pendulum_I``): ``G = (G/I) I`` and its one ``I`` (``plain``).
    """
    if settings.pendulum_I > 0:
        I = settings.pendulum_I
        return {"G": settings.pendulum_G_over_I * I, "hypotheses": {"plain": I},
                "G_from": (f"a plain pendulum given directly (identify.friction.pendulum_G_over_I = "
                           f"{settings.pendulum_G_over_I:g} 1/s^2, pendulum_I = {I:g} kg m^2): G = (G/I) I, "
                           "taken as exact")}
    pl = _masses_only(params).plant
    return {"G": pl.G, "hypotheses": {"free": pl.I_arm, "locked": pl.I_eq},
            "G_from": "params.plant masses: (m1 - m2) g l / 2, taken as exact"}


def _between(drops: list[DropWindow], model: str, settings: FrictionSettings, G: float,
             names: str, x: np.ndarray) -> dict[str, Any] | None:
    """Each recording fitted alone (from the joint answer): the spread of the values between them."""
    if len(drops) < 2:
        return None
    per = []
    ns = len(SHARED[model])
    for i, w in enumerate(drops):
        x_i = np.concatenate([x[:ns], x[ns + N_PER_DROP * i: ns + N_PER_DROP * (i + 1)]])
        f = fit_candidate([w], model, settings, {}, names, x_start=x_i)
        per.append(ds.values(f, ds.covariance(f, settings.hac_lag_s), G)[0])
    keys = ("I", "Cv", "Cc") + (("Cq",) if model == "vcq" else ())
    return {k: {"values": [float(v[k]) for v in per], "std": float(np.std([v[k] for v in per], ddof=1))}
            for k in keys}


def _assess(f: Candidate, settings: FrictionSettings, G: float) -> dict[str, Any]:
    """One candidate's covariance, optimiser uncertainty, values, stderrs and residual pattern."""
    cov = ds.covariance(f, settings.hac_lag_s)
    opt = ds.optimiser_spread(f, cov["hac"])
    vals, se, grads = ds.values(f, cov, G, extra_var=opt**2)
    _, se_stat, _ = ds.values(f, cov, G)
    return {"fit": f, "cov": cov, "opt": opt, "vals": vals, "se": se, "se_stat": se_stat, "grads": grads,
            "structure": ds.swing_structure(f.prob, f.x, f.res), "rmse": f.rmse}


def _solve_candidates(drops: list[DropWindow], model: str, settings: FrictionSettings, G: float, names: str,
                      plant: dict[str, Any]) -> dict[str, Any]:
    """Both candidates fitted on ``drops``, assessed, compared, one chosen, and the log's faults tested."""
    fits: dict[str, Candidate] = {}
    prior: dict[str, np.ndarray] = {}
    # Both candidates, whichever is told: the verdict on one needs the other's figures.
    for m in MODELS:
        try:
            fits[m] = fit_candidate(drops, m, settings, prior, names)
        except UserError:
            if m == model or (model == "auto" and m == "vc"):
                raise
            continue
        prior[m] = fits[m].x
    assessed = {m: _assess(f, settings, G) for m, f in fits.items()}
    comparison = ds.compare(fits, settings.hac_lag_s)
    if model == "auto" and "vcq" in fits:
        chosen, why = _choose(assessed, comparison)
    elif model == "auto":
        chosen, why = "vc", "the vcq fit failed; vc kept"
    else:
        chosen, why = model, f"--model {model} (told)"
    comparison["chosen"] = chosen
    comparison["why"] = why
    for m, a in assessed.items():
        comparison["candidates"][m]["pattern_p"] = a["structure"]["p_value"]
        comparison["candidates"][m]["pattern_structured"] = a["structure"]["structured"]
    ch = assessed[chosen]
    fit = ch["fit"]
    hyp = wheel_hypothesis(ch["vals"]["I"], ch["se"]["I"], plant["hypotheses"])
    findings = find_faults(fit, drops, settings.hac_lag_s, floor_rad(drops), _expected_g_over_i(plant, hyp, G),
                           ch["cov"]["hac"], math.sqrt(ch["cov"]["hac"][0, 0] + ch["opt"][0] ** 2))
    return {"fits": fits, "assessed": assessed, "comparison": comparison, "chosen": chosen, "why": why,
            "findings": findings}


def _expected_g_over_i(plant: dict[str, Any], hyp: dict[str, Any], G: float) -> float | None:
    """The ``G/I`` the plant says the periods should give: a plain pendulum's, or the nearer wheel
    hypothesis's when the inertia matches neither (otherwise the hypotheses themselves are the test)."""
    hyps = plant["hypotheses"]
    if "plain" in hyps:
        plain: float = G / hyps["plain"]
        return plain
    if hyp["verdict"] == "neither":
        nearer: float = G / hyps[hyp["supported"]]
        return nearer
    return None


def fit_friction(recordings: list[Recording], params: Params,
                 settings: FrictionSettings = FrictionSettings(), model: str | None = None) -> FrictionFit:
    """See :func:`_fit_friction`; BLAS runs on one thread (the fit's linear algebra is on tall, narrow
    matrices: on a shared 2-core machine a threaded BLAS makes each product ten times slower)."""
    with threadpool_limits(limits=1, user_api="blas"):
        return _fit_friction(recordings, params, settings, model)


def _fit_friction(recordings: list[Recording], params: Params,
                  settings: FrictionSettings = FrictionSettings(), model: str | None = None) -> FrictionFit:
    """Fit the friction and the rod's inertia to free-swing recordings, jointly.

    Parameters
    ----------
    recordings : free swings (``t_s`` [s], ``theta_rad`` [rad, 0 = upright, pi = hanging])
    params : Params
        ``plant`` supplies ``G`` (assumed exact) and the two inertia hypotheses (unless
        ``settings`` gives a plain pendulum); ``friction`` only the paper's values for comparison.
    model : ``auto`` (default ``settings.model``), ``vc`` or ``vcq``

    Returns
    -------
    FrictionFit
        (:mod:`pipeline.identify.fit_results`, written as the file's mapping): ``model``, ``Cv``, ``Cc``, ``Cq`` [N m s^2/rad^2], ``I``
        with their ``*_stderr``; ``verdict``, ``verdict_reason``, ``faults`` (each cause
        found, with its evidence and remedy); ``candidates`` (every model fitted: values,
        stderr, rmse_deg, bic); ``comparison`` (both on the same samples and noise model)
        and ``choice`` (why); ``at_bounds`` (friction terms at 0) with ``<name>_upper``
        (one-sided 2-stderr limit) for each; ``swings_used``; the ratios; ``wheels``;
        ``correlation``; ``rmse_deg``; ``solver`` (convergence test, starts tried);
        ``drops`` (per recording); ``sources``.

    Raises
    ------
    UserError
        Unusable: no recordings, no motion, fewer than two full swings, not
        converged, ``G/I`` at its bound.
    """
    model = model or settings.model
    if model not in ("auto", *MODELS):
        raise UserError(f"fit friction: --model {model!r}: must be auto, vc or vcq")
    if not recordings:
        raise UserError("fit friction: no drop recordings given")
    params = _masses_only(params)
    plant = plant_hypotheses(params, settings)
    G = plant["G"]
    names = ", ".join(str(r.path) for r in recordings)
    drops = [_find_release(prepare_drop(r, settle_margin_s=settings.settle_margin_s), settings, str(r.path))
             for r in recordings]
    core = _solve_candidates(drops, model, settings, G, names, plant)
    pushed = {f.drop for f in core["findings"] if f.kind == "hand_push"}
    if pushed:
        # A push at release: the free swing starts at the first turning point after it.
        drops = [prepare_drop(w.rec, settle_margin_s=settings.settle_margin_s, skip_half_swings=1)
                 if i in pushed else w for i, w in enumerate(drops)]
        first = core["findings"]
        core = _solve_candidates(drops, model, settings, G, names, plant)
        core["findings"] = [dataclasses.replace(f, biases_fit=False) for f in first if f.kind == "hand_push"] + \
            [f for f in core["findings"] if f.kind != "hand_push"]
    return _friction_result(core, drops, recordings, params, settings, plant, names)


def _friction_result(core: dict[str, Any], drops: list[DropWindow], recordings: list[Recording], params: Params,
                     settings: FrictionSettings, plant: dict[str, Any], names: str) -> FrictionFit:
    """The chosen candidate's numbers (values, stderrs widened by the recordings' spread, correlations,
    bounds, per recording), then its words (:func:`pipeline.identify.drop_words.fit_words`), as one :class:`FrictionFit`."""
    assessed, comparison = core["assessed"], core["comparison"]
    chosen_name = core["chosen"]
    ch = assessed[chosen_name]
    fit = ch["fit"]
    floor = floor_rad(drops)
    x, cov = fit.x, ch["cov"]
    vals, se, grads = ch["vals"], dict(ch["se"]), ch["grads"]
    se_hac = dict(ch["se_stat"])
    G = plant["G"]
    between = _between(drops, chosen_name, settings, G, names, x)
    if between:
        for k, b in between.items():
            se[k] = max(se[k], b["std"] / math.sqrt(len(drops)))
    a, c, d = x[:3]
    e = x[3] if chosen_name == "vcq" else 0.0
    hyp = wheel_hypothesis(vals["I"], se["I"], plant["hypotheses"])
    verdict = judge(fit, assessed, comparison, floor, core["findings"])
    judged = verdict_words(verdict)
    cov_hac = cov["hac"]
    keys = ("Cv", "Cc", "I") + (("Cq",) if chosen_name == "vcq" else ())
    corr = _correlations(keys, se_hac, grads, cov_hac)
    bounded, upper = _at_natural_bound(keys, fit.sol.active, vals, se, names, chosen_name)
    for k in keys:
        if not se[k] > 0.0:
            raise UserError(f"{names}: the friction fit ({chosen_name}) gives {k} a standard error of 0: "
                            "the recordings do not constrain it (a Jacobian blind to it); no value can be trusted")
    opt = ch["opt"]
    n_shared = len(SHARED[chosen_name])
    words = fit_words(judged, vals, se, corr, hyp, chosen_name, bounded, settings.hac_lag_s, between is not None)
    return FrictionFit(
        model=chosen_name, verdict=judged["verdict"], verdict_reason=judged["reason"], faults=judged["faults"],
        choice=core["why"], candidates=_candidate_rows(assessed, comparison), comparison=comparison,
        Cv=float(vals["Cv"]), Cv_stderr=se["Cv"], Cc=float(vals["Cc"]), Cc_stderr=se["Cc"],
        Cq=float(vals["Cq"]), Cq_stderr=se["Cq"] if chosen_name == "vcq" else None,
        I=float(vals["I"]), I_stderr=se["I"],
        G_over_I=float(a), G_over_I_stderr=float(math.sqrt(cov_hac[0, 0] + opt[0] ** 2)),
        Cv_over_I=float(c), Cc_over_I=float(d), Cq_over_I=float(e),
        swings_used=float(sum(w.swings for w in drops)),
        wheels=hyp["supported"], wheels_verdict=hyp["verdict"], wheel_hypotheses=hyp,
        rmse_deg=math.degrees(fit.rmse), sensor_floor_deg=math.degrees(floor),
        n_samples=int(fit.res.size), n_drops=len(drops), n_eff=cov["n_eff"],
        **_adc_noise(fit.rmse, drops),
        stderr_method=words["stderr_method"],
        stderr_hac={k: se_hac[k] for k in keys},
        stderr_iid={k: float(math.sqrt(max(grads[k] @ cov["iid"] @ grads[k], 0.0))) for k in keys},
        stderr_optimiser={k: float(math.sqrt(max(grads[k] @ np.diag(opt**2) @ grads[k], 0.0))) for k in keys},
        between_recordings=between,
        assumptions={"G": G, "G_from": plant["G_from"], "model": words["model"], "dt": settings.dt},
        correlation=corr, at_bounds=bounded, upper=upper, notes=words["notes"],
        solver={"method": words["solver"],
                # no evaluation counts, cost-test figures or solver messages: they are the search's
                # path, not its answer, and move with the data's last bits where the answer does not
                "converged": bool(fit.sol.converged),
                "start": fit.start,
                "starts_tried": [{"start": t["start"], "rmse_deg": t["rmse_deg"], "converged": t["converged"]}
                                 for t in fit.tried],
                "initial": dict(zip(SHARED[chosen_name], map(float, fit.x0[:n_shared])))},
        paper={"Cv": params.friction.Cv, "Cc": params.friction.Cc},
        drops=_per_drop(drops, fit, cov, n_shared),
        sources=[{"file": str(r.path), "sha256": r.sha256} for r in recordings], judgement=verdict)


def _correlations(keys: tuple[str, ...], se: dict[str, float], grads: dict[str, np.ndarray],
                  cov: np.ndarray) -> dict[str, float]:
    """The correlation of each pair of fitted values (delta method on the HAC covariance)."""
    corr = {}
    for i1, p1 in enumerate(keys):
        for p2 in keys[i1 + 1:]:
            s12 = se[p1] * se[p2]
            corr[f"{p1}_{p2}"] = float(grads[p1] @ cov @ grads[p2] / s12) if s12 > 0 else 0.0
    return corr


def _per_drop(drops: list[DropWindow], fit: Candidate, cov: dict[str, Any], n_shared: int) -> list[dict[str, Any]]:
    """Each recording's window, start, release, offset and residual in the joint fit."""
    per_drop = []
    row = 0
    cov_hac = cov["hac"]
    for i, w in enumerate(drops):
        m = w.t_s.size
        r_i = fit.res[row:row + m]
        row += m
        t0, th0, om0, off = fit.prob.unpack(fit.x, i)
        k = n_shared + N_PER_DROP * i
        per_drop.append({
            **w.rec.source(),
            "samples_used": m, "window_s": [float(w.t_s[0]), float(w.t_s[-1])],
            "start": w.start, "settled": w.settled, "swings": w.swings,
            "t_release_s": float(t0),
            "t_release_stderr_s": _sd(cov_hac[k, k]) if w.from_rest else None,   # None: fixed at the window's start, not fitted
            "theta0_deg": math.degrees(th0), "omega0_deg_s": math.degrees(om0),
            "offset_deg": math.degrees(off),
            "offset_stderr_deg": _sd(cov_hac[k + 2, k + 2], math.degrees),
            "rmse_deg": math.degrees(math.sqrt(float(r_i @ r_i) / m)),
            "quantum_deg": math.degrees(w.quantum_rad), "noise_deg": math.degrees(w.noise_rad),
            "hac_lag_samples": cov["lags"][i],
            "initial_guess": {"G_over_I": w.g_over_i, "Cv_over_I": w.cv_over_i, "Cc_over_I": w.cc_over_i,
                              "Cq_over_I": w.cq_over_i},
        })
    return per_drop


def _candidate_rows(assessed: dict[str, dict[str, Any]], comparison: dict[str, Any]) -> list[dict[str, Any]]:
    """Every model fitted: values, stderrs, RMS, BIC, residual pattern, convergence."""
    rows = []
    for m_name, am in assessed.items():
        v, s = am["vals"], am["se"]
        rows.append({
            "model": m_name,
            "values": {k: v[k] for k in ("Cv", "Cc", "I")} | ({"Cq": v["Cq"]} if m_name == "vcq" else {}),
            "stderr": {k: s[k] for k in ("Cv", "Cc", "I")} | ({"Cq": s["Cq"]} if m_name == "vcq" else {}),
            "rmse_deg": math.degrees(am["rmse"]), "bic": comparison["candidates"][m_name]["bic"],
            "n_eff": comparison["n_eff"], "structure": am["structure"],
            "converged": bool(am["fit"].sol.converged),
        })
    return rows


def _at_natural_bound(keys: tuple[str, ...], active: np.ndarray, vals: dict[str, float],
                      se: dict[str, float], names: str, model: str) -> tuple[list[str], dict[str, float]]:
    """Friction terms on their bound 0, and a one-sided upper limit for each.

    ``Cv = 0``, ``Cc = 0`` or ``Cq = 0`` is a physical answer ("no such
    friction"), not a solver stuck on a box edge: the term is listed in
    ``at_bounds`` and given ``<name>_upper``, the one-sided 97.7% limit (2
    stderr above the bound, the stderr from the unconstrained problem's
    Jacobian there; conservative when the unconstrained optimum lies below 0).
    A bounded term whose stderr is 0 (a Jacobian blind to it) cannot be judged
    at all: unusable. ``I`` has no natural bound (``G/I`` at its bound is
    refused in the fit). On the bound: the solver's active mask says so, or the
    value is within a thousandth of its stderr of 0 (the trust-region
    reflective solver stays strictly inside and may not flag it).
    """
    bounded, upper = [], {}
    for k, name in enumerate(("Cv", "Cc", "Cq"), start=1):
        if name not in keys or not (active[k] != 0 or vals[name] <= 1e-3 * se[name]):
            continue
        if not se[name] > 0.0:
            raise UserError(f"{names}: {name} sits on its bound 0 with no measurable effect on the fit ({model}): "
                            "the recordings cannot bound it")
        bounded.append(name)
        upper[name] = float(vals[name] + 2.0 * se[name])
    return bounded, upper


def _adc_noise(rmse_rad: float, drops: list[DropWindow]) -> dict[str, Any]:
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


def _choose(assessed: dict[str, dict[str, Any]], comparison: dict[str, Any]) -> tuple[str, str]:
    """Which candidate ``auto`` keeps and why (one line), from the like-for-like comparison.

    Besides a lower BIC (both on the same samples and noise model), ``Cq`` must stand
    out of its robust stderr by Schwarz's penalty for one parameter, ``z^2 > ln(n_eff)``
    (BIC on the Wald statistic, at least 2): the RSS-based BIC takes the residual for
    Gaussian noise, and a deterministic quantisation residual makes its gap large where
    the robust z is 2-3. Kept at ``z > 2``, a noiseless pot log of a rod without drag
    chose vcq one time in nine, and Cv, Cc came out selection-biased by 2.4 stderr
    (tests/identify/test_friction_uncertainty.py, 3turn-clean).
    """
    vc, vcq = assessed["vc"], assessed["vcq"]
    z = vcq["vals"]["Cq"] / vcq["se"]["Cq"] if vcq["se"]["Cq"] > 0 else 0.0
    n_eff = comparison["n_eff"]
    z_min = max(2.0, math.sqrt(math.log(max(n_eff, 1.0))))
    dbic = comparison["delta_bic_vcq_minus_vc"]
    rms = (f"RMS {comparison['candidates']['vc']['rmse_deg']:.4g} (vc) vs "
           f"{comparison['candidates']['vcq']['rmse_deg']:.4g} deg (vcq) on the same {comparison['samples']} "
           f"samples, {n_eff:.0f} effective")
    if vc["structure"]["structured"] and not vcq["structure"]["structured"]:
        return "vcq", (f"vc leaves a structured swing pattern (p = {vc['structure']['p_value']:.1g}) that vcq "
                       f"removes; {rms}; BIC {dbic:+.1f}, Cq = {z:.1f} stderr")
    if vc["structure"]["structured"] and vcq["structure"]["structured"] and dbic < 0 and z > z_min:
        return "vcq", f"both leave a swing pattern; vcq has the lower BIC ({dbic:+.1f}), Cq {z:.1f} stderr; {rms}"
    if dbic < 0 and z > z_min:
        return "vcq", (f"vcq has the lower BIC ({dbic:+.1f}) and Cq is {z:.1f} stderr above 0 (> {z_min:.1f}); "
                       f"{rms}")
    if dbic < 0:
        return "vc", (f"Cq is only {z:.1f} stderr above 0, below sqrt(ln n_eff) = {z_min:.1f} "
                      f"(BIC {dbic:+.1f}): no drag shows; vc kept; {rms}")
    return "vc", f"vc has the lower BIC (vcq {dbic:+.1f}); Cq = {z:.1f} stderr; {rms}"


def wheel_hypothesis(I: float, I_stderr: float, hypotheses: dict[str, float] | Params) -> dict[str, Any]:
    """Which hypothesis (docs/model.md section 3) the fitted inertia ``I`` supports.

    The 2-RWP's two: ``free`` (wheels keep their orientation, ``I = I_arm``) and
    ``locked`` (they turn with the rod, ``I = I_eq``). ``supported`` is the nearer one;
    its ``verdict`` is ``supported`` if the other lies beyond 2 stderr, ``undetermined``
    if not, and ``neither`` if ``I`` is farther from both than they are from each other
    (the masses in ``params.plant`` are then suspect). A plain pendulum has one,
    ``plain``: ``supported`` within 2 stderr (and 1%), else ``neither``.
    """
    if isinstance(hypotheses, Params):
        pl = _masses_only(hypotheses).plant
        hypotheses = {"free": pl.I_arm, "locked": pl.I_eq}
    if "plain" in hypotheses:
        I0 = hypotheses["plain"]
        close = abs(I - I0) <= max(2 * I_stderr, 0.01 * I0)
        return {"supported": "none (plain pendulum)", "verdict": "supported" if close else "neither",
                "I_plain": I0, "rel_dev_plain": (I - I0) / I0,
                "z_plain": (I - I0) / I_stderr if I_stderr > 0 else math.inf}
    cand = {"free": hypotheses["free"], "locked": hypotheses["locked"]}
    dist = {k: abs(I - v) for k, v in cand.items()}
    best = min(dist, key=dist.get)  # type: ignore[arg-type]  # dist.get of its own keys: never None
    other = "locked" if best == "free" else "free"
    gap = abs(cand["locked"] - cand["free"])
    if dist[best] > gap:
        verdict = "neither"
    elif dist[other] <= 2 * I_stderr:
        verdict = "undetermined"   # the other hypothesis lies within 2 stderr too
    else:
        verdict = "supported"
    return {
        "supported": best, "verdict": verdict,
        "I_free": cand["free"], "I_locked": cand["locked"],
        "rel_dev_free": (I - cand["free"]) / cand["free"], "rel_dev_locked": (I - cand["locked"]) / cand["locked"],
        "z_free": (I - cand["free"]) / I_stderr if I_stderr > 0 else math.inf,
        "z_locked": (I - cand["locked"]) / I_stderr if I_stderr > 0 else math.inf,
    }
