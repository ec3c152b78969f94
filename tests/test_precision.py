"""Numbers are written at a stated precision that floating-point noise cannot reach.

Every number the project writes goes through :func:`pipeline.precision.rounded` (JSON, the tuned
YAML) or :data:`pipeline.precision.CSV_FLOAT_FORMAT` (CSV): eight significant digits, a standard error
and the other statistics of a fit four, a log-likelihood two decimals, and a value with its
standard error beside it to that error's last digit. So a fit whose data move by 1e-12
(far more than another CPU's rounding moves them) writes the same bytes, and DVC reruns
nothing downstream of it.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pytest

from pipeline import atomic_files as io
from pipeline.atomic_files import dumps_json
from pipeline.precision import round_sig, round_with_stderr, rounded

PERTURBATION = 1e-12
"""Relative change of the data: 1e4 times a double's rounding (2.2e-16), as another CPU's
vector maths or BLAS reorders sums only at that rounding."""


def _perturbed(rec, column: str, seed: int):
    """``rec`` with every distinct value of ``column`` scaled by ``1 + 1e-12 N(0, 1)`` (equal
    readings stay equal: a held tachometer value, an ADC code)."""
    values = rec.columns[column]
    distinct, where = np.unique(values, return_inverse=True)
    moved = distinct * (1 + PERTURBATION * np.random.default_rng(seed).standard_normal(distinct.size))
    assert np.any(moved != distinct)
    return dataclasses.replace(rec, columns={**rec.columns, column: moved[where]})


# ----------------------------------------------------------------------------- the rule
def test_significant_digits_are_correctly_rounded_and_signed_zero_is_zero():
    assert round_sig(0.1234567890123) == 0.12345679
    assert round_sig(123456789012.7) == 123456790000.0
    assert round_sig(-1e-300) == -1e-300 and math.copysign(1, round_sig(-0.0)) == 1
    assert round_sig(2.5e-7, 1) == 2e-7            # printf's correctly rounded (half to even)
    assert math.isnan(round_sig(float("nan")))


def test_a_value_is_written_to_its_standard_errors_last_digit():
    assert round_with_stderr(55.31127895933188, 0.006472032865207023) == 55.311279
    # a value near zero keeps only what its error leaves of it (a dead time, an offset)
    assert round_with_stderr(0.00015448739999977254, 0.0009042148713961252) == 0.0001545
    assert round_with_stderr(-0.00198, 32.99) == 0.0
    # never more than eight significant digits, and no error (None, 0, NaN) leaves eight
    assert round_with_stderr(1.23456789012345, 1e-15) == 1.2345679
    for se in (None, 0.0, float("nan")):
        assert round_with_stderr(1.23456789012345, se) == 1.2345679


def test_rounded_knows_standard_errors_statistics_and_likelihoods_by_their_names():
    out = rounded({
        "K": np.float64(55.31127895933188), "K_stderr": 0.006472032865207023,
        "offset_deg": -0.0010973431947154159, "offset_stderr_deg": 0.005332063214331081,
        "w_ss_rad_s": 333.16913370343906, "w_ss_stderr": 0.03899042934557781,
        "K_Kv": 0.34825307877328743,                      # not K's: eight digits
        "candidates": [{"values": {"K": 55.311255614698204, "r": 0.0003569020842},
                        "stderr": {"K": 0.006474149603827784, "r": None},
                        "bic": -4977.063915482, "rmse_rad_s": 0.49391006407339755}],
        "structure": {"p_value": 0.604506495450615, "pattern_deg": 0.009273476402199226},
        "gains": np.array([1 / 3, 2.0]), "nan": float("nan"), "pair": (1, 2.5), "flag": True,
    })
    assert out == {
        "K": 55.311279, "K_stderr": 0.006472, "offset_deg": -0.001097, "offset_stderr_deg": 0.005332,
        "w_ss_rad_s": 333.16913, "w_ss_stderr": 0.03899, "K_Kv": 0.34825308,
        "candidates": [{"values": {"K": 55.311256, "r": 0.00035690208},
                        "stderr": {"K": 0.006474, "r": None}, "bic": -4977.06, "rmse_rad_s": 0.4939}],
        "structure": {"p_value": 0.6045, "pattern_deg": 0.009273},
        "gains": [0.33333333, 2.0], "nan": None, "pair": [1, 2.5], "flag": True,
    }
    assert type(out["gains"][0]) is float and rounded(out) == out      # plain data; idempotent


def test_json_and_csv_carry_the_same_digits(tmp_path):
    x = 1 / 3
    io.write_json(tmp_path / "a.json", {"x": x})
    io.write_csv(tmp_path / "a.csv", pd.DataFrame({"t_s": [x]}))
    assert json.loads((tmp_path / "a.json").read_text())["x"] == round_sig(x)
    assert float((tmp_path / "a.csv").read_text().splitlines()[1]) == round_sig(x)
    io.write_csv(tmp_path / "b.csv", pd.DataFrame({"t_s": [x]}), float_format="%.6g")   # fewer: kept
    assert (tmp_path / "b.csv").read_text().splitlines()[1] == "0.333333"


# ----------------------------------------------------------------------------- the fits
def test_friction_fit_writes_the_same_bytes_when_its_data_move_by_1e_12():
    from pipeline.identify.config import load_identify
    from pipeline.identify.friction import fit_friction
    from tests.identify.cases import drops, fit_params

    params = fit_params()
    recs = drops("free", quantised=True, angles=(90.0, 70.0), duration_s=12.0)
    settings = load_identify(params).friction
    written = dumps_json(fit_friction(recs, params, settings))
    for seed in (1, 2):
        moved = [_perturbed(r, "theta_rad", seed + 10 * i) for i, r in enumerate(recs)]
        assert dumps_json(fit_friction(moved, params, settings)) == written, seed


def test_motor_fit_writes_the_same_bytes_when_a_tachometers_speeds_move_by_1e_12():
    # the virtual rig's sensor: a 16-pulse tachometer read as the mean speed over each pulse, where
    # the fit's prediction once subtracted two integrals of the whole record (its Jacobian was off
    # by percents and K moved in the 7th digit)
    from pipeline.identify.config import load_identify
    from pipeline.identify.motor_fit import fit_motor
    from pipeline.identify.fit_recordings import from_frame
    from pipeline.model.params import Params
    from pipeline.sim.synthetic_steps import MotorTruth, synth_motor_step

    frame, meta = synth_motor_step(MotorTruth(), sensor="tach", rate_hz=500.0, duration_s=20.0,
                                   seed=3)
    rec = from_frame(frame, {**meta, "wheel": 2}, "tach_step.csv")
    params = Params()
    settings = load_identify(params).motor
    out = fit_motor([rec], params, 2, settings=settings)
    assert "pulse tachometer" in out["steps"][0]["sensor"] and len(out["candidates"]) == 3
    written = dumps_json(out)
    for seed in (1, 2):
        assert dumps_json(fit_motor([_perturbed(rec, "omega_rad_s", seed)], params, 2, settings=settings)) \
            == written, seed


def test_estimator_noise_tune_writes_the_same_bytes_when_its_angles_move_by_1e_12():
    from pipeline.estimate.process_noise import tune
    from pipeline.estimate.samples import Samples
    from pipeline.sim.synthetic import synth_drop
    from pipeline.model.params import Params

    params = Params()
    frame, _ = synth_drop(params, theta0_deg=60.0, duration_s=6.0, quantised=True, seed=4)
    t = frame["t_s"].to_numpy()
    theta = frame["theta_rad"].to_numpy()

    def samples(angle):
        zeros = np.zeros(t.size)
        return Samples(t=t, theta_meas=angle, measured=np.ones(t.size, bool), v_alpha=zeros, v_beta=zeros,
                       ts=float(t[1] - t[0]), has_voltages=False)

    written = dumps_json(tune([samples(theta)], params, "kinematic").to_dict())
    distinct, where = np.unique(theta, return_inverse=True)
    for seed in (1, 2):
        moved = distinct * (1 + PERTURBATION * np.random.default_rng(seed).standard_normal(distinct.size))
        assert dumps_json(tune([samples(moved[where])], params, "kinematic").to_dict()) == written, seed


# ----------------------------------------------------------------------------- the simulator
def test_the_simulator_without_numba_gives_the_committed_metrics():
    # the compiled closed loop run as plain Python (another code path through the same arithmetic):
    # the published set of the committed report (the rig's sensing: ADC, raw finite differences, PWM)
    # on the committed fits, every index within the CI's tolerance (.ci/number_tolerances.yaml: 1e-6)
    import os
    import subprocess
    import sys

    from tests.paths import ROOT

    committed = json.loads((ROOT / "reports" / "metrics.json").read_text())["simulation"]["published"]
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-m", "pipeline", "simulate", "--controller", "smc", "--controller", "pd",
                          "--controller", "pid", "--sensing", "adc", "--friction", "data/processed/friction.json",
                          "--motor", "data/processed/motor.json", "--json"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    fresh = json.loads(out.stdout)
    compared = 0
    for law, metrics in committed.items():
        for key, value in metrics.items():
            if key in fresh[law] and isinstance(value, float):
                assert fresh[law][key] == pytest.approx(value, rel=1e-6, abs=1e-12), (law, key)
                compared += 1
    assert compared >= 18       # IAE, ITAE, both RMS V, overshoot, final error of each law
