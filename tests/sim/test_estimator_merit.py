"""The estimator's figures of merit offline: RMS rate error against a first difference.

Simulated recordings, 3-turn pot on the 10-bit ADC at 500 Hz: a closed-loop SMC
trial from 5 deg (raw-FD controller, as today's firmware) and a drop test from
90 deg. The causal filter must reach 1/5 of the first difference's RMS error
of ``theta_dot``, the smoother 1/10; also with 5% of the samples lost.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.sim.estimator_merit import offline_errors, standard_recordings
from pipeline.model.params import load_params

PARAMS = load_params("params.yaml")


@pytest.fixture(scope="module")
def recordings():
    return standard_recordings(PARAMS)


@pytest.fixture(scope="module")
def lossy_recordings():
    return standard_recordings(PARAMS, lost_fraction=0.05, seed=4)


def test_recordings_are_the_issues():
    assert PARAMS.sensor.pot_turns == 3 and PARAMS.control.rate_hz == 500
    recs = standard_recordings(PARAMS)
    # a quantised angle: every sample lies on the ADC grid
    q = PARAMS.sensor.rad_per_count
    for rec in recs.values():
        codes = rec.theta_meas / q
        np.testing.assert_allclose(codes, np.round(codes), atol=1e-9)
        assert rec.ts == pytest.approx(1 / 500)


@pytest.mark.parametrize("name", ["trial", "drop"])
@pytest.mark.parametrize("kind", ["kinematic", "model"])
def test_rate_error_ratios(recordings, name, kind):
    e = offline_errors(recordings[name], PARAMS)
    assert e[f"{kind}_filter_ratio"] <= 1 / 5, e
    assert e[f"{kind}_smoother_ratio"] <= 1 / 10, e


@pytest.mark.parametrize("name", ["trial", "drop"])
def test_ratios_hold_with_lost_frames(lossy_recordings, name):
    rec = lossy_recordings[name]
    assert 0.03 < rec.n_missing / rec.t.size < 0.07
    e = offline_errors(rec, PARAMS)
    assert e["kinematic_filter_ratio"] <= 1 / 5, e
    assert e["kinematic_smoother_ratio"] <= 1 / 10, e


def test_model_aided_filter_beats_kinematic_on_the_trial(recordings):
    """The commanded torque is known: the causal model-aided filter has the smaller error."""
    e = offline_errors(recordings["trial"], PARAMS)
    assert e["model_filter"] < e["kinematic_filter"]


def test_the_gains_an_ensemble_shares_do_not_read_the_upright_code():
    """loop_gains solves once for every calibration of an ensemble: the fixed-gain estimator must
    come out the same, bit for bit, wherever upright falls in its code (and differ when the ADC's
    step does, so the key is not blind)."""
    from pipeline.estimate.loop import fixed_gains
    from pipeline.sim.estimator_merit import ENSEMBLE_UPRIGHT_COUNTS, loop_gains, loop_params

    p = loop_params(PARAMS, "kalman_model")
    calibrated = [p.replace(sensor=dataclasses.replace(p.sensor, upright_counts=c))
                  for c in ENSEMBLE_UPRIGHT_COUNTS]
    assert all(fixed_gains(q) == fixed_gains(p) for q in calibrated)
    assert all(loop_gains(q) == fixed_gains(q) for q in calibrated)
    finer = p.replace(sensor=dataclasses.replace(p.sensor, pot_turns=p.sensor.pot_turns / 2))
    assert loop_gains(finer) == fixed_gains(finer) != fixed_gains(p)


def test_a_run_asked_for_twice_is_the_same_run():
    """run_metrics hands out each run's figures as a copy: a caller that edits them cannot change
    what the next caller of the same run reads."""
    from pipeline.sim.estimator_merit import loop_metrics

    first = loop_metrics(PARAMS, "pd", "kalman_model")
    first["iae"] = -1.0
    again = loop_metrics(PARAMS, "pd", "kalman_model", estimate={})
    assert again["iae"] > 0 and again == loop_metrics(PARAMS, "pd", "kalman_model")
