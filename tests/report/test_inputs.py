"""What the report shows that is computed comes from stages, and the report refuses what does not match.

``rwp model evidence`` (errata evidence, the virtual rig's truth, quoted values),
``rwp estimate smooth`` (the offline smoothed rate of Figs. 7-8); the report reads
their files (:mod:`pipeline.report.inputs`).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.errors import UserError
from pipeline.model.evidence import evidence
from pipeline.model.params import params_from_dict
from pipeline.report.inputs import load_model_evidence, load_smoothed
from tests import inprocess
from tests.paths import ROOT


@pytest.fixture()
def rebuilt(tmp_path):
    """params.yaml with the virtual rig's true friction changed, as a rebuilt bearing would."""
    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    raw["virtual_rig"]["truth"]["friction"].update({"Cv": 0.0060, "Cc": 0.0120})
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(raw))
    return raw, path


def test_the_reported_truth_follows_the_rebuilt_rigs_friction(rebuilt, tmp_path):
    raw, path = rebuilt
    r = inprocess.rwp("model", "evidence", "--params", path, "--out-dir", tmp_path / "ev")
    assert r.returncode == 0, r.stderr
    ev = load_model_evidence(tmp_path / "ev")
    b = raw["virtual_rig"]["truth"]["motor"]["b"]
    assert ev.truth["wheels"]["locked"]["Cv"] == 0.0060
    # free wheels: each wheel's bearing drag b reaches the rod too (docs/model.md section 3)
    assert ev.truth["wheels"]["free"]["Cv"] == pytest.approx(0.0060 + 2 * b, rel=1e-12)
    assert ev.truth["common"]["Cc"] == 0.0120
    # the rod's inertia with the wheels locked adds their spin inertias to the free value
    p = params_from_dict(raw)
    assert ev.truth["wheels"]["locked"]["I"] - ev.truth["wheels"]["free"]["I"] == pytest.approx(
        p.plant.J1 + p.plant.J2, rel=1e-9)


def test_the_quoted_values_and_errata_are_the_models(rebuilt, tmp_path):
    raw, path = rebuilt
    assert inprocess.rwp("model", "evidence", "--params", path, "--out-dir", tmp_path / "ev").returncode == 0
    ev = load_model_evidence(tmp_path / "ev")
    se = raw["sensor"]
    # one ADC code: the pot's turns over the ADC's codes
    assert ev.values["sensor.rad_per_count"] == pytest.approx(2 * math.pi * se["pot_turns"] / 2 ** se["adc_bits"],
                                                              rel=1e-12)
    assert ev.errata == json.loads(json.dumps(evidence(params_from_dict(raw))))   # exact through JSON
    # the momentum runs: conserved in the lagrange reading to RK4 round-off, not in the paper's
    m = ev.momentum
    wheels = np.abs(m["wheel_momentum_Nms"]).max()
    assert np.abs(m["L_lagrange_Nms"]).max() < 1e-12 * wheels
    assert np.abs(m["L_paper_Nms"]).max() > wheels


def _trial(tmp_path, n=2000, ts=2e-3):
    """A trial result naming one recording: a 1-Hz swing of 5 deg on a 10-bit, 3-turn pot's codes."""
    q = 2 * math.pi * 3 / 1024
    t = np.arange(n) * ts
    w = 2 * math.pi
    theta = math.radians(5) * np.sin(w * t)
    rec = tmp_path / "data" / "trial_r1.csv"
    rec.parent.mkdir(parents=True)
    pd.DataFrame({"t_s": t, "theta_rad": q * np.round(theta / q)}).to_csv(rec, index=False)
    res = tmp_path / "set_smc.json"
    res.write_text(json.dumps({"repeats": [{"processed": "data/trial_r1.csv"}]}))
    return res, rec, t, math.radians(5) * w * np.cos(w * t), q, ts


def test_the_smoothed_rate_beats_the_first_difference_and_a_changed_recording_is_refused(tmp_path, monkeypatch):
    res, rec, t, truth, q, ts = _trial(tmp_path)
    r = inprocess.rwp("estimate", "smooth", res.name, "--params", ROOT / "params.yaml",
                      "--out-dir", "smoothed", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    monkeypatch.chdir(tmp_path)        # the index names recordings as the trial result does, from the root
    sm = load_smoothed(tmp_path / "smoothed")["data/trial_r1.csv"]
    assert np.array_equal(sm["t_s"].to_numpy(), t)
    err = sm["theta_dot_smooth_rad_s"].to_numpy() - truth
    fd = np.diff(pd.read_csv(rec)["theta_rad"].to_numpy()) / ts - truth[1:]
    # the first difference jumps by a whole code per sample (q / ts = 9.2 rad/s); the smoother
    # away from the record's ends is an order of magnitude closer to the true rate
    assert np.sqrt(np.mean(err[50:-50] ** 2)) < 0.1 * np.sqrt(np.mean(fd ** 2))
    df = pd.read_csv(rec)
    df.loc[100, "theta_rad"] += q           # one sample one code off: not the recording that was smoothed
    df.to_csv(rec, index=False)
    with pytest.raises(UserError, match="changed since it was smoothed"):
        load_smoothed(tmp_path / "smoothed")


def test_the_report_without_the_model_evidence_names_the_stage(tmp_path):
    sim = ROOT / "data" / "processed" / "sim"
    if not (sim / "ideal").exists():
        pytest.skip("pipeline outputs missing: run `dvc repro` first")
    out = tmp_path / "rep"
    r = inprocess.rwp("report", "--sim-root", sim, "--model-evidence", tmp_path / "none", "--out", out, cwd=ROOT)
    assert r.returncode == 2 and "rwp model evidence" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_fit_figures_without_a_fit_is_one_line_and_writes_nothing(tmp_path):
    r = inprocess.rwp("fit", "figures", "--out-dir", tmp_path / "figs")
    assert r.returncode == 2 and "give --friction" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "figs").exists()
