"""Typed results: each written, read back equal, and the committed outputs read without error.

The on-disk formats are the report's, the notebooks', the CI number check's and ``dvc.lock``'s:
a typed result's writer must give back the mapping its reader takes, key for key.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from pipeline.errors import UserError
from pipeline.estimate import gains as gains_io
from pipeline.estimate.gains import EstimatorGains
from pipeline.estimate.loop import fixed_gains
from pipeline.model.params import load_params

ROOT = Path(__file__).resolve().parents[1]
PROCESSED = ROOT / "data" / "processed"
PARAMS = load_params(ROOT / "params.yaml")


def _committed(name: str) -> Path:
    path = PROCESSED / name
    if not path.exists():
        pytest.skip(f"{path} not generated (dvc repro)")
    return path


@pytest.mark.parametrize("kind", ["kinematic", "model"])
@pytest.mark.parametrize("loop_only", [False, True])
def test_estimator_gains_round_trip_through_their_file(tmp_path, kind, loop_only):
    g = fixed_gains(PARAMS, kind, loop_only=loop_only)
    path = tmp_path / "gains.json"
    gains_io.write(path, g, estimator="kalman", params_file="params.yaml")
    doc = json.loads(path.read_text())
    assert list(doc)[0] == "estimator" and doc["params_file"] == "params.yaml"
    back = gains_io.read(path)
    # written at 8 significant digits (pipeline.io.rounded): equal to the gains rounded the same way
    assert back == EstimatorGains.from_dict(json.loads(json.dumps(doc)))
    assert back.to_dict() == {k: v for k, v in doc.items() if k not in ("estimator", "params_file")}
    assert back.K == pytest.approx(g.K, rel=1e-7)
    assert (back.K_linear is None) == loop_only


def test_committed_estimator_gains_read_as_the_file_holds_them():
    path = _committed("estimator_gains.json")
    doc = json.loads(path.read_text())
    g = gains_io.read(path)
    assert g.kind == doc["kind"] and list(g.K) == doc["K"] and g.to_dict() == {
        k: v for k, v in doc.items() if k in g.to_dict()}


def test_estimator_gains_file_that_is_not_gains_is_one_line_naming_it(tmp_path):
    path = tmp_path / "g.json"
    path.write_text('{"kind": "model", "ts": 0.002}')
    with pytest.raises(UserError, match=r"g\.json: not estimator gains \(field 'friction' missing\)"):
        gains_io.read(path)
    path.write_text("{")
    with pytest.raises(UserError, match=r"g\.json: cannot read the estimator gains"):
        gains_io.read(path)


def test_estimator_gains_need_their_kinds_noise():
    g = fixed_gains(PARAMS, "model")
    with pytest.raises(ValueError, match="bias_psd"):
        dataclasses.replace(g, bias_psd=None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.K = (0.0, 0.0, 0.0)  # type: ignore[misc]
