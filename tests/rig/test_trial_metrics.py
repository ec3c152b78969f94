"""Trials: metrics of a recording match the simulator's definitions; repeats through the
virtual rig give mean and spread; raw recordings are never overwritten.

Named for its main module, pipeline/rig/trial_metrics.py; the repeats through the virtual rig
are pipeline/stages/trial.py's.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline.sim.metrics import series_metrics, summarise
from pipeline.sim.runner import simulate
from tests import inprocess
from tests.paths import ROOT
from tests.conftest import sigint_as_default


def test_recording_metrics_match_the_simulators(params):
    res = simulate(params, "smc")
    m = series_metrics(res.t, res.theta, res.v_alpha, res.v_beta, band_deg=params.sim.settle_band_deg,
                       duration=params.sim.duration)
    sim = res.metrics
    # same trapezoid on the same 1 ms grid: equal to rounding
    assert m["iae"] == pytest.approx(sim.iae, rel=1e-9)
    assert m["itae"] == pytest.approx(sim.itae, rel=1e-9)
    # the simulator holds each voltage over [t_k, t_k+1); so does the recording's sample-and-hold
    assert m["rms_v_alpha"] == pytest.approx(sim.rms_v_alpha, rel=1e-9)
    assert m["settle_time"] == pytest.approx(sim.settle_time, abs=params.sim.dt)
    assert m["overshoot_deg"] == pytest.approx(sim.overshoot_deg, abs=1e-12)


def test_a_trial_scored_on_a_simulated_series_gets_the_loops_own_metrics(params, tmp_path):
    """The same series, scored by the compiled loop as it runs and by the trial from its recording
    file: the after-recovery counts included (noisy ADC, so the relays switch and the code leaves
    upright once the rod is up)."""
    import dataclasses

    from pipeline import recording
    from pipeline.rig.trial_metrics import trial_metrics

    p = params.replace(sim=dataclasses.replace(params.sim, sensing="adc", recovery_s=0.5),
                       sensor=dataclasses.replace(params.sensor, noise_counts=0.8))
    res = simulate(p, "pid")
    csv = recording.write(tmp_path / "trial.csv", {"t_s": res.t, "theta_rad": res.theta,
                                                   "v_alpha_V": res.v_alpha, "v_beta_V": res.v_beta})
    meta = {"request": {"duration_ms": p.sim.duration * 1000}}
    trial = trial_metrics(csv, meta, band_deg=p.sim.settle_band_deg, recovery_s=p.sim.recovery_s)
    upright = series_metrics(res.t, res.theta, res.v_alpha, res.v_beta, duration=p.sim.duration,
                             recovery_s=p.sim.recovery_s, theta_meas=res.theta_meas,
                             rad_per_count=p.sensor.rad_per_count)["upright_code_frac"]
    sim = res.metrics
    assert not sim.fell and sim.relay_switches_per_s > 10      # a case where the counts mean something
    # sums of ~1e4 terms in another order: equal to double rounding, far below any physical step
    for key in ("iae", "itae", "rms_v_alpha", "rms_v_beta", "iae_2s", "rms_v_after_recovery"):
        assert trial[key] == pytest.approx(getattr(sim, key), rel=1e-9), key
    for key in ("settle_time", "overshoot_deg", "final_error_deg", "relay_switches_per_s"):
        assert trial[key] == getattr(sim, key), key                  # the same samples picked
    assert upright == pytest.approx(sim.upright_code_frac, rel=1e-9)


def test_settling_inside_the_quantisation_is_not_reported():
    t = np.arange(0, 2, 0.002)
    theta = np.radians(5) * np.exp(-t)
    q = np.radians(3 * 360 / 1024)          # 3-turn pot: 1.05 deg per count
    m = series_metrics(t, theta, 0 * t, 0 * t, band_deg=0.5, rad_per_count=q)
    assert m["settle_time"] is None and "half step" in m["settle_note"]
    assert series_metrics(t, theta, 0 * t, 0 * t, band_deg=1.0, rad_per_count=q)["settle_time"] > 1.5


def test_summary_spread():
    s = summarise([{"iae": 1.0}, {"iae": 3.0}])
    assert s["iae"]["mean"] == 2.0 and s["iae"]["std"] == pytest.approx(np.sqrt(2.0))
    assert s["itae"]["n"] == 0


def test_rwp_trial_on_the_virtual_rig(tmp_path):
    cmd = ["trial", "--controller", "pd", "--repeats", "2",
           "--duration", "2", "--raw-dir", str(tmp_path / "raw"), "--processed-dir",
           str(tmp_path / "proc"), "--no-progress", "--label", "t"]
    out = inprocess.rwp(*cmd, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "proc" / "t_pd.json").read_text())
    assert len(summary["repeats"]) == 2 and summary["source"]["kind"] == "virtual_rig"
    assert summary["summary"]["iae"]["n"] == 2
    for r in summary["repeats"]:
        assert r["frames_lost"] == 0 and r["complete"]
        # 2 s at 500 Hz: the recording holds every period of the trial
        assert r["frames_received"] >= 1000
    again = inprocess.rwp(*cmd, cwd=ROOT)
    assert again.returncode == 2 and "never overwritten" in again.stderr


def _wait_for(path: Path, min_bytes: int, timeout_s: float = 120) -> None:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end and (not path.exists() or path.stat().st_size < min_bytes):
        time.sleep(0.02)
    assert path.exists(), f"{path} never appeared"


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, reason", [(signal.SIGINT, 130, "interrupted"),
                                               (signal.SIGTERM, 143, "terminated")])
def test_ctrl_c_or_sigterm_in_a_repeat_stops_the_set_and_resume_finishes_it(tmp_path, sig, code, reason):
    cmd = [sys.executable, "-m", "pipeline", "trial", "--controller", "pd", "--repeats", "3",
           "--duration", "3", "--speed", "2", "--raw-dir", str(tmp_path / "raw"), "--processed-dir",
           str(tmp_path / "proc"), "--no-progress", "--label", "t"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=sigint_as_default)
    _wait_for(tmp_path / "raw" / ".t_pd_r2.csv.partial", 5000)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert not (tmp_path / "proc" / "t_pd.json").exists()        # no summary from a cut-short set
    assert not (tmp_path / "raw" / "t_pd_r3.csv").exists()       # repeat 3 never ran
    r2 = json.loads((tmp_path / "raw" / "t_pd_r2.meta.json").read_text())
    assert r2["complete"] is False and r2["end_reason"] == reason
    assert "--resume" in err.strip().splitlines()[-1]
    prog = json.loads((tmp_path / "proc" / "t_pd.progress.json").read_text())
    assert [r["repeat"] for r in prog["repeats"]] == [1] and [r["repeat"] for r in prog["incomplete"]] == [2]

    again = subprocess.run(cmd + ["--resume"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    summary = json.loads((tmp_path / "proc" / "t_pd.json").read_text())
    assert [r["repeat"] for r in summary["repeats"]] == [1, 2, 3] and all(r["complete"] for r in summary["repeats"])
    assert summary["summary"]["iae"]["n"] == 3
    assert summary["incomplete_repeats"][0]["raw"].endswith("t_pd_r2.csv")   # kept, named, not averaged
    assert summary["repeats"][1]["raw"].endswith("t_pd_r2-2.csv")
    assert not (tmp_path / "proc" / "t_pd.progress.json").exists()


@pytest.mark.slow
def test_a_lost_rig_ends_the_set_with_exit_1_and_no_summary(tmp_path):
    sim = subprocess.Popen([sys.executable, "-m", "pipeline", "rig", "sim", "--print-port", "--speed", "2"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        port = sim.stdout.readline().strip()
        cmd = [sys.executable, "-m", "pipeline", "trial", "--controller", "pd", "--repeats", "3",
               "--duration", "3", "--port", port, "--raw-dir", str(tmp_path / "raw"), "--processed-dir",
               str(tmp_path / "proc"), "--no-progress", "--label", "t"]
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        t_end = time.monotonic() + 120      # repeat 1 done, repeat 2 recording: the rig goes away
        while time.monotonic() < t_end and not (list((tmp_path / "raw").glob("*.meta.json"))
                                                and list((tmp_path / "raw").glob(".*.partial"))):
            time.sleep(0.02)
        _wait_for(next((tmp_path / "raw").glob(".*.partial")), 5000)
    finally:
        sim.kill()
        sim.wait()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "lost" in err.strip().splitlines()[-1]
    assert not (tmp_path / "proc" / "t_pd.json").exists()
    metas = [json.loads(m.read_text()) for m in sorted((tmp_path / "raw").glob("*.meta.json"))]
    assert [m["complete"] for m in metas] == [True, False]
