"""``rwp fit friction|motor --validate OTHER.csv``: the fit scored on a recording it did not see.

A held-out recording of the same truth must be fitted to its sensor's floor (the RMS
at the fit's own, MATLAB compare's NRMSE fit near 100%) and said to carry over; one of a
rod with twice the Coulomb friction, or of a motor with 1.5 times the resistance, must
not. The score is the textbook one, checked by hand.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.identify.friction import fit_friction
from pipeline.identify.motor_fit import fit_motor
from pipeline.identify.fit_recordings import from_frame
from pipeline.identify.validate import nrmse_fit_percent, validate_friction, validate_motor
from pipeline.model.params import Friction
from pipeline.sim.synthetic import synth_drop
from tests.identify import cases
from tests.paths import ROOT

PARAMS = str(ROOT / "params.yaml")


def test_the_score_is_matlab_compare_nrmse():
    y = np.array([0.0, 1.0, 2.0, 3.0])
    # |y - yhat| = 1, |y - mean| = sqrt(5): 100 (1 - 1/sqrt(5)) = 55.28%
    assert nrmse_fit_percent(y, y + np.array([0.0, 1.0, 0.0, 0.0])) == pytest.approx(100 * (1 - 1 / math.sqrt(5)))
    assert nrmse_fit_percent(y, y) == 100.0
    assert nrmse_fit_percent(y, np.full(4, y.mean())) == pytest.approx(0.0)


@pytest.fixture(scope="module")
def friction_fit():
    return fit_friction([cases.encoder_drop("own.csv", start_s=6.0)], cases.fit_params())


def test_a_held_out_drop_of_the_same_rod_carries_over(friction_fit):
    held = cases.encoder_drop("other.csv", theta0_deg=70.0, seed=9, start_s=2.0)
    v = validate_friction(friction_fit, [held])[0]
    assert v["verdict"] == "carries over", v["verdict_reason"]
    assert v["fit_percent"] > 99.0
    assert v["rmse_deg"] < 1.5 * friction_fit["rmse_deg"]


def test_a_rod_with_other_friction_does_not(friction_fit):
    truth = cases.truth_params(noise_counts=0.3)
    other = truth.replace(friction=Friction(Cv=cases.TRUTH_CV, Cc=2 * cases.TRUTH_CC))
    frame, meta = synth_drop(other, theta0_deg=70.0, duration_s=25.0, t_release_s=0.5, seed=9, counts_per_rev=4000,
                             start_s=2.0)
    v = validate_friction(friction_fit, [from_frame(frame, meta, "rubbing.csv")])[0]
    assert v["verdict"] == "does not carry over"
    assert v["rmse_deg"] > 3 * friction_fit["rmse_deg"]


def test_a_held_out_step_carries_over_and_one_of_another_motor_does_not():
    recs, _ = cases.steps(2, volts=(6.0,))
    fit = fit_motor(recs, cases.motor_truth_params(), 2)
    same, _ = cases.steps(2, volts=(9.0,), seed=4)
    weak = cases.motor_truth_params()
    weak = weak.replace(motor=dataclasses.replace(weak.motor, Ra=2.0))      # a motor with 1.5 x the resistance
    from pipeline.sim.synthetic import synth_step

    frame, meta = synth_step(weak, wheel=2, volts=9.0, dead_time_s=0.03, noise_rad_s=2.0, seed=5, duration_s=40.0)
    v_same, v_other = validate_motor(fit, [same[0], from_frame(frame, meta, "weak.csv")])
    assert v_same["verdict"] == "carries over", v_same["verdict_reason"]
    assert v_same["rmse_rad_s"] < 1.2 * v_same["noise_rad_s"]      # at the sensor's noise: nothing left over
    assert v_same["fit_percent"] > 95.0
    assert v_other["verdict"] == "does not carry over"


def test_the_cli_writes_the_validation_and_refuses_a_bad_held_out_file_before_writing(tmp_path, capsys):
    own, other = tmp_path / "own.csv", tmp_path / "other.csv"
    for path, seed in ((own, 3), (other, 9)):
        frame = cases.encoder_drop(path.name, seed=seed, start_s=6.0)
        import pandas as pd

        pd.DataFrame({"t_s": frame.t_s, "theta_rad": frame.columns["theta_rad"]}).to_csv(path, index=False)
    out = tmp_path / "friction.json"
    rc = main(["fit", "friction", str(own), "--validate", str(other), "--out", str(out), "--params", PARAMS])
    assert rc == 0
    fit = json.loads(out.read_text())
    assert fit["validation"][0]["file"] == str(other) and fit["validation"][0]["fit_percent"] > 99.0
    out.unlink()
    capsys.readouterr()
    rc = main(["fit", "friction", str(own), "--validate", str(tmp_path / "absent.csv"), "--out", str(out),
               "--params", PARAMS])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and not out.exists() and len(err) == 1 and "absent.csv" in err[0]
