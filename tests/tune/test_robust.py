"""Robust tuning: stratified seeded draws, a cost that punishes falls and chatter with a smooth
tail, its Monte Carlo standard error, and an answer that does not depend on the search's seed."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from pipeline.control.controller import control_vector
from pipeline.sim import core
from pipeline.tune import settle as st
from pipeline.tune.robust import (TAIL, Uncertainty, Weights, cost_breakdown, evaluate, influence, make_draws,
                                  standard_error)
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


def test_draws_are_stratified_in_what_the_cost_varies_with(adc_params):
    """A scrambled Sobol' sequence of 2^m points puts exactly one point in each of 2^m equal
    intervals of every coordinate: 16 draws, 8 starts per side, one |theta0| and one grid
    offset per sixteenth of their ranges, in each replicate."""
    d = make_draws(adc_params, UNC, 32, 3, replicates=2)
    for r in (0, 1):
        keep = d.replicate == r
        assert (d.theta0_deg[keep] > 0).sum() == 8
        size = (np.abs(d.theta0_deg[keep]) - 2.0) / 8.0                  # |theta0| in 2-10 deg, as 0-1
        np.testing.assert_array_equal(np.sort(np.floor(size * 16)), np.arange(16))
        np.testing.assert_array_equal(np.sort(np.floor((d.grid_offset[keep] + 0.5) * 16)), np.arange(16))
    with pytest.raises(ValueError, match="replicates"):
        make_draws(adc_params, UNC, 30, 3, replicates=4)


def test_cost_charges_falls_and_chatter():
    w = Weights()
    M = np.zeros((2, 4, core.NM))
    M[..., core.ITAE] = 1.0
    M[1, 0, core.FELL] = 1.0        # candidate 1: one draw of four falls
    M[1, 1, core.SAT_FRAC] = 0.5    # and one chatters at the limit
    parts = cost_breakdown(M, w)
    assert parts["fell_fraction"][1] == 0.25 and parts["fell_fraction"][0] == 0.0
    assert parts["itae_worst"][1] == w.fall_itae
    # four draws: the tail (10 %) is the worst draw, the fallen one
    assert parts["itae_tail"][1] == w.fall_itae
    assert parts["cost"][1] > parts["cost"][0] + w.fall * 0.25


def test_tail_is_the_mean_of_the_worst_tenth_with_a_fraction_pro_rata():
    M = np.zeros((1, 25, core.NM))
    M[0, :, core.ITAE] = np.arange(1.0, 26.0)          # worst 10 % of 25 draws: 2.5 draws
    parts = cost_breakdown(M, Weights())
    assert TAIL == 0.10
    assert parts["itae_tail"][0] == pytest.approx((25 + 24 + 0.5 * 23) / 2.5)
    assert parts["itae_worst"][0] == 25.0


def test_every_term_is_the_mean_of_its_influence_and_the_standing_means_skip_falls():
    rng = np.random.default_rng(0)
    M = np.abs(rng.normal(size=(3, 40, core.NM)))
    M[..., core.FELL] = rng.random((3, 40)) < 0.2
    M[..., core.UPRIGHT_FRAC] = rng.random((3, 40))
    phi, parts = influence(M, Weights()), cost_breakdown(M, Weights())
    for k in phi:
        np.testing.assert_allclose(phi[k].mean(axis=1), parts[k], rtol=1e-12)
    stood = M[..., core.FELL] == 0
    for i in range(3):
        assert parts["rms_v_after_recovery"][i] == pytest.approx(M[i, stood[i], core.RMS_V_REC].mean())


def test_standard_error_from_replicates_and_from_independent_draws():
    phi = np.array([[1.0, 3.0, 2.0, 6.0]])
    # two replicates, means 2 and 4: sd sqrt(2), over sqrt(2)
    assert standard_error(phi, np.array([0, 0, 1, 1]))[0] == pytest.approx(1.0)
    assert standard_error(phi, np.zeros(4, dtype=int))[0] == pytest.approx(np.std(phi, ddof=1) / 2)


def test_batch_evaluation_matches_single_runs(adc_params):
    draws = make_draws(adc_params, UNC, 4, 5)
    row = candidate_row(adc_params, "pd", {})
    M = evaluate(row[None, :], draws)[0]
    for i in range(4):
        m, _ = core.run(draws.P[i], row, draws.S[i], np.empty((1, core.NR)), False)
        np.testing.assert_array_equal(M[i], m)


# ---- settling on a known landscape: a wall on the gentle side of value 0, flat beyond it; a
# clear minimum in value 1. In grid nodes: J = 10 + ((20 - k0)/10)^2 for k0 < 20, + ((k1 - 50)/5)^2.
SE = 0.25


def _valley(nodes):
    out = []
    for k0, k1 in nodes:
        wall = ((20 - k0) / 10) ** 2 if k0 < 20 else 0.0
        out.append((10.0 + wall + ((k1 - 50) / 5) ** 2, SE))
    return out


LO, HI = np.array([0, 0]), np.array([100, 100])
GENTLE = (-1, 1)                   # value 0: a gain (smaller is gentler); value 1: a boundary layer


@pytest.mark.parametrize("start", [(90, 10), (30, 90), (60, 60), (21, 47)])
def test_settle_picks_the_gentlest_equally_good_node_from_any_start_in_the_basin(start):
    s = st.settle(_valley, [start], LO, HI, GENTLE)
    # the least cost, 10, is the flat floor; one standard error above it the wall reaches node 15
    # ((20 - 15) / 10)^2 = 0.25; value 1 stays at its minimum: one node gentler costs 0.04 more
    assert s.cost(s.best) == 10.0 and s.threshold == 10.0 + SE
    assert s.pick == (15, 50)
    assert s.ranges[0] == (15, 100)          # flat to the bound on the aggressive side
    lo1, hi1 = s.ranges[1]                   # the set is |k1 - 50| <= 2.5
    assert 48 <= lo1 <= 50 <= hi1 <= 52


def test_settle_answer_is_a_function_of_the_cost_not_of_the_start_order():
    a = st.settle(_valley, [(90, 10), (30, 90)], LO, HI, GENTLE)
    b = st.settle(_valley, [(30, 90), (90, 10)], LO, HI, GENTLE)
    assert a.pick == b.pick and a.ranges == b.ranges


def test_grid_nodes_are_within_five_percent_of_each_other():
    """The grid the answers snap to: adjacent nodes differ by 4.7 %, inside the 5 % a value repeats to."""
    assert 10 ** st.GRID_DECADES - 1 < 0.05
    assert st.to_node(np.array([math.log10(7.9), math.log10(8.1)])) == (45, 45)


def test_tuned_values_do_not_depend_on_the_search_seed():
    """A reduced problem (2 s runs, 16 validation draws, two generations): two search seeds, the
    same answer (to the grid node, within 5 %) and the same validation cost (within 1 %)."""
    prm = with_overrides("sim.sensing=adc", "sim.duration=2", "control.estimator=kalman_model")
    val = make_draws(prm, UNC, 16, 11, replicates=2)
    runs = [tune(prm, "pd", make_draws(prm, UNC, 8, seed), val, mode="paper", budget=2, popsize=3, seed=seed,
                 validation_seed=11, shortlist=3) for seed in (1, 2)]
    a, b = runs
    assert a.search["check"]["seed"] != b.search["check"]["seed"]
    for k in a.values:
        assert b.values[k] == pytest.approx(a.values[k], rel=0.05)
        lo, hi = a.equally_good[k]
        assert lo <= a.values[k] <= hi
    assert b.breakdown["cost"] == pytest.approx(a.breakdown["cost"], rel=0.01)
    assert a.breakdown["cost"] <= a.best_cost + a.standard_error + 1e-9    # the pick is in the set
    assert a.simulations["settle"] > 0 and set(a.cpu_s) >= {"global", "settle", "check", "baselines"}


REDUCED = ("--set", "sim.duration=2", "--set", "tune.draws=4", "--set", "tune.budget=1", "--set", "tune.popsize=3",
           "--set", "tune.validation.draws=8", "--set", "tune.validation.replicates=2",
           "--set", "tune.validation.shortlist=2")


def test_retuned_file_does_not_read_the_paper_gains(tmp_path):
    """Mode tuned never reads the law's configured gains (dvc.yaml's retune stages do not list them):
    two very different configured PD gains, the same values and costs, to the bit."""
    from tests.paths import ROOT
    from tests.inprocess import rwp

    got = []
    for kp in ("15", "40"):
        path = tmp_path / f"{kp}.yaml"
        r = rwp("tune", "--controller", "pd", "--mode", "tuned", "--params", ROOT / "params.yaml", "--out", path,
                *REDUCED, "--set", f"control.pd.kp={kp}", "--set", f"control.pd.kd={kp}")
        assert r.returncode == 0, r.stderr
        got.append(yaml.safe_load(path.read_text()))
    a, b = got
    assert a["values"] == b["values"] and a["cost"] == b["cost"] and a["equally_good"] == b["equally_good"]
    assert set(a["cost"]) == {"tuned"}       # the paper's gains are costed in the paper-mode file
    assert {"standard_error", "best_cost", "rule", "equally_good"} <= set(a)


def test_validation_draws_that_do_not_split_into_replicates_are_one_line_and_exit_2(tmp_path):
    from tests.paths import ROOT
    from tests.inprocess import rwp

    out = tmp_path / "t.yaml"
    r = rwp("tune", "--controller", "pd", "--params", ROOT / "params.yaml", "--out", out,
            "--set", "tune.validation.draws=30", "--set", "tune.validation.replicates=4")
    assert r.returncode == 2 and not out.exists()
    assert len(r.stderr.strip().splitlines()) == 1 and "tune.validation.draws = 30" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow
@pytest.mark.parametrize("law,mode", [("smc", "tuned"), ("pid", "paper")])
def test_full_size_tune_does_not_depend_on_its_seed(tmp_path, law, mode):
    """The stage as dvc.yaml runs it, on the committed identification, seeds 1 and 2: every tuned value
    within 5 % and the validation cost within 1 % (about 60 s of CPU per run)."""
    from tests.paths import ROOT
    from tests.inprocess import rwp

    proc = ROOT / "data/processed"
    out = {}
    for seed in (1, 2):
        path = tmp_path / f"{seed}.yaml"
        r = rwp("tune", "--controller", law, "--mode", mode, "--friction", proc / "friction.json",
                "--motor", proc / "motor.json", "--overrides", proc / "estimator.json", "--out", path,
                "--params", ROOT / "params.yaml", "--set", f"tune.seed={seed}")
        assert r.returncode == 0, r.stderr
        out[seed] = yaml.safe_load(path.read_text())
    a, b = out[1], out[2]
    for k, v in a["values"].items():
        assert b["values"][k] == pytest.approx(v, rel=0.05), k
        assert a["equally_good"][k][0] <= v <= a["equally_good"][k][1]
    assert b["cost"]["tuned"]["cost"] == pytest.approx(a["cost"]["tuned"]["cost"], rel=0.01)
    assert a["draws"]["validation"]["seed"] == b["draws"]["validation"]["seed"]


def test_region_of_attraction_is_below_the_physical_bound(params):
    bound = physical_bound_deg(params)
    assert bound == pytest.approx(42.1, abs=0.2)   # docs/model.md section 4: about 42 deg
    roa = region_of_attraction(params, control_vector(params, "smc"), step_deg=1.0, max_deg=50)
    assert 30.0 <= roa["roa_deg"] <= bound
