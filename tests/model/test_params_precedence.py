"""One parameter schema, one override function, one precedence for every command:
package defaults < params.yaml < identified values (--friction, --motor) < override
files (--overrides) < --set. Each test uses three different values of one parameter
(friction.Cv), so it fails if any two sources were applied in the wrong order.

Named for pipeline/model/params.py (the overrides); the layers are composed by
pipeline/stages/common.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from pipeline.stages import common
from pipeline.cli import main
from pipeline.errors import UserError
from pipeline.model.params import Params, load_params, params_from_dict, read_yaml
from tests import inprocess
from tests.paths import ROOT

PARAMS = ROOT / "params.yaml"
CV_FIT, CV_FILE, CV_SET = 0.0050, 0.0077, 0.0091     # identified < override file < --set


@pytest.fixture()
def sources(tmp_path: Path) -> dict[str, Path]:
    fit = tmp_path / "friction.json"
    fit.write_text(json.dumps({"Cv": CV_FIT, "Cc": 0.0102, "Cv_stderr": 1e-4, "Cc_stderr": 2e-4}))
    over = tmp_path / "over.json"
    over.write_text(json.dumps({"overrides": {"friction.Cv": CV_FILE}}))
    return {"friction": fit, "overrides": over}


def test_schema_defaults_are_the_packaged_defaults():
    """Defaults are defined once: the schema's equal pipeline/defaults.yaml (and so params.yaml)."""
    packaged = read_yaml(common.PACKAGED_DEFAULTS)
    assert Params().to_file_dict() == packaged
    assert params_from_dict({}) == params_from_dict(packaged)


def test_the_disagreeing_defaults_are_params_yamls():
    p = Params()
    assert p.tune.weights.rms_v == 0.1
    assert p.rig.step.duration_s == 40.0
    assert p.virtual_rig.pulses_per_rev == 16
    from pipeline.vrig.bench import spec_of

    assert spec_of(params_from_dict({})).pulses_per_rev == 16


def test_one_hidden_truth_serves_the_virtual_rig_and_synth():
    p = load_params(PARAMS)
    truth = p.truth()
    assert truth.motor.b == p.virtual_rig.truth.motor.b == 7.0e-5
    assert truth.friction.Cv == 0.0042 and truth.plant.mp == 0.17
    assert truth.motor.Ra == p.motor.Ra          # no Ra difference: the nominal motor's
    # `truth: {}` is the nominal rig; a --set changes one difference and keeps the others
    assert params_from_dict({"virtual_rig": {"truth": {}}}).truth().friction == p.friction
    q = load_params(PARAMS, ["virtual_rig.truth.friction.Cv=0.006"]).truth()
    assert q.friction.Cv == 0.006 and q.friction.Cc == 0.0085 and q.plant.mp == 0.17


@pytest.mark.parametrize("text,message", [
    ("control: {smc: {eta: x}}", "bad.yaml: control.smc.eta = 'x': must be a number"),
    ("control: {smc: {etta: 1}}", "bad.yaml: control.smc.etta: unknown parameter"),
    ("tune: {weights: {rms_v: -1}}", "bad.yaml: tune.weights.rms_v = -1: must be zero or positive"),
    ("rig: {engine: avr}", "bad.yaml: rig.engine = 'avr': must be one of python, firmware"),
    ("virtual_rig: {truth: {motor: {Rb: 1}}}", "bad.yaml: virtual_rig.truth.motor.Rb: unknown parameter"),
])
def test_a_wrong_key_or_type_is_one_line_naming_file_and_field(tmp_path, text, message):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(UserError) as exc:
        load_params(bad)
    assert str(exc.value).replace(str(tmp_path) + "/", "").startswith(message)


def test_numbers_in_every_yaml_12_and_json_form(tmp_path, sources):
    p = load_params(PARAMS, ["plant.m2=1e-6", "estimate.accel_psd=1e-08"])
    assert p.plant.m2 == 1e-6 and p.estimate.accel_psd == 1e-8
    over = tmp_path / "est.json"
    over.write_text('{"overrides": {"estimate.accel_psd": 1e-08}}')
    assert common.compose_params(PARAMS, override_files=[over]).params.estimate.accel_psd == 1e-8


def test_compose_applies_the_sources_in_one_order(sources):
    fit, over = sources["friction"], sources["overrides"]
    assert common.compose_params(PARAMS).params.friction.Cv == load_params(PARAMS).friction.Cv
    assert common.compose_params(PARAMS, friction=fit).params.friction.Cv == CV_FIT
    assert common.compose_params(PARAMS, friction=fit, override_files=[over]).params.friction.Cv == CV_FILE
    c = common.compose_params(PARAMS, friction=fit, override_files=[over], sets=[f"friction.Cv={CV_SET}"],
                               options={"friction.Cv": 0.001})
    assert c.params.friction.Cv == CV_SET
    assert c.params.friction.Cc == 0.0102                     # the fit's, nothing overrode it
    won = c.provenance["set"]["friction.Cv"]
    assert won["value"] == CV_SET and won["won"] is True
    assert won["over"] == [str(fit), str(over), "command-line option"]
    assert [a["source"] for a in c.provenance["applied"]] == [
        "params file", "identified", "override file", "command-line options", "--set"]


def test_set_beats_an_override_file_and_the_friction_fit_in_simulate(sources, capsys):
    base = ["simulate", "--params", str(PARAMS), "--duration", "0.05", "--json",
            "--friction", str(sources["friction"]), "--overrides", str(sources["overrides"])]
    assert main(base) == 0
    assert json.loads(capsys.readouterr().out)["config"]["params"]["friction"]["Cv"] == CV_FILE
    assert main(base + ["--set", f"friction.Cv={CV_SET}"]) == 0
    config = json.loads(capsys.readouterr().out)["config"]
    assert config["params"]["friction"]["Cv"] == CV_SET
    assert config["parameters"]["set"]["friction.Cv"]["value"] == CV_SET


def test_set_beats_an_override_file_and_the_friction_fit_in_tune(tmp_path, sources):
    out = tmp_path / "gains.yaml"
    assert main(["tune", "--controller", "pd", "--mode", "paper", "--params", str(PARAMS),
                 "--friction", str(sources["friction"]), "--overrides", str(sources["overrides"]),
                 "--budget", "1", "--draws", "2", "--out", str(out), "--set", f"friction.Cv={CV_SET}",
                 "--set", "tune.popsize=3", "--set", "sim.duration=0.2"]) == 0
    prov = yaml.safe_load(out.read_text())["provenance"]
    assert prov["design_model"]["friction"]["Cv"] == CV_SET
    assert prov["parameters"]["set"]["friction.Cv"]["over"] == [str(sources["friction"]),
                                                                 str(sources["overrides"])]


def test_set_beats_an_override_file_and_the_friction_fit_in_trial(tmp_path, sources):
    cmd = ["trial", "--controller", "pd", "--repeats", "1", "--duration", "0.2", "--params", str(PARAMS),
           "--raw-dir", str(tmp_path / "raw"), "--processed-dir", str(tmp_path / "proc"), "--no-progress",
           "--label", "t", "--friction", str(sources["friction"]), "--overrides", str(sources["overrides"]),
           "--set", f"friction.Cv={CV_SET}"]
    out = inprocess.rwp(*cmd, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    model = json.loads((tmp_path / "proc" / "t_pd.json").read_text())["firmware_model"]
    assert model["model"]["friction"]["Cv"] == CV_SET
    assert model["parameters"]["set"]["friction.Cv"]["won"] is True


def test_a_bad_override_is_one_line_naming_its_source(tmp_path):
    over = tmp_path / "over.json"
    over.write_text('{"overrides": {"friction.Cvv": 0.1}}')
    with pytest.raises(UserError, match=rf"^{over}: friction.Cvv: unknown parameter \(known: Cc, Cq, Cv\)"):
        common.compose_params(PARAMS, override_files=[over])
    over.write_text('{"overrides": {"friction.Cv": "high"}}')
    with pytest.raises(UserError, match=rf"^{over}: friction.Cv = 'high': must be a number"):
        common.compose_params(PARAMS, override_files=[over])
    with pytest.raises(UserError, match=r"^--set: friction.Cv = -1: must be zero or positive"):
        common.compose_params(PARAMS, sets=["friction.Cv=-1"])


def test_synth_simulates_the_virtual_rigs_hidden_truth(tmp_path):
    """One hidden truth: `rwp synth` records what virtual_rig.truth says (a --set on it reaches the recordings)."""
    out = tmp_path / "raw"
    assert main(["synth", "--out-dir", str(out), "--params", str(PARAMS),
                 "--set", "synth.drops.theta0_deg=[90]", "--set", "synth.drops.duration_s=2",
                 "--set", "synth.steps.volts=[6]", "--set", "synth.steps.duration_s=3",
                 "--set", "virtual_rig.truth.motor.b=8e-5"]) == 0
    drop = json.loads((out / "drop_1.meta.json").read_text())["truth"]
    step = json.loads((out / "step_1.meta.json").read_text())["truth"]
    truth = load_params(PARAMS).truth()
    assert (drop["Cv"], drop["Cc"]) == (truth.friction.Cv, truth.friction.Cc)
    assert step["b"] == 8e-5 and step["Ra"] == truth.motor.Ra
