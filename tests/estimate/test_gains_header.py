"""The estimator's C header (pipeline/estimate/gains_header.py): the gains, in floats that round-trip."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pipeline.estimate.gains_header import c_float, render_header
from pipeline.estimate.loop import fixed_gains


@pytest.mark.parametrize("v", [1.0, 0.0, -3.0, 2e-6, 0.1, 1 / 3, 123456.789, 6.02e23])
def test_c_float_is_a_c_literal_that_round_trips_single_precision(v):
    s = c_float(v)
    assert re.fullmatch(r"-?[0-9.e+-]+f", s) and any(ch in s for ch in ".e")
    assert np.float32(float(s[:-1])) == np.float32(v)


def _array(text: str, name: str) -> np.ndarray:
    body = re.search(rf"{name}\[[^=]*=\s*\{{(.*?)\}};", text, re.S).group(1)
    return np.array([float(x.strip().rstrip("f")) for x in re.findall(r"[-0-9.e+]+f", body)])


@pytest.mark.parametrize("kind", ["kinematic", "model"])
def test_the_header_carries_the_gains_to_single_precision(params, kind):
    gains = fixed_gains(params, kind)
    text = render_header(gains, params_sha="params.yaml sha256 abc")
    # float32 keeps 24 bits: a relative 2**-24 per value is what the firmware can hold
    np.testing.assert_allclose(_array(text, "RWP_KF_K"), np.ravel(gains.K), rtol=2.0 ** -23)
    np.testing.assert_allclose(_array(text, "RWP_KF_F"), np.ravel(gains.F), rtol=2.0 ** -23)
    np.testing.assert_allclose(_array(text, "RWP_KF_B"), np.ravel(gains.B), rtol=2.0 ** -23)
    assert f"#define RWP_KF_MODEL_AIDED {int(kind == 'model')}" in text
    assert "Provenance: params params.yaml sha256 abc." in text
