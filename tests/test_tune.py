"""Robust tuning: seeded draws, a cost that punishes falls and chatter, and a search that
cannot return something worse than where it started."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.control.controller import control_vector
from pipeline.sim import core
from pipeline.tune.robust import Uncertainty, Weights, cost_breakdown, evaluate, make_draws
from pipeline.tune.roa import physical_bound_deg, region_of_attraction
from pipeline.tune.search import candidate_row, tune
from tests.conftest import with_overrides

UNC = Uncertainty(Cv=3e-4, Cc=1e-3, inertia_rel=0.02, torque_rel=0.05)


@pytest.fixture(scope="module")
def adc_params():
    return with_overrides("sim.sensing=adc", "sim.duration=3")


def test_draws_are_seeded_and_cover_both_signs(adc_params):
    a, b = make_draws(adc_params, UNC, 16, 7), make_draws(adc_params, UNC, 16, 7)
    np.testing.assert_array_equal(a.P, b.P)
    np.testing.assert_array_equal(a.S, b.S)
    assert (a.theta0_deg > 0).any() and (a.theta0_deg < 0).any()
    assert np.all((np.abs(a.theta0_deg) >= 2) & (np.abs(a.theta0_deg) <= 10))
    assert np.all(np.abs(a.grid_offset) <= 0.5)
    assert not np.array_equal(a.P, make_draws(adc_params, UNC, 16, 8).P)


def test_cost_charges_falls_and_chatter():
    w = Weights()
    M = np.zeros((2, 4, core.NM))
    M[..., core.ITAE] = 1.0
    M[1, 0, core.FELL] = 1.0        # candidate 1: one draw of four falls
    M[1, 1, core.SAT_FRAC] = 0.5    # and one chatters at the limit
    parts = cost_breakdown(M, w)
    assert parts["fell_fraction"][1] == 0.25 and parts["fell_fraction"][0] == 0.0
    assert parts["itae_worst"][1] == w.fall_itae
    assert parts["cost"][1] > parts["cost"][0] + w.fall * 0.25


def test_search_never_ends_worse_than_the_configured_gains():
    """The configured values are a member of the initial population and DE keeps its best."""
    prm = with_overrides("sim.sensing=adc", "sim.duration=3", "control.fd_cutoff_hz=20")
    draws = make_draws(prm, UNC, 8, 3)
    res = tune(prm, "smc", draws, mode="paper", budget=2, popsize=3, seed=0)
    # floating point: the member is 10**log10(v), equal to v within a few ulps
    assert res.breakdown["cost"] <= res.baseline["cost"] * (1 + 1e-9)


def test_batch_evaluation_matches_single_runs(adc_params):
    draws = make_draws(adc_params, UNC, 4, 5)
    row = candidate_row(adc_params, "pd", {})
    M = evaluate(row[None, :], draws)[0]
    for i in range(4):
        m, _ = core.run(draws.P[i], row, draws.S[i], np.empty((1, core.NR)), False)
        np.testing.assert_array_equal(M[i], m)


def test_region_of_attraction_is_below_the_physical_bound(params):
    bound = physical_bound_deg(params)
    assert bound == pytest.approx(42.1, abs=0.2)   # docs/model.md section 4: about 42 deg
    roa = region_of_attraction(params, control_vector(params, "smc"), step_deg=1.0, max_deg=50)
    assert 30.0 <= roa["roa_deg"] <= bound
