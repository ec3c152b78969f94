"""The firmware's generated constants come from the pipeline (pipeline/rig/firmware_header.py)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pipeline.estimate.loop import fixed_gains
from pipeline.model.params import load_params
from pipeline.rig.firmware_header import render_header

from tests.conftest import params_data
from tests.paths import ROOT


def _defines(text: str) -> dict[str, float]:
    pat = re.compile(r"^#define\s+(\w+)\s+([-+0-9.eE]+)f?\s*$", re.M)
    return {k: float(v) for k, v in pat.findall(text)}


def test_committed_header_is_what_params_yaml_generates():
    # a hand edit or a stale copy fails here (make -C firmware regenerates it)
    text = render_header(params_data())
    assert (ROOT / "firmware/rwp/generated_params.h").read_text() == text


def test_header_gains_are_fixed_gains_of_params_in_float32():
    params = load_params(ROOT / "params.yaml")
    d = _defines(render_header(params_data()))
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
    assert "PLACEHOLDER" not in render_header(params_data())


def test_header_carries_an_identified_quadratic_drag_to_the_laws_and_the_prediction():
    data = params_data()
    data["friction"]["Cq"] = 0.003   # N m s^2/rad^2
    d = _defines(render_header(data))
    params = load_params(ROOT / "params.yaml", ["friction.Cq=0.003"])
    i_rod = params.plant.I_eq - params.plant.J1 - params.plant.J2
    assert np.float32(d["GEN_CQ"]) == np.float32(0.003)
    assert np.float32(d["GEN_KF_CQ_ROD"]) == np.float32(0.003 / i_rod)
    # a header without the key (an older params file) builds a firmware without drag
    del data["friction"]["Cq"]
    assert _defines(render_header(data))["GEN_CQ"] == 0.0


# ----------------------------------------------------------------------------- one computation each

def _f32(x: float) -> np.float32:
    return np.float32(x)


@pytest.mark.parametrize("i_arm_fit, pot_turns, adc_bits", [
    (0.0, 3.0, 10),       # the package's rig: I_eq from the masses
    (0.05, 3.0, 10),      # an identified I_arm (drop-test fit)
    (0.05, 10.0, 12),     # another pot and ADC as well
    (0.031, 1.0, 8),
])
def test_header_python_model_and_schema_agree_on_the_inertia_and_the_adc_step(i_arm_fit, pot_turns, adc_bits):
    from pipeline.control import controller as C
    from pipeline.model import plant as PL
    from pipeline.vrig.python_firmware import RigConfig

    sets = [f"plant.I_arm_fit={i_arm_fit}", f"sensor.pot_turns={pot_turns}", f"sensor.adc_bits={adc_bits}",
            f"sensor.upright_counts={2 ** (adc_bits - 1)}", "control.fd_cutoff_hz=40.0"]
    params = load_params(ROOT / "params.yaml", sets)
    data = params.to_file_dict()
    d = _defines(render_header(data))
    pl, se = params.plant, params.sensor

    # the schema against the physics by hand (docs/model.md section 1, 7)
    m1, r1, m2, r2, mp, l = pl.m1, pl.r1, pl.m2, pl.r2, pl.mp, pl.l
    j1, j2 = m1 * r1**2 / 2, m2 * r2**2 / 2
    i_eq = (i_arm_fit + j1 + j2 if i_arm_fit > 0
            else mp * l**2 / 12 + (m1 * r1**2 + m2 * r2**2) / 2 + (m1 + m2) * l**2 / 4)
    q = 2 * np.pi * pot_turns / 2**adc_bits
    assert pl.I_eq == pytest.approx(i_eq, rel=1e-15)   # float64 rounding of a few terms
    assert se.rad_per_count == pytest.approx(q, rel=1e-15)

    # the firmware's header: the schema's numbers as float32 literals
    assert _f32(d["GEN_I_EQ"]) == _f32(pl.I_eq)
    assert (_f32(d["GEN_J1"]), _f32(d["GEN_J2"]), _f32(d["GEN_G"])) == (_f32(pl.J1), _f32(pl.J2), _f32(pl.G))
    assert _f32(d["GEN_RAD_PER_COUNT_NOMINAL"]) == _f32(se.rad_per_count)
    assert d["GEN_ADC_BITS"] == adc_bits
    assert _f32(d["GEN_TS"]) == _f32(params.control.period_s)
    assert _f32(d["GEN_LP_A"]) == _f32(params.control.fd_lowpass_a) != 1.0
    assert _f32(d["GEN_KF_CV_ROD"]) == _f32(params.friction.Cv / pl.I_arm)   # the estimator's I_rod

    # the simulator's compiled controller and plant vectors: the same numbers in float64
    c = C.control_vector(params, "smc")
    assert (c[C.IEQ_HAT], c[C.J1_HAT], c[C.J2_HAT], c[C.G_HAT]) == (pl.I_eq, pl.J1, pl.J2, pl.G)
    assert (c[C.Q_CAL], c[C.TS], c[C.LP_A]) == (se.rad_per_count, params.control.period_s,
                                                params.control.fd_lowpass_a)
    assert c[C.REST_HALF] == C.REST_HALF_COUNTS * se.rad_per_count
    assert _f32(d["GEN_REST_HALF_COUNTS"]) == _f32(C.REST_HALF_COUNTS)
    p = PL.plant_vector(params, "lagrange")
    assert p[PL.I_ROD] == pl.I_arm == pl.I_eq - pl.J1 - pl.J2
    assert (p[PL.ADC_Q], p[PL.ADC_NCODES]) == (se.rad_per_count, 2.0**adc_bits)

    # the virtual bench's firmware (the bench builds it so): the calibration the compiled firmware has, float32
    cfg = RigConfig.from_params(params, params.virtual_rig.rig_id)
    assert (cfg.adc_bits, cfg.rad_per_count) == (adc_bits, float(_f32(se.rad_per_count)))


def test_an_identified_inertia_reaches_the_header_the_firmware_reads():
    # I_arm_fit = 0.05 kg m^2: I_eq = 0.05 + J1 + J2 = 0.0519205 (the masses' 0.0265 would be wrong)
    data = params_data()
    data["plant"]["I_arm_fit"] = 0.05
    d = _defines(render_header(data))
    assert d["GEN_I_EQ"] == pytest.approx(0.05 + 0.0012705 + 0.00065, rel=1e-7)   # float32's 6e-8
    assert "I_arm_fit" in render_header(data)    # the comment says where I_eq came from


# ----------------------------------------------------------------------------- the gain slots

def test_header_names_the_gain_slots_of_the_controllers_declaration():
    from pipeline.control.controller import GAIN_SLOTS, N_GAIN_SLOTS

    d = _defines(render_header(params_data()))
    assert d["GEN_GAIN_SLOTS"] == N_GAIN_SLOTS == 4       # the TRIAL's g0..g3 (PROTOCOL.md)
    named = {k: int(v) for k, v in d.items() if k.startswith("GEN_GAIN_") and k != "GEN_GAIN_SLOTS"}
    assert named == {f"GEN_GAIN_{law.upper()}_{n.upper()}": i
                     for law, names in GAIN_SLOTS.items() for i, n in enumerate(names)}


def test_a_reordered_declaration_moves_the_header_the_vector_and_the_python_firmware_together(monkeypatch):
    from pipeline.control import controller as C
    from pipeline.model.params import Params
    from pipeline.vrig.python_firmware import RigConfig, VirtualFirmware

    monkeypatch.setitem(C.GAIN_SLOTS, "smc", ("delta", "eta", "gamma"))
    params = load_params(ROOT / "params.yaml", ["control.smc.eta=11.0", "control.smc.gamma=2.5",
                                                 "control.smc.delta=0.25"])
    slots = C.gains_of(params, "smc")
    assert slots == (0.25, 11.0, 2.5, 0.0)
    d = _defines(render_header(params.to_file_dict()))
    assert (d["GEN_GAIN_SMC_DELTA"], d["GEN_GAIN_SMC_ETA"], d["GEN_GAIN_SMC_GAMMA"]) == (0, 1, 2)
    # the Python firmware reads the slots back by the same names
    fw = VirtualFirmware(RigConfig(), Params(), lambda b, dropped: None)
    smc = C.with_slot_gains(fw.design.control, "smc", slots).smc
    assert (smc.eta, smc.gamma, smc.delta) == (11.0, 2.5, 0.25)


def test_c_laws_index_gains_only_by_the_headers_slot_names():
    # a literal index (g[2]) would keep its meaning when the declaration's order changed
    from pipeline.control.controller import GAIN_SLOTS

    src = {p.name: p.read_text() for p in (ROOT / "firmware/rwp/src").glob("*.cpp")}
    literal = {name: re.findall(r"\bg\[\s*\d+\s*\]", text) for name, text in src.items()}
    assert not any(literal.values()), literal
    used = set(re.findall(r"GEN_GAIN_[A-Z_]+", "".join(src.values())))
    wanted = {f"GEN_GAIN_{law.upper()}_{n.upper()}" for law, names in GAIN_SLOTS.items() for n in names}
    assert wanted <= used, sorted(wanted - used)    # a slot no C law reads is a gain the firmware drops


def test_protocol_md_lists_the_gain_slots_in_the_declared_order():
    from pipeline.control.controller import GAIN_SLOTS

    text = " ".join((ROOT / "firmware/PROTOCOL.md").read_text().split())
    words = {"feedforward": "feed-forward"}
    for law, names in GAIN_SLOTS.items():
        listed = ", ".join(f"g{i} = {words.get(n, n)}" for i, n in enumerate(names))
        assert f"{law.upper()} `{listed}" in text, (law, listed)
