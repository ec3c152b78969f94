"""End to end: a step captured from the virtual rig's pulse tachometer, ingested and fitted,
gives the rig's true K and tau within their (HAC) standard errors.

Read as an instantaneous speed, the tachometer (16 pulses per revolution, the
mean speed over each pulse interval, held) biased tau by -0.35%, 35 textbook
standard errors; the fit now reads it as the sensor it is.
"""

from __future__ import annotations

import copy

import pytest

from pipeline.identify.config import load_identify
from pipeline.identify.motor_fit import fit_motor
from pipeline.identify.fit_recordings import read_step
from pipeline.model.motor import first_order_constants
from pipeline.model.params import params_from_dict
from pipeline.rig.capture import Request
from pipeline.rig.ingest import ingest
from pipeline.vrig.bench import spec_of

from tests.conftest import params_data
from tests.virtual_rig import capture_virtual
PARAMS = params_data()


@pytest.mark.slow
def test_fit_motor_recovers_the_virtual_rigs_tachometer_step(tmp_path):
    data = copy.deepcopy(PARAMS)
    out, _ = capture_virtual(tmp_path / "step.csv", Request("step", 30.0, motor=2, volts=6.0, pre_s=1.0), data)
    processed = ingest(out.path, tmp_path / "processed" / "step.csv")
    fit = fit_motor([read_step(processed)], params_from_dict(data), 2, settings=load_identify(data).motor)
    truth = spec_of(params_from_dict(data)).truth
    K, tau = first_order_constants(truth.plant.J2, truth.motor.Kt, truth.motor.Kv, truth.motor.Ra, truth.motor.b)
    assert "pulse tachometer" in fit["steps"][0]["sensor"]
    assert fit["verdict"] == "good", fit["warnings"]
    # Honest: the truth within 3 HAC stderr, and those wider than the textbook ones (the residuals
    # are correlated over hundreds of samples); and accurate to the 0.1% the old bias was three times.
    for key, value in (("K", K), ("tau", tau)):
        assert abs(fit[key] - value) < 3 * fit[f"{key}_stderr"], (key, fit[key], value, fit[f"{key}_stderr"])
        assert fit[f"{key}_stderr"] > fit["stderr_iid"][key]
        assert fit[key] == pytest.approx(value, rel=0.001)
