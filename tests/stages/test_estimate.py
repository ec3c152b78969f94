"""``rwp estimate``: series, tuning (known-truth recovery), gains and header, bad input."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.estimate import models
from pipeline.estimate import process_noise as tune
from pipeline.estimate.loop import fixed_gains
from pipeline.estimate.samples import from_arrays
from pipeline.model.params import Params, load_params
from pipeline.sim.runner import simulate

PARAMS = load_params("params.yaml", ["sim.sensing=adc"])


@pytest.fixture(scope="module")
def rec_csv(tmp_path_factory):
    """A simulated SMC recording (1 ms rows) with 30 rows removed: frames lost on the link."""
    d = tmp_path_factory.mktemp("rec")
    frame = simulate(PARAMS, "smc").to_frame()
    frame = frame.drop(index=range(1000, 1030)).reset_index(drop=True)
    path = d / "rec.csv"
    frame.to_csv(path, index=False)
    return path


@pytest.mark.parametrize("smooth", [False, True])
def test_estimate_writes_series_with_missing_marked(rec_csv, tmp_path, smooth):
    out = tmp_path / "est.csv"
    argv = ["estimate", str(rec_csv), "--out", str(out)] + (["--smooth"] if smooth else [])
    assert main(argv) == 0
    est = pd.read_csv(out)
    assert list(est.columns) == ["t_s", "theta_rad", "theta_dot_rad_s", "theta_ddot_rad_s2",
                                 "theta_std_rad", "theta_dot_std_rad_s", "theta_ddot_std_rad_s2",
                                 "measured"]
    # 10 s at 500 Hz on the grid, the 15 lost samples (30 rows at 1 ms) kept as unmeasured slots
    assert len(est) == 5001
    assert (est["measured"] == 0).sum() == 15
    np.testing.assert_allclose(np.diff(est["t_s"]), 1 / 500, atol=1e-9)
    gap = np.flatnonzero(est["measured"] == 0)
    assert np.all(np.diff(gap) == 1)
    std = est["theta_dot_std_rad_s"].to_numpy()
    # the estimate is least certain inside the gap, more than 50 samples either side of it
    assert std[gap].max() > max(std[gap[0] - 50], std[gap[-1] + 50])
    meta = json.loads(out.with_suffix(".meta.json").read_text())
    assert meta["source"]["sha256"] and meta["n_missing"] == 15 and meta["smoothed"] is smooth


def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,foo\n0,1\n0.002,2\n")
    out = tmp_path / "est.csv"
    assert main(["estimate", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.csv" in err and "theta_meas_rad" in err
    assert not out.exists()
    assert main(["estimate", str(tmp_path / "none.csv"), "--out", str(out)]) == 2
    assert "no such file" in capsys.readouterr().err
    bad.write_text("t_s,theta_meas_rad\n0,0\n0.002,0\n0.001,0\n")
    assert main(["estimate", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "time not increasing at line 4" in err and "bad.csv" in err
    assert not out.exists()


def test_tune_recovers_a_known_jerk_intensity():
    """Known truth: a constant-acceleration process with white jerk of PSD 200 rad^2/s^5,
    measured with white noise of the ADC's variance; ML must find the PSD within 25%
    (5000 samples: the estimate's relative spread is about 1/sqrt(n_eff), a few percent)."""
    rng = np.random.default_rng(12)
    p = Params()
    ts = 1 / p.control.rate_hz
    true_psd = 200.0
    m = models.kinematic(ts, true_psd, models.measurement_variance(p))
    Lq = np.linalg.cholesky(m.Q + 1e-30 * np.eye(3))
    n = 5000
    x = np.zeros(3)
    z = np.empty(n)
    for k in range(n):
        x = m.F @ x + Lq @ rng.standard_normal(3)
        z[k] = x[0] + np.sqrt(m.R) * rng.standard_normal()
    rec = from_arrays(np.arange(n) * ts, z, ts=ts)
    res = tune.tune([rec], p, "kinematic")
    assert res.values["jerk_psd"] == pytest.approx(true_psd, rel=0.25)
    assert not tune.at_bound(res)


def test_tune_command_and_gains_header(tmp_path):
    out = tmp_path / "estimator.json"
    assert main(["estimate", "tune", "--virtual-drop", "90", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["params_yaml"]["estimate"]["jerk_psd"] == pytest.approx(PARAMS.estimate.jerk_psd, rel=0.02)
    assert doc["params_yaml"]["estimate"]["bias_psd"] == pytest.approx(PARAMS.estimate.bias_psd, rel=0.02)
    header = tmp_path / "estimator_gains.h"
    gj = tmp_path / "gains.json"
    assert main(["estimate", "gains", "--estimator", "kalman_model", "--out", str(gj),
                 "--header", str(header)]) == 0
    text = header.read_text()
    g = fixed_gains(PARAMS, "model")
    for v in g.K:
        assert f"{v:.9g}" in text
    assert "params.yaml sha256" in text and json.loads(gj.read_text())["K"] == pytest.approx(g.K)
    if shutil.which("gcc"):
        src = tmp_path / "t.c"
        src.write_text('#include "estimator_gains.h"\n'
                       "int main(void) { return RWP_KF_K[0] > 0.0f && RWP_KF_F[0][0] == 1.0f ? 0 : 1; }\n")
        exe = tmp_path / "t"
        subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path),
                        "-o", str(exe), str(src)], check=True)
        assert subprocess.run([str(exe)]).returncode == 0


def test_every_action_parses_to_the_stages_run():
    from pipeline.stages import estimate as stage
    from tests.stages.conftest import parse_with

    for action in stage.ACTIONS:
        args = parse_with(stage, "estimate", action, "--smooth")
        assert args.func is stage.run and args.smooth
