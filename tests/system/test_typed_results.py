"""Typed results: each written, read back equal, and the committed outputs read without error.

The on-disk formats are the report's, the notebooks', the CI number check's and ``dvc.lock``'s:
a typed result's writer must give back the mapping its reader takes, key for key.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from pipeline.errors import UserError
from pipeline.estimate import gains as gains_io
from pipeline.estimate.gains import EstimatorGains
from pipeline.estimate.loop import fixed_gains
from pipeline.model.params import load_params

from tests.paths import ROOT
PROCESSED = ROOT / "data" / "processed"
PARAMS = load_params(ROOT / "params.yaml")


def _committed(name: str) -> Path:
    path = PROCESSED / name
    if not path.exists():
        pytest.skip(f"{path} not generated (dvc repro)")
    return path


@pytest.mark.parametrize("kind", ["kinematic", "model"])
@pytest.mark.parametrize("loop_only", [False, True])
def test_estimator_gains_round_trip_through_their_file(tmp_path, kind, loop_only):
    g = fixed_gains(PARAMS, kind, loop_only=loop_only)
    path = tmp_path / "gains.json"
    gains_io.write(path, g, estimator="kalman", params_file="params.yaml")
    doc = json.loads(path.read_text())
    assert list(doc)[0] == "estimator" and doc["params_file"] == "params.yaml"
    back = gains_io.read(path)
    # written at 8 significant digits (pipeline.precision.rounded): equal to the gains rounded the same way
    assert back == EstimatorGains.from_dict(json.loads(json.dumps(doc)))
    assert back.to_dict() == {k: v for k, v in doc.items() if k not in ("estimator", "params_file")}
    assert back.K == pytest.approx(g.K, rel=1e-7)
    assert (back.K_linear is None) == loop_only


def test_committed_estimator_gains_read_as_the_file_holds_them():
    path = _committed("estimator_gains.json")
    doc = json.loads(path.read_text())
    g = gains_io.read(path)
    assert g.kind == doc["kind"] and list(g.K) == doc["K"] and g.to_dict() == {
        k: v for k, v in doc.items() if k in g.to_dict()}


def test_estimator_gains_need_their_kinds_noise():
    g = fixed_gains(PARAMS, "model")
    with pytest.raises(ValueError, match="bias_psd"):
        dataclasses.replace(g, bias_psd=None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.K = (0.0, 0.0, 0.0)  # type: ignore[misc]


# ---- the tuning run's file

@pytest.mark.parametrize("name", ["smc_tuned.yaml", "pd_paper.yaml"])
def test_committed_tune_files_read_and_write_back_byte_for_byte(tmp_path, name):
    from pipeline.tune import tuned_file

    path = _committed(f"tune/{name}")
    tuned = tuned_file.read(path)
    assert tuned.controller == name.split("_")[0] and tuned.mode == name.split("_")[1][:-5]
    assert set(tuned.values) <= set(tuned.overrides)
    again = tmp_path / name
    tuned_file.write(again, tuned)
    # written values are already at the written precision: rounding them again changes nothing
    assert again.read_text() == path.read_text()
    assert tuned_file.read(again) == tuned


# ---- a set of trials' summary

def test_committed_trial_summaries_read_and_write_back_byte_for_byte(tmp_path):
    from pipeline.rig import trial_summary

    paths = sorted((PROCESSED / "trial").glob("*_*.json")) if (PROCESSED / "trial").exists() else []
    paths = [p for p in paths if not p.name.endswith(".progress.json")]
    if not paths:
        pytest.skip("no trial summaries generated (dvc repro)")
    for path in paths:
        s = trial_summary.read(path)
        assert s.virtual and s.controller in path.stem and len(s.repeats) == s.summary["iae"]["n"]
        again = tmp_path / path.name
        trial_summary.write(again, s)
        assert again.read_text() == path.read_text(), path
        assert trial_summary.read(again) == s


def test_trial_summary_with_an_lqr_design_keeps_it_last_and_its_line_says_the_means(tmp_path):
    from pipeline.rig import trial_summary
    from pipeline.rig.trial_summary import TrialSummary

    metric = {"mean": 1.25, "std": 0.5, "min": 1.0, "max": 1.5, "n": 2}
    s = TrialSummary(controller="lqr", label="t", gains={"k": 1.0}, gains_file=None,
                     source={"port": "sim", "kind": "virtual_rig"}, estimator="fd", allocation="equal_torque",
                     theta0_deg=5.0, firmware_model={}, duration_s=1.0, repeats=[{"iae": 1.0}, {"iae": 1.5}],
                     summary={"iae": metric, "itae": metric, "rms_v_alpha": metric, "rms_v_beta": metric},
                     incomplete_repeats=[], lqr={"K": [1.0, 2.0]})
    path = tmp_path / "t_lqr.json"
    trial_summary.write(path, s)
    assert list(json.loads(path.read_text()))[-1] == "lqr"
    assert trial_summary.read(path) == s
    assert trial_summary.summary_line(s, path) == (
        f"lqr (t): IAE 1.250 +- 0.500 deg s, ITAE 1.250 +- 0.500 deg s^2, RMS V 1.25/1.25 V over 2 repeats -> {path}")
    without = dataclasses.replace(s, lqr=None)
    trial_summary.write(path, without)
    assert "lqr" not in json.loads(path.read_text()) and trial_summary.read(path) == without
    path.write_text('{"controller": "pd"}')
    with pytest.raises(UserError, match=r"t_lqr\.json: not a trial result \(field 'label' missing\)"):
        trial_summary.read(path)


# ---- the friction and motor fits

@pytest.mark.parametrize("name", ["friction", "motor"])
def test_committed_fits_read_and_write_back_byte_for_byte(tmp_path, name):
    from pipeline.identify import fit_results

    path = _committed(f"{name}.json")
    fit = (fit_results.read_friction if name == "friction" else fit_results.read_motor)(path)
    doc = json.loads(path.read_text())
    assert fit.to_dict() == doc and list(fit) == list(doc)     # the file's keys, in its order
    assert fit["verdict"] == fit.verdict and fit.get("no such key", 1.5) == 1.5
    again = tmp_path / f"{name}.json"
    fit_results.write(again, fit)
    assert again.read_text() == path.read_text()


def test_keys_a_friction_fit_holds_only_sometimes_come_back_where_they_were(tmp_path):
    from pipeline.identify import fit_results

    fit = fit_results.read_friction(_committed("friction.json"))
    bounded = dataclasses.replace(fit, at_bounds=["Cc"], upper={"Cc": 0.002}, adc_noise_from=None,
                                  validation=[{"file": "x.csv"}], params_file="p.yaml")
    keys = list(bounded.to_dict())
    assert keys[keys.index("at_bounds") + 1] == "Cc_upper" and "adc_noise_from" not in keys
    assert keys[-2:] == ["validation", "params_file"] or keys[-3:-1] == ["validation", "params_file"]
    path = tmp_path / "f.json"
    fit_results.write(path, bounded)
    assert fit_results.read_friction(path) == bounded


def test_keys_a_motor_fit_holds_only_sometimes_come_back_where_they_were(tmp_path):
    from pipeline.identify import fit_results

    fit = fit_results.read_motor(_committed("motor.json"))
    measured = dataclasses.replace(
        fit, model="electrical", extra=("tau_e_ratio", 0.05, None), V0=0.3, V0_stderr=0.01,
        from_measured_Ra={"Ra": 2.0}, Kt_stderr=0.001, Ra_assumption="measured", Ra_stderr=None,
        Kt_assumption=None, Kv_assumption="Kv = Kt in SI units")
    doc = measured.to_dict()
    assert doc["tau_e_ratio"] == 0.05 and doc["tau_e_ratio_stderr"] is None     # None at its bound, never 0
    assert "Ra_stderr" not in doc and doc["Ra_assumption"] == "measured"
    path = tmp_path / "m.json"
    fit_results.write(path, measured)
    back = fit_results.read_motor(path)
    # Kt now has a stderr beside it: written to that stderr's last digit (pipeline.precision.rounded)
    assert back.Kt == pytest.approx(measured.Kt, abs=measured.Kt_stderr) and back.Kt != measured.Kt
    assert dataclasses.replace(back, Kt=measured.Kt) == measured


# ---- files that are not the result asked for: one line naming the file and what is missing

def _reader(name):
    from pipeline.identify import fit_results
    from pipeline.rig import trial_summary
    from pipeline.tune import tuned_file

    return {"gains": gains_io.read, "tune": tuned_file.read, "trial": trial_summary.read,
            "friction": fit_results.read_friction, "motor": fit_results.read_motor}[name]


@pytest.mark.parametrize("reader, text, message", [
    ("gains", '{"kind": "model", "ts": 0.002}', r"not estimator gains \(field 'friction' missing\)"),
    ("gains", "{", r"cannot read estimator gains"),
    ("tune", "values: {control.pd.kp: 1.0}\noverrides: {control.pd.kp: 1.0}\n",
     r"not the output of `rwp tune` \(field 'controller' missing\)"),
    ("tune", "values: {control.pd.kp: 1.0}\n", r"no `overrides` mapping"),
    ("trial", '{"controller": "pd"}', r"not a trial result \(field 'label' missing\)"),
    ("friction", '{"model": "vc"}', r"not a friction fit \(field 'verdict' missing\)"),
    ("motor", "[1, 2]", r"not a motor fit \(not a JSON object\)"),
])
def test_a_file_that_is_not_the_result_is_one_line_naming_it(tmp_path, reader, text, message):
    path = tmp_path / "x.file"
    path.write_text(text)
    with pytest.raises(UserError, match=r"^" + str(path).replace(".", r"\.") + ": " + message):
        _reader(reader)(path)

