"""``rwp fit motor`` with verdicts: several steps, a misfit written with its warnings (exit 0),
a result with nothing to trust refused (exit 2, no output file)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.sim.synthetic_steps import MotorTruth, synth_motor_step
from tests.paths import ROOT

PARAMS = str(ROOT / "params.yaml")
BASE = MotorTruth(Ra=1.2, b=6.0e-5)


def _csv(path: Path, **kw) -> Path:
    frame, _ = synth_motor_step(BASE, rate_hz=25.0, duration_s=40.0, noise_rad_s=1.0, **kw)
    frame.to_csv(path, index=False)
    return path


@pytest.mark.slow
def test_two_steps_and_a_saturated_one_give_misfit_with_per_step_values(tmp_path, capsys):
    a = _csv(tmp_path / "s6.csv", volts=6.0, seed=1)
    b = _csv(tmp_path / "s9.csv", volts=9.0, seed=2, saturate_rad_s=420.0)
    out = tmp_path / "motor.json"
    rc = main(["fit", "motor", str(a), str(b), "--wheel", "2", "--out", str(out), "--params", PARAMS])
    err = capsys.readouterr().err
    assert rc == 0
    fit = json.loads(out.read_text())
    assert fit["verdict"] == "misfit" and fit["verdict_reason"] == fit["warnings"][0]
    assert "saturates" in err and "s9.csv" in err
    assert [s["v_after_V"] for s in fit["steps"]] == [6.0, 9.0]
    assert {"K", "K_stderr", "tau", "tau_stderr", "w_ss_rad_s"} <= set(fit["steps"][0])
    assert {c["model"] for c in fit["candidates"]} == {"first", "electrical", "current_limit"}


def test_forced_model_is_used(tmp_path, capsys):
    a = _csv(tmp_path / "s6.csv", volts=6.0, seed=1)
    out = tmp_path / "motor.json"
    rc = main(["fit", "motor", str(a), "--wheel", "2", "--model", "first", "--out", str(out), "--params", PARAMS])
    assert rc == 0
    fit = json.loads(out.read_text())
    assert fit["model"] == "first" and [c["model"] for c in fit["candidates"]] == ["first"]


def test_collapse_before_settling_is_refused_without_output(tmp_path, capsys):
    a = _csv(tmp_path / "corrupt.csv", volts=9.0, collapse_at_s=2.5)
    out = tmp_path / "motor.json"
    rc = main(["fit", "motor", str(a), "--wheel", "2", "--out", str(out), "--params", PARAMS])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and not out.exists()
    assert len(err) == 1 and "corrupt.csv" in err[0] and "speed falls" in err[0]
