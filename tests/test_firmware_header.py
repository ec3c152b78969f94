"""The firmware's generated constants come from the pipeline (pipeline/rig/firmware_header.py)."""

from __future__ import annotations

import re

import numpy as np

from pipeline import yamlio
from pipeline.estimate.loop import fixed_gains
from pipeline.model.params import load_params
from pipeline.rig.firmware_header import render_header

from tests.conftest import ROOT


def _defines(text: str) -> dict[str, float]:
    pat = re.compile(r"^#define\s+(\w+)\s+([-+0-9.eE]+)f?\s*$", re.M)
    return {k: float(v) for k, v in pat.findall(text)}


def test_committed_header_is_what_params_yaml_generates():
    # a hand edit or a stale copy fails here (make -C firmware regenerates it)
    text = render_header(yamlio.load((ROOT / "params.yaml").read_text()))
    assert (ROOT / "firmware/rwp/generated_params.h").read_text() == text


def test_header_gains_are_fixed_gains_of_params_in_float32():
    params = load_params(ROOT / "params.yaml")
    d = _defines(render_header(yamlio.load((ROOT / "params.yaml").read_text())))
    for kind, name in (("kinematic", "KALMAN"), ("model", "MODEL")):
        k = fixed_gains(params, kind).K
        got = [np.float32(d[f"GEN_KF_K_{name}{i}"]) for i in range(3)]
        assert got == [np.float32(x) for x in k]  # the literal round-trips to the float32
    f = np.ravel(fixed_gains(params, "model").F)
    assert [np.float32(d[f"GEN_KF_F{i}"]) for i in range(9)] == [np.float32(x) for x in f]
    i_rod = params.plant.I_eq - params.plant.J1 - params.plant.J2
    assert np.float32(d["GEN_KF_CC_ROD"]) == np.float32(params.friction.Cc / i_rod)
    assert np.float32(d["GEN_CQ"]) == np.float32(params.friction.Cq)
    assert np.float32(d["GEN_KF_CQ_ROD"]) == np.float32(params.friction.Cq / i_rod)
    assert "PLACEHOLDER" not in render_header(yamlio.load((ROOT / "params.yaml").read_text()))


def test_header_carries_an_identified_quadratic_drag_to_the_laws_and_the_prediction():
    data = yamlio.load((ROOT / "params.yaml").read_text())
    data["friction"]["Cq"] = 0.003   # N m s^2/rad^2
    d = _defines(render_header(data))
    params = load_params(ROOT / "params.yaml", ["friction.Cq=0.003"])
    i_rod = params.plant.I_eq - params.plant.J1 - params.plant.J2
    assert np.float32(d["GEN_CQ"]) == np.float32(0.003)
    assert np.float32(d["GEN_KF_CQ_ROD"]) == np.float32(0.003 / i_rod)
    # a header without the key (an older params file) builds a firmware without drag
    del data["friction"]["Cq"]
    assert _defines(render_header(data))["GEN_CQ"] == 0.0
