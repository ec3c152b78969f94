"""The identified model and its uncertainty for the tuning (pipeline/tune/identified_model.py)."""

from __future__ import annotations

import pytest

from pipeline.tune.identified_model import identified_model


def test_without_fits_the_prior_of_params_yaml_stands(params):
    model, unc, info = identified_model(params, None, None, {})
    pr, fr = params.tune.prior, params.friction
    assert model.friction == fr and unc.source == "prior"
    assert (unc.Cv, unc.Cc) == pytest.approx((pr.Cv_rel * fr.Cv, pr.Cc_rel * fr.Cc), rel=1e-15)
    assert (unc.inertia_rel, unc.torque_rel) == (pr.inertia_rel, pr.torque_rel)
    assert info == {"friction": "params.yaml (prior)", "motor": "params.yaml (prior)"}


def test_the_fits_values_and_standard_errors_replace_the_prior(params):
    friction = {"Cv": 0.004, "Cv_stderr": 2e-4, "Cc": 0.009, "Cc_stderr": 5e-4, "I": 0.03, "I_stderr": 6e-4}
    motor = {"Kt": 0.02, "Ra": 2.5, "Ra_stderr": 0.05}
    model, unc, info = identified_model(params, friction, motor, {})
    assert (model.friction.Cv, model.friction.Cc, model.motor.Kt, model.motor.Ra) == (0.004, 0.009, 0.02, 2.5)
    assert (unc.Cv, unc.Cc) == (2e-4, 5e-4) and unc.source == "identification"
    assert unc.inertia_rel == pytest.approx(6e-4 / 0.03, rel=1e-15)     # relative: stderr over value
    assert unc.torque_rel == pytest.approx(0.05 / 2.5, rel=1e-15)       # Kt/Ra's relative error is Ra's
    assert info["friction"]["Cv"] == 0.004 and info["motor"]["Ra_stderr"] == 0.05
