"""The estimator's figures of merit, on simulated recordings.

Offline: RMS error of ``theta_dot`` of the causal filter and the RTS smoother
against a first difference, on a closed-loop SMC trial from 5 deg and a drop
test from 90 deg (virtual rig, ADC sensing at the controller rate). In the
loop: IAE and RMS voltage of the paper's PD and SMC with raw finite
differences, the kinematic and the model-aided fixed-gain filters, at the
default calibration and over an ensemble of upright calibrations and initial
angles; and the low-pass finite-difference baseline with its cutoff scanned.

Each distinct run is simulated once per process (:func:`run_metrics`: a variant that changes
nothing is the configured run again), and a loop's fixed-gain estimator is solved once per
configuration (:func:`loop_gains`: an ensemble's calibrations share it), not once per run.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from typing import Any

import numpy as np
from tqdm import tqdm

from pipeline.estimate.samples import Samples, from_simulation
from pipeline.estimate.series import estimate, first_difference, rms
from pipeline.model.params import Params
from pipeline.sim.runner import drop, estimator_gains, simulate

LAWS = ("pd", "smc")
ENSEMBLE_UPRIGHT_COUNTS = (512.0, 512.25, 512.5)   # code centre, quarter, edge
ENSEMBLE_THETA0_DEG = (4.0, 5.0, 6.0)
FD_CUTOFFS_HZ = (5.0, 10.0, 20.0, 30.0, 40.0, 60.0, 80.0, 120.0, 200.0)


def adc_params(params: Params) -> Params:
    """``params`` with the rig's ADC sensing (recordings and in-loop runs)."""
    return params.replace(sim=dataclasses.replace(params.sim, sensing="adc"))


def with_estimator(params: Params, estimator: str, **control: Any) -> Params:
    return params.replace(control=dataclasses.replace(params.control, estimator=estimator, **control))


def standard_runs(params: Params):
    """The two simulations behind the test recordings: ``trial`` (SMC from 5 deg, raw-FD controller)
    and ``drop`` (90 deg), on the rig's ADC."""
    p = adc_params(params)
    return {"trial": simulate(with_estimator(p, "fd"), "smc", theta0_deg=5.0), "drop": drop(p, 90.0)}


def standard_recordings(params: Params, *, lost_fraction: float = 0.0,
                        seed: int = 4, runs: dict | None = None) -> dict[str, Samples]:
    """The two test recordings: ``trial`` (SMC from 5 deg, raw-FD controller) and ``drop`` (90 deg).

    ``lost_fraction`` drops that share of samples at random (frames lost on the link). ``runs``:
    :func:`standard_runs` of ``params`` already simulated (the lossless and lossy recordings are
    the same two runs).
    """
    p = adc_params(params)
    runs = standard_runs(params) if runs is None else runs
    rng = np.random.default_rng(seed)
    out = {}
    for name, res in runs.items():
        n = res.t[::round(1 / (p.control.rate_hz * p.sim.dt))].size
        mask = rng.random(n) < lost_fraction if lost_fraction > 0 else None
        if mask is not None:
            mask[0] = mask[-1] = False
        out[name] = from_simulation(res, p, drop_mask=mask)
    return out


def offline_errors(rec: Samples, params: Params) -> dict[str, float]:
    """RMS ``theta_dot`` error [rad/s] of FD, filters and smoothers on ``rec``, and the ratios."""
    truth = rec.truth_theta_dot
    out = {"fd": rms(first_difference(rec) - truth)}
    for kind in ("kinematic", "model"):
        for smooth in (False, True):
            est = estimate(rec, params, kind=kind, smooth=smooth)
            key = f"{kind}_{'smoother' if smooth else 'filter'}"
            out[key] = rms(est.theta_dot - truth)
            out[f"{key}_ratio"] = out[key] / out["fd"]
    return out


def loop_params(params: Params, estimator: str, *, estimate: dict | None = None, **control: Any) -> Params:
    """``params`` on the rig's ADC with ``estimator`` in the loop, ``estimate`` over fields of
    ``params.estimate`` and ``control`` over fields of ``params.control``."""
    p = with_estimator(adc_params(params), estimator, **control)
    if estimate:
        p = p.replace(estimate=dataclasses.replace(p.estimate, **estimate))
    return p


# the upright code every gains key carries: the estimator's gains read the ADC's step, never where
# upright falls in its code (tests/sim/test_estimator_merit.py holds them equal)
_KEY_UPRIGHT_COUNTS = 512.0


@functools.lru_cache(maxsize=256)
def _gains_of(key: Params):
    return estimator_gains(key)


def loop_gains(p: Params):
    """:func:`pipeline.sim.runner.estimator_gains` of ``p``, solved once per configuration: runs that
    differ only in the upright calibration (an ensemble's) share one Riccati solve."""
    return _gains_of(p.replace(sensor=dataclasses.replace(p.sensor, upright_counts=_KEY_UPRIGHT_COUNTS)))


@functools.lru_cache(maxsize=4096)
def run_metrics(p: Params, law: str, theta0_deg: float) -> dict[str, float]:
    """IAE [deg s], ITAE, RMS voltage [V], saturation share, final error [deg] and whether it fell, of
    one in-loop run of ``law`` from ``theta0_deg`` on ``p`` (:func:`loop_params`); each distinct run
    simulated once (the runs are deterministic: the sensor noise is seeded)."""
    m = simulate(p, law, theta0_deg=theta0_deg, kalman=loop_gains(p)).metrics
    return {"iae": m.iae, "itae": m.itae, "rms_v": 0.5 * (m.rms_v_alpha + m.rms_v_beta),
            "sat_frac": m.sat_frac, "final_error_deg": m.final_error_deg, "fell": m.fell}


def loop_metrics(params: Params, law: str, estimator: str, *, theta0_deg: float = 5.0,
                 estimate: dict | None = None, **control: Any) -> dict[str, float]:
    """IAE [deg s], ITAE, RMS voltage [V] and saturation share of one in-loop run.

    ``estimate`` overrides fields of ``params.estimate``; ``control`` of ``params.control``.
    """
    return dict(run_metrics(loop_params(params, estimator, estimate=estimate, **control), law, theta0_deg))


def ensemble(params: Params, law: str, estimator: str, *, estimate: dict | None = None,
             **control: Any) -> dict[str, Any]:
    """Mean IAE and RMS voltage over the upright calibrations x initial angles."""
    rows = []
    for c0, th0 in itertools.product(ENSEMBLE_UPRIGHT_COUNTS, ENSEMBLE_THETA0_DEG):
        p = params.replace(sensor=dataclasses.replace(params.sensor, upright_counts=c0))
        rows.append(loop_metrics(p, law, estimator, theta0_deg=th0, estimate=estimate, **control))
    return {"iae": float(np.mean([r["iae"] for r in rows])),
            "rms_v": float(np.mean([r["rms_v"] for r in rows])), "runs": rows}


def _wins(base: dict[str, Any], other: dict[str, Any]) -> int:
    """Runs of an ensemble where ``other`` beats ``base`` on both IAE and RMS voltage."""
    return sum(o["iae"] < b["iae"] and o["rms_v"] < b["rms_v"] for b, o in zip(base["runs"], other["runs"]))


# the loop form's choices, each changed alone (which of them matter)
VARIANTS = {
    "as_configured": {},
    "edge_var_ratio_0.03": {"edge_var_ratio": 0.03},
    "edge_var_ratio_0.3": {"edge_var_ratio": 0.3},
    "edge_var_ratio_1": {"edge_var_ratio": 1.0},
    "no_deadzone": {"deadzone": False},
    "law_sees_adc_angle": {"law_uses_estimate": False},
    "no_friction_in_prediction": {"friction_in_prediction": False},
}


def evaluate(params: Params, *, thdd: str = "estimate", progress: bool = True) -> dict[str, Any]:
    """All the figures of merit (takes about a minute); ``progress``: bars on stderr when it is a terminal."""
    off = None if progress else True       # tqdm: None = only on a terminal
    p = params.replace(control=dataclasses.replace(params.control, thdd=thdd))
    out: dict[str, Any] = {"source": "virtual rig (simulation)", "model": p.sim.model,
                           "rate_hz": p.control.rate_hz, "pot_turns": p.sensor.pot_turns,
                           "thdd": thdd, "estimate": p.to_dict()["estimate"]}
    runs = standard_runs(p)
    recs = standard_recordings(p, runs=runs)
    lost = standard_recordings(p, lost_fraction=0.05, runs=runs)
    out["offline"] = {name: offline_errors(rec, p) for name, rec in recs.items()}
    out["offline_5pct_lost"] = {name: offline_errors(rec, p) for name, rec in lost.items()}
    steps = [(law, est) for law in LAWS for est in ("fd", "kalman", "kalman_model")]
    out["loop"] = {law: {} for law in LAWS}
    out["loop_ensemble"] = {law: {} for law in LAWS}
    fd_ens = {}
    for law, est in tqdm(steps, desc="in-loop runs", leave=False, disable=off):
        out["loop"][law][est] = loop_metrics(p, law, est)
        ens = ensemble(p, law, est)
        fd_ens.setdefault(law, ens)
        out["loop_ensemble"][law][est] = {"iae": ens["iae"], "rms_v": ens["rms_v"],
                                          "wins_over_raw_fd": _wins(fd_ens[law], ens)}
    out["loop_variants"] = {law: {} for law in LAWS}
    for law, (name, v) in tqdm(list(itertools.product(LAWS, VARIANTS.items())), desc="variants", leave=False, disable=off):
        ens = ensemble(p, law, "kalman_model", estimate=v)
        out["loop_variants"][law][name] = {
            "default_point": loop_metrics(p, law, "kalman_model", estimate=v),
            "ensemble_iae": ens["iae"], "ensemble_rms_v": ens["rms_v"],
            "wins_over_raw_fd": _wins(fd_ens[law], ens)}
    out["fd_lowpass_scan"] = {}
    for src in ("estimate", "model"):
        q = p.replace(control=dataclasses.replace(p.control, thdd=src))
        scan = {}
        for law in LAWS:
            scan[law] = {}
            for fc in tqdm(FD_CUTOFFS_HZ, desc=f"low-pass FD, thdd {src}, {law}", leave=False, disable=off):
                ens = ensemble(q, law, "fd", fd_cutoff_hz=fc)
                scan[law][f"{fc:g}"] = {"default_point": loop_metrics(q, law, "fd", fd_cutoff_hz=fc),
                                        "ensemble_iae": ens["iae"], "ensemble_rms_v": ens["rms_v"]}
        out["fd_lowpass_scan"][f"thdd_{src}"] = scan
    return out
