"""The report's tables of what the paper leaves open and of its errata (pipeline/report/glossary.py)."""

from __future__ import annotations

import math

from pipeline.report.glossary import errata_table, unpublished_parameters

VALUES = {"control.smc.delta": 0.05, "control.pid.kp": 2.0, "control.pid.ki": 0.5, "control.pid.kd": 0.1,
          "control.pid.integ_max": 0.2, "control.rate_hz": 500, "control.estimator": "fd", "control.thdd": "model",
          "control.allocation": "split", "sensor.pot_turns": 3, "sensor.adc_bits": 10,
          "sensor.rad_per_count": 3 * 2 * math.pi / 1024, "sensor.upright_counts": 511.5,
          "sim.theta0_deg": 5, "sim.duration": 10}


def test_every_unpublished_value_is_the_parameters_own():
    rows = {r["parameter"]: r["value used"] for r in unpublished_parameters(VALUES, {"jitter_deg": 0.5},
                                                                            {"hold_deg": 5})}
    assert rows["SMC boundary layer Δ"] == "0.05 rad/s"
    assert rows["PID gains kp, ki, kd"] == "2, 0.5, 0.1"
    assert rows["rate estimate (paper-gain sets)"] == "raw finite differences"
    # 3 turns over 1024 codes: 1080/1024 deg a code
    assert rows["potentiometer turns, ADC"] == "3 turns, 10 bit (1.055 deg per code)"
    assert rows["initial angle"] == "5 deg (trials: held at 5 ± 0.5 deg)"


def test_the_errata_quote_the_evidence_numbers():
    rows = errata_table({"paper_over_lagrange_torque": {"ratio": 12.34}, "paper": {"momentum_drift_rel": 3.21}})
    first = rows[0]
    assert first["equation"] == "1, 9"
    assert first["effect"] == "motors act 12.3x stronger; angular momentum drifts by 3.2x the wheels' own"
    assert {r["equation"] for r in rows} >= {"25, 27, 32", "34", "section II"}
