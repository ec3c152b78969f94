"""The friction fit reaches its model's optimum: against an independent optimiser, and from any start.

The reference is plain :func:`scipy.optimize.least_squares` (its own 3-point finite
differences, tolerances at 1e-15) minimising rwp's own residual from several starts:
rwp's solution, that solution with the friction 10% either way, the data's decrement
guesses and the truth. The model is the same; only the optimiser differs. On
recordings that exercise the stick-slip zone (a decay that ends at rest, a tail that
starts at small amplitude, a hand-held start) rwp's stop must be at least as low as
every reference's (to a millionth of the residual variance: the reference's own
rounding), agree with every reference that found the same basin to a hundredth of a
standard error, and pass its own test on the cost. The answer must not depend on the
start beyond the 11th significant digit (the outputs are written at 8).
"""

from __future__ import annotations


import numpy as np
import pytest
from scipy.optimize import least_squares

from pipeline.identify.drop_fit import fit_candidate, initial_vector
from pipeline.identify.drop_prep import prepare_drop
from pipeline.identify.friction import _find_release
from pipeline.model.params import IdentifyFriction
from tests.identify import cases

SETTINGS = IdentifyFriction()


def _window(rec):
    return _find_release(prepare_drop(rec, settle_margin_s=SETTINGS.settle_margin_s), SETTINGS, str(rec.path))


def _references(fit, truth_ratios, only=None):
    prob, x = fit.prob, fit.x
    n = prob.n_shared
    lo, hi = fit.lower, fit.upper
    starts = {"rwp's solution": x}
    for f in (0.9, 1.1):
        y = x.copy()
        y[1:n] *= f
        starts[f"friction x {f}"] = y
    starts["decrement guesses"] = initial_vector(prob.drops, fit.model)
    y = x.copy()
    y[:n] = truth_ratios[:n]
    starts["truth"] = y
    out = {}
    for label, x0 in starts.items():
        if only and label not in only:
            continue
        s = least_squares(prob.residuals, np.clip(x0, lo + 1e-12, hi), bounds=(lo, hi), jac="3-point",
                          x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=400)
        out[label] = s
    return out


def _check_against_references(rec, truth_ratios, only=None):
    fit = fit_candidate([_window(rec)], "vc", SETTINGS, {}, str(rec.path))
    assert fit.sol.converged, fit.sol.message
    variance = fit.sol.cost / (fit.res.size - fit.x.size)
    se = np.sqrt(np.diag(np.linalg.pinv(fit.sol.jac.T @ fit.sol.jac)) * variance)
    for label, s in _references(fit, truth_ratios, only).items():
        ref_cost = 2 * s.cost
        assert fit.sol.cost <= ref_cost + 1e-6 * variance, (label, fit.sol.cost, ref_cost)
        if ref_cost - fit.sol.cost <= variance:           # the same basin: the same point
            assert np.all(np.abs(s.x - fit.x) <= 0.01 * se), (label, (s.x - fit.x) / se)
    return fit


def _truth_ratios(wheels="free"):
    I = cases.truth_inertia(wheels)
    return np.array([cases.TRUTH_PLANT.G / I, cases.TRUTH_CV / I, cases.TRUTH_CC / I, 0.0])


def test_a_tail_from_small_amplitude_reaches_the_reference_optimum():
    """The last swings of an encoder decay, from 6 s on (the log opens mid-swing below 20 deg), to rest;
    the default tier runs two of the references (the slow tier all five, on three more recordings)."""
    fit = _check_against_references(cases.encoder_drop("tail.csv", start_s=6.0), _truth_ratios(),
                                    only=("friction x 1.1", "truth"))
    assert fit.prob.drops[0].settled


@pytest.mark.slow
def test_a_tail_from_small_amplitude_reaches_every_reference_optimum():
    _check_against_references(cases.encoder_drop("tail.csv", start_s=6.0), _truth_ratios())


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["decay to rest", "hand-held start", "potentiometer decay"])
def test_stick_slip_recordings_reach_the_reference_optimum(kind):
    if kind == "decay to rest":
        rec = cases.encoder_drop("decay.csv")
    elif kind == "hand-held start":
        rec = cases.encoder_drop("hand.csv", hand_s=0.6)
    else:
        rec = cases.drops("free", quantised=True, noise_counts=0.3, seed=2, angles=(95.0,))[0]
    _check_against_references(rec, _truth_ratios())


def test_the_answer_does_not_depend_on_the_start_to_eleven_digits():
    w = _window(cases.encoder_drop("tail.csv", start_s=6.0))
    base = fit_candidate([w], "vc", SETTINGS, {}, "tail")
    for f in (0.8, 1.25):
        x0 = base.x.copy()
        x0[1:3] *= f
        other = fit_candidate([w], "vc", SETTINGS, {}, "tail", x_start=x0)
        assert np.all(np.abs(other.x[:3] - base.x[:3]) <= 1e-11 * np.abs(base.x[:3])), f
