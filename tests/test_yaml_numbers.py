"""Numbers in every YAML 1.2 / JSON form reach the parameters as numbers.

YAML 1.1 (PyYAML's default) reads ``1e-08`` as a string; JSON and Python write
small numbers exactly that way, so a tuned estimator noise in
``estimator.json`` or ``--set plant.m2=1e-6`` would be refused as "not a
number" and the re-fit after a rebuild would stop at the estimator's gains.
"""

from __future__ import annotations

import json

import pytest

from pipeline import yamlio
from pipeline.cli import main
from pipeline.model.params import load_params
from tests.conftest import ROOT


@pytest.mark.parametrize("text, value", [
    ("1e-08", 1e-08), ("1e-6", 1e-6), ("1E5", 1e5), ("-2.5e+3", -2500.0), ("1.0e-3", 1e-3),
    (".5", 0.5), ("-.5e3", -500.0), ("3", 3), ("0.031", 0.031),
])
def test_yaml_12_and_json_floats_are_numbers(text, value):
    got = yamlio.load(text)
    assert got == value and type(got) is type(value)


@pytest.mark.parametrize("text", ["1e", "e5", ".", "abc", "1e-08x", "v1.0"])
def test_strings_that_only_look_numeric_stay_strings(text):
    assert isinstance(yamlio.load(text), str)


def test_every_float_python_writes_reads_back_equal():
    # repr and JSON are how the stages write numbers; both must read back bit for bit
    for x in (1e-08, 1e-6, 2.2250738585072014e-308, 6.02e23, 0.1, 1 / 3, -7e-5, 1e16):
        assert yamlio.load(repr(x)) == x
        assert yamlio.load(json.dumps({"v": x}))["v"] == x


def test_set_accepts_an_exponent_without_a_dot():
    p = load_params(ROOT / "params.yaml", ["plant.m2=1e-6", "estimate.accel_psd=1e-08"])
    assert p.plant.m2 == 1e-6 and p.estimate.accel_psd == 1e-08


def test_estimator_gains_accept_a_tuned_noise_written_as_json(tmp_path):
    # the re-fit path: estimate tune writes JSON, estimate gains reads it as an override file
    tuned = tmp_path / "estimator.json"
    tuned.write_text(json.dumps({"overrides": {"estimate.accel_psd": 1e-08}}))
    out = tmp_path / "gains.json"
    code = main(["estimate", "gains", "--params", str(ROOT / "params.yaml"), "--overrides", str(tuned),
                 "--set", "plant.m2=1e-6", "--set", "control.estimator=kalman_model", "--out", str(out)])
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc["override_files"] == [str(tuned)] and "plant.m2=1e-6" in doc["overrides"]
