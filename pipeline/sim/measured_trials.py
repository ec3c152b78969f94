"""Trials simulated as the rig runs and measures them: the like-for-like partner of ``rwp trial``.

A trial on the rig starts with the operator's hold (an angle with a scatter),
runs the law on the ADC's angle through the chosen estimator, and is scored on
what the rig *measured*: the ADC's angle and the applied PWM volts, sampled
once per control period (``pipeline.rig.trial_metrics``). This module repeats that on
the model: ``n`` runs from the hold angle plus its scatter, each with its own
seeded ADC noise, scored by the trials' own :func:`~pipeline.sim.metrics.series_metrics`
on the control-period samples of the measured angle (and, beside it, of the
true angle, which the rig cannot see). The summary has the trials' layout, so
the two can be compared mean for mean and spread for spread.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from pipeline.model.params import Params
from pipeline.sim.metrics import series_metrics, summarise
from pipeline.sim.runner import provenance, simulate


def trial_ensemble(params: Params, law: str, *, n: int, hold_deg: float, jitter_deg: float,
                   noise_counts: float, duration_s: float, seed: int = 1,
                   band_deg: float | None = None, progress=None) -> dict[str, Any]:
    """``n`` simulated trials of ``law``; per run and summarised metrics of the measured angle.

    Parameters
    ----------
    params : Params
        Model, controller, estimator and sensor (``sim.sensing`` is set to ``adc``).
    hold_deg, jitter_deg : float
        The operator's hold angle and its 1-sigma scatter [deg].
    noise_counts : float
        ADC noise before quantisation [counts, 1 sigma] (identified: ``rwp fit friction``).
    duration_s : float
        Trial length [s] (``rig.trial.duration_s``).
    progress : callable(), optional
        Called after each run.
    """
    if n < 2:
        raise ValueError("an ensemble needs at least two runs for a spread")
    params = params.replace(
        sim=dataclasses.replace(params.sim, sensing="adc", duration=duration_s),
        sensor=dataclasses.replace(params.sensor, noise_counts=noise_counts))
    band = params.sim.settle_band_deg if band_deg is None else band_deg
    rng = np.random.default_rng(seed)
    theta0 = hold_deg + jitter_deg * rng.standard_normal(n)
    seeds = rng.integers(1, 2**31, n)
    step = round(1.0 / (params.control.rate_hz * params.sim.dt))   # plant steps per control period
    rad_per_count = params.sensor.rad_per_count
    runs, true = [], []
    for th0, s in zip(theta0, seeds):
        r = simulate(params, law, theta0_deg=float(th0), seed=int(s))
        k = np.arange(0, r.t.size, step)
        m = series_metrics(r.t[k], r.theta_meas[k], r.v_alpha[k], r.v_beta[k], band_deg=band,
                           rad_per_count=rad_per_count, duration=duration_s,
                           recovery_s=params.sim.recovery_s)
        m.update({"theta0_deg": float(th0), "seed": int(s), "fell": bool(r.metrics.fell),
                  "complete": not r.metrics.fell, "end_reason": "FELL" if r.metrics.fell else "END"})
        runs.append(m)
        true.append(series_metrics(r.t[k], r.theta[k], r.v_alpha[k], r.v_beta[k], band_deg=band,
                                   duration=duration_s, recovery_s=params.sim.recovery_s))
        if progress is not None:
            progress()
    cfg = provenance(params, law, theta0_deg=hold_deg)
    return {
        "controller": law,
        "source": {**{k: v for k, v in cfg.items() if k != "params"},
                   "source": "simulation scored as a trial (model, not the rig)"},
        "params": cfg["params"],
        "repeats": runs,
        "summary": summarise(runs),
        "summary_true_angle": summarise(true),
        "fell": int(sum(m["fell"] for m in runs)),
        "ensemble": {"n": n, "seed": seed, "hold_deg": hold_deg, "jitter_deg": jitter_deg,
                     "noise_counts": noise_counts, "duration_s": duration_s,
                     "scored_on": "measured angle (ADC) and applied volts, one sample per control period, "
                                  "as rwp trial scores a trial",
                     "samples_per_s": params.control.rate_hz},
        "theta0_deg_range": [float(theta0.min()), float(theta0.max())],
        "note": f"{n} runs, hold {hold_deg:g} +- {jitter_deg:g} deg (1 sigma), "
                f"ADC noise {noise_counts:.3g} counts, {duration_s:g} s",
        "quantum_deg": math.degrees(rad_per_count),
    }
