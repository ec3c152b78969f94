"""``rwp simulate --as-trial``: the simulator run and scored as the rig's trials.

The report's "simulation vs trial" comparison is only like for like if the
simulated trial is run and scored as ``rwp trial`` runs and scores one: these
tests hold it to the virtual rig when the rig's hidden truth is the model.
"""

from __future__ import annotations

import json
import math

import yaml

from pipeline import yamlio
from pipeline.sim.measured_trials import trial_ensemble
from tests import inprocess
from tests.paths import ROOT
from tests.conftest import with_overrides

# a simulated and a trial mean agree within this many spreads sqrt(s_sim^2 + s_trial^2) of single runs
AGREE_SIGMAS = 2.0


def test_the_measured_angle_is_scored_and_differs_from_the_true_one_by_at_most_half_a_step():
    p = with_overrides("control.estimator=fd")
    res = trial_ensemble(p, "pd", n=3, hold_deg=5.0, jitter_deg=0.0, noise_counts=0.0, duration_s=4.0)
    q_deg = res["quantum_deg"]
    # the same start, no noise: the runs are identical (the spread is the seeds', and noise is off)
    assert res["summary"]["iae"]["std"] <= 1e-12 * res["summary"]["iae"]["mean"]   # rounding of the mean
    iae_meas, iae_true = res["summary"]["iae"]["mean"], res["summary_true_angle"]["iae"]["mean"]
    # |e_meas - e_true| <= q/2 at every sample (calibrated at a code's centre), so over 4 s:
    assert abs(iae_meas - iae_true) <= q_deg / 2 * 4.0
    assert iae_meas != iae_true, "scored on the true angle, not the measured one"


def test_as_trial_needs_two_runs(tmp_path):
    r = inprocess.rwp("simulate", "--controller", "pd", "--as-trial", "1",
                        "--out-dir", str(tmp_path / "o"), cwd=ROOT)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "--as-trial 1" in r.stderr
    assert not (tmp_path / "o").exists()


def test_simulated_trials_agree_with_the_virtual_rigs_when_its_truth_is_the_model(tmp_path):
    """Nominal plant behind the rig, 0.2 counts of ADC noise on both sides, the paper's PD and raw FD."""
    data = yamlio.load((ROOT / "params.yaml").read_text())
    data["virtual_rig"]["truth"] = {"sensor": {"noise_counts": 0.2}}
    data["sensor"]["noise_counts"] = 0.2          # what --as-trial uses without a friction fit
    data["rig"]["trial"]["duration_s"] = 5.0
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(data))
    run = dict(cwd=ROOT)
    trial = inprocess.rwp("trial", "--controller", "pd", "--repeats", "4",
                            "--no-progress", "--raw-dir", str(tmp_path / "raw"), "--processed-dir",
                            str(tmp_path / "proc"), "--label", "t", "--params", str(params), **run)
    assert trial.returncode == 0, trial.stderr
    sim = inprocess.rwp("simulate", "--controller", "pd", "--as-trial", "16",
                          "--out-dir", str(tmp_path / "sim"), "--params", str(params), **run)
    assert sim.returncode == 0, sim.stderr
    t = json.loads((tmp_path / "proc" / "t_pd.json").read_text())["summary"]
    s = json.loads((tmp_path / "sim" / "pd.json").read_text())
    assert s["ensemble"]["noise_counts"] == 0.2 and s["ensemble"]["duration_s"] == 5.0
    for key in ("iae", "itae", "rms_v_alpha"):
        a, b = s["summary"][key], t[key]
        spread = math.hypot(a["std"], b["std"])
        assert abs(a["mean"] - b["mean"]) <= AGREE_SIGMAS * spread, (key, a, b)
