"""The fits' values as parameters (pipeline/model/fit_overrides.py): what --friction and --motor set."""

from __future__ import annotations

import math

import pytest

from pipeline.errors import UserError
from pipeline.model.fit_overrides import identified_overrides, num, read_fit


def test_friction_and_motor_fits_become_their_dotted_keys(params):
    out = identified_overrides(params, {"Cv": 0.004, "Cc": 0.009, "Cq": 1e-4, "I": 0.03, "wheels": "free"},
                               {"Kt": 0.02, "Ra": 2.4, "Kv": 0.021, "b": -1e-6})
    assert out == {"friction.Cv": 0.004, "friction.Cc": 0.009, "friction.Cq": 1e-4, "plant.I_arm_fit": 0.03,
                   "motor.Kt": 0.02, "motor.Ra": 2.4, "motor.Kv": 0.021,
                   "motor.b": 0.0}      # a negative viscous loss is no physical motor's: clipped at 0


def test_an_inertia_fitted_with_the_wheels_locked_leaves_the_rod_alone(params):
    pl = params.plant
    out = identified_overrides(params, {"Cv": 0.004, "Cc": 0.009, "I": 0.03, "wheels": "locked"}, None)
    # locked wheels turn with the rod: their spin inertias are in the fitted I, not in the rod's
    assert out["plant.I_arm_fit"] == pytest.approx(0.03 - pl.J1 - pl.J2, rel=1e-15)
    assert identified_overrides(params, None, None) == {}


@pytest.mark.parametrize("value", [None, "0.1", True, math.nan, math.inf])
def test_a_field_that_is_not_a_finite_number_is_named(value):
    with pytest.raises(UserError, match="friction JSON: field 'Cv' missing or not a number"):
        num({"Cv": value} if value is not None else {}, "Cv", "friction JSON")


def test_a_fit_file_is_read_or_refused_in_one_line(tmp_path):
    assert read_fit(None) is None
    (tmp_path / "f.json").write_text('{"Cv": 0.004}')
    assert read_fit(tmp_path / "f.json") == {"Cv": 0.004}
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(UserError, match="bad.json"):
        read_fit(tmp_path / "bad.json")
