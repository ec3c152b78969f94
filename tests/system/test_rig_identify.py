"""End to end: a drop captured from the virtual rig, ingested and fitted, gives the rig's true friction."""

from __future__ import annotations

import copy

import pytest

from pipeline.rig.capture import Request
from tests.conftest import params_data
from tests.virtual_rig import capture_virtual, fit_captured_drop

PARAMS = params_data()


def test_fit_friction_recovers_the_virtual_rigs_truth(tmp_path):
    data = copy.deepcopy(PARAMS)
    out, _ = capture_virtual(tmp_path / "drop.csv", Request("drop", 20.0), data)
    fit, truth = fit_captured_drop(out.path, data, tmp_path)
    # One drop, a 1.05 deg ADC step and 0.2 counts of noise: the swing's decay pins Cc to a
    # fraction of a percent and Cv (a smaller share of the loss) to a few percent; the
    # period pins the rod's inertia (free wheels: I_arm of the true masses) far better.
    assert fit["Cv"] == pytest.approx(truth.friction.Cv, rel=0.05)
    assert fit["Cc"] == pytest.approx(truth.friction.Cc, rel=0.02)
    assert fit["I"] == pytest.approx(truth.plant.I_arm, rel=0.005)
    assert fit["wheels"] == "free"
