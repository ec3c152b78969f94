"""End to end: a drop captured from the virtual rig, ingested and fitted, gives the rig's true friction.

Runs once the identification stage (``pipeline.identify``) is merged; skipped before.
"""

from __future__ import annotations

import copy

import pytest

from pipeline.rig.capture import Request
from pipeline.rig.ingest import ingest
from pipeline.vrig.bench import spec_of
from tests.conftest import params_data
from tests.virtual_rig import capture_virtual

friction = pytest.importorskip("pipeline.identify.friction")
config = pytest.importorskip("pipeline.identify.config")
recording = pytest.importorskip("pipeline.identify.fit_recordings")

PARAMS = params_data()


def test_fit_friction_recovers_the_virtual_rigs_truth(tmp_path):
    from pipeline.model.params import params_from_dict

    data = copy.deepcopy(PARAMS)
    out, _ = capture_virtual(tmp_path / "drop.csv", Request("drop", 20.0), data)
    processed = ingest(out.path, tmp_path / "processed" / "drop.csv")
    fit = friction.fit_friction([recording.read_drop(processed)], params_from_dict(data),
                                config.load_identify(data).friction)
    truth = spec_of(params_from_dict(data)).truth
    # One drop, a 1.05 deg ADC step and 0.2 counts of noise: the swing's decay pins Cc to a
    # fraction of a percent and Cv (a smaller share of the loss) to a few percent; the
    # period pins the rod's inertia (free wheels: I_arm of the true masses) far better.
    assert fit["Cv"] == pytest.approx(truth.friction.Cv, rel=0.05)
    assert fit["Cc"] == pytest.approx(truth.friction.Cc, rel=0.02)
    assert fit["I"] == pytest.approx(truth.plant.I_arm, rel=0.005)
    assert fit["wheels"] == "free"
