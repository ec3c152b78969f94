"""Do the standard errors mean something? Repeated noisy simulations.

For each configuration, many recordings differing only in their seeded noise
(and, for drops, release angle, release instant and calibration offset) are
fitted; the truth should fall within 2 stderr about 95% of the time. The
bound asserted is binomial: the smallest count of hits that a correct 95%
coverage would undershoot with probability below 0.5%.

Named for its main module, pipeline/identify/friction.py; the motor fit's standard errors
(pipeline/identify/motor_fit.py) are checked the same way here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom

from tests.identify import cases
from pipeline.identify.friction import fit_friction
from pipeline.identify.motor_fit import fit_motor
from pipeline.identify.fit_recordings import from_frame
from pipeline.sim.synthetic import synth_drop, synth_step


def min_hits(n: int, coverage: float = 0.95, risk: float = 0.005) -> int:
    """Smallest ``k`` with P(hits < k) < ``risk`` when each hit has probability ``coverage``."""
    k = 0
    while binom.cdf(k, n, coverage) < risk:
        k += 1
    return k


def _drop_runs(n: int, pot_turns: float, noise_counts: float, quantised: bool, seed: int):
    rng = np.random.default_rng(seed)
    params = cases.truth_params(pot_turns, noise_counts)
    truth = {"Cv": cases.TRUTH_CV, "Cc": cases.TRUTH_CC, "I": cases.truth_inertia("free")}
    z, hit = [], []
    for _ in range(n):
        frame, meta = synth_drop(params, theta0_deg=rng.uniform(60, 120), duration_s=20.0,
                                 t_release_s=rng.uniform(0.2, 0.8), offset_rad=rng.uniform(-0.05, 0.05),
                                 quantised=quantised, noise_counts=noise_counts,
                                 seed=int(rng.integers(2**31)))
        out = fit_friction([from_frame(frame, meta, "mc.csv")], cases.fit_params())
        assert all(out[f"{k}_stderr"] > 0 for k in truth), "a stderr of 0"
        z.append([(out[k] - truth[k]) / out[f"{k}_stderr"] for k in ("Cv", "Cc", "I")])
        hit.append([_covers(out, k, truth[k]) for k in ("Cv", "Cc", "I")])
    return np.array(z), np.array(hit)


def _covers(out: dict, key: str, truth: float) -> bool:
    """Truth inside 2 stderr; for a term on its bound 0, below its one-sided limit (the bound holds it above)."""
    if key in out["at_bounds"]:
        return truth <= out[f"{key}_upper"]
    return abs(out[key] - truth) < 2 * out[f"{key}_stderr"]


def _step_runs(n: int, seed: int):
    """One simulated step trajectory, n independent noise draws on it (2 rad/s, 1 sigma)."""
    params = cases.motor_truth_params()
    frame, meta = synth_step(params, wheel=2, volts=6.0, dead_time_s=0.03, noise_rad_s=0.0)
    truth = meta["truth"]
    rng = np.random.default_rng(seed)
    z = []
    for _ in range(n):
        noisy = frame.copy()
        noisy["omega_rad_s"] = frame["omega_rad_s"] + 2.0 * rng.standard_normal(len(frame))
        out = fit_motor([from_frame(noisy, meta, "mc_step.csv")], params, 2)
        z.append([(out[k] - truth[k]) / out[f"{k}_stderr"] for k in ("K", "tau", "dead_time")])
    return np.array(z)


def test_min_hits_is_a_binomial_bound():
    assert min_hits(12) == 9 and min_hits(100) == 89


@pytest.mark.slow   # a Monte Carlo of motor fits (8.5 s of CPU); the default tier keeps the single-fit checks
def test_motor_stderr_covers_the_truth():
    n = 20      # each fit compares three candidate models; the coverage benchmark runs the long suite
    z = _step_runs(n, seed=1)
    hits = (np.abs(z) < 2).sum(axis=0)
    assert np.all(hits >= min_hits(n)), hits
    # Not inflated either: the spread of z is 1 within 3 sampling sd (1/sqrt(2n)).
    assert np.all(np.abs(z.std(axis=0) - 1) < 3 / math.sqrt(2 * n)), z.std(axis=0)


@pytest.mark.slow   # a Monte Carlo of drop fits (7.3 s of CPU); the full-size coverage runs in the slow tier too
def test_friction_stderr_covers_the_truth_small():
    """12 drops through a 3-turn pot with 0.3 counts of noise (the default run's version)."""
    _, hit = _drop_runs(12, 3.0, 0.3, True, seed=2)
    hits = hit.sum(axis=0)
    assert np.all(hits >= min_hits(12)), hits


@pytest.mark.slow
@pytest.mark.parametrize("pot_turns,noise,quantised", [
    (3.0, 0.3, True), (10.0, 0.3, True), (3.0, 0.0, True), (3.0, 1.0, False)],
    ids=["3turn-noise", "10turn-noise", "3turn-clean", "unquantised-noise"])
def test_friction_stderr_coverage_monte_carlo(pot_turns, noise, quantised):
    """100 drops per sensor configuration: coverage of 2 stderr at least the binomial bound of 95%.

    A friction term on its bound 0 counts as covered when the truth is below its one-sided limit.
    """
    z, hit = _drop_runs(100, pot_turns, noise, quantised, seed=3)
    hits = hit.sum(axis=0)
    print(f"coverage Cv, Cc, I: {hits / 100}; std z {z.std(axis=0)}; mean z {z.mean(axis=0)}")
    assert np.all(hits >= min_hits(100)), hits
