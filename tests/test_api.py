"""The Python API (pipeline.api) on the virtual rig: captures as the CLI writes them, the CLI's fits
with their verdicts, a fit in hand and its file giving the same model, escaped HTML."""

from __future__ import annotations

import json
import math

import pytest

from pipeline import api
from pipeline.errors import UserError
from tests.paths import ROOT

PARAMS = ROOT / "params.yaml"
# the fit's stderr is one standard error: a seeded run lands within 3 of them with probability 99.7 %
Z_MAX = 3.0


@pytest.fixture(scope="module")
def captured(tmp_path_factory):
    where = tmp_path_factory.mktemp("api")
    with api.Rig("sim", PARAMS, speed=0, out_root=where / "raw", processed_root=where / "processed") as rig:
        drop = rig.drop(duration_s=20)
        step = rig.step(wheel=2, volts=6.0)
        trial = rig.trial("pd", gains={"kp": 5.0}, duration_s=2)
    return where, drop, step, trial


@pytest.fixture(scope="module")
def fits(captured):
    """The friction and motor fits of the captures, once for the tests that read them (none changes them)."""
    _, drop, step, _ = captured
    return api.fit_friction(drop, PARAMS), api.fit_motor(step, params=PARAMS)   # the wheel from the sidecar


def test_captures_are_written_as_the_cli_writes_them(captured):
    where, drop, step, trial = captured
    for cap, kind in ((drop, "drop"), (step, "step"), (trial, "trial")):
        assert cap.complete and cap.lost == 0 and cap.rejected == 0, cap.summary()
        assert cap.raw_path.parent == where / "raw" / kind and cap.raw_path.exists()
        assert cap.path.parent == where / "processed" / kind and cap.path.exists()
        assert cap.source["kind"] == "virtual_rig"
        meta = json.loads(cap.path.with_suffix(".meta.json").read_text())
        assert meta["kind"] == kind
    # 500 Hz for 20 s: one frame per control period
    assert drop.recording.n == pytest.approx(20 * 500, abs=1)
    # the trial ran the gains given, over the params' others
    request = json.loads(trial.path.with_suffix(".meta.json").read_text())["request"]
    assert request["law"] == "pd" and request["gains"][0] == pytest.approx(5.0), request


def test_a_closed_rig_says_how_to_open_it():
    rig = api.Rig("sim", PARAMS)
    with pytest.raises(UserError, match="with Rig"):
        rig.drop()


def test_the_fits_recover_the_virtual_rigs_truth_and_their_file_gives_the_same_model(fits, tmp_path):
    import yaml

    friction, motor = fits
    assert friction["verdict"] == "good" and motor["verdict"] == "good", (friction.summary(), motor.summary())
    assert motor["wheel"] == 2
    truth = yaml.safe_load(PARAMS.read_text())["virtual_rig"]["truth"]
    # free wheels: the rod's apparent viscous friction carries twice the wheels' bearing drag
    cv_truth = float(truth["friction"]["Cv"]) + 2 * float(truth["motor"]["b"])
    for key, value in (("Cv", cv_truth), ("Cc", float(truth["friction"]["Cc"]))):
        assert abs(friction[key] - value) < Z_MAX * friction[f"{key}_stderr"], (key, friction[key], value)
    # the result in hand is the file's, number for number, so both give one simulation
    f_path, m_path = friction.write(tmp_path / "friction.json"), motor.write(tmp_path / "motor.json")
    assert json.loads(f_path.read_text()) == json.loads(json.dumps(dict(friction)))
    a = api.simulate("smc", PARAMS, friction=friction, motor=motor, theta0_deg=10, sim__duration=2.0)
    b = api.simulate("smc", PARAMS, friction=f_path, motor=m_path, theta0_deg=10, sim__duration=2.0)
    assert a.metrics.iae == b.metrics.iae and a.metrics.rms_v_alpha == b.metrics.rms_v_alpha
    # and the identified values reached the plant: the prior's friction gives another run
    prior = api.simulate("smc", PARAMS, theta0_deg=10, sim__duration=2.0)
    assert prior.metrics.iae != a.metrics.iae


def test_summaries_and_figures(captured, fits):
    import matplotlib.figure

    _, drop, _, _ = captured
    friction, motor = fits
    line = friction.summary()
    assert line.startswith("friction fit, model") and "Cv = " in line and "+-" in line
    figs = friction.plot()
    assert len(figs) == 1 and isinstance(figs[0], matplotlib.figure.Figure)
    assert isinstance(motor.plot(), matplotlib.figure.Figure)
    assert drop.plot().get_ylabel().endswith("[deg]")
    assert math.isfinite(friction.values()["Cv"][0])


def test_html_escapes_what_came_from_files(captured):
    """A verdict names a file: its name is data, escaped in Jupyter's HTML."""
    _, drop, _, _ = captured
    fit = api.Fit("friction", {"Cv": 1.0, "Cv_stderr": 0.1, "verdict": "misfit", "model": "vc",
                               "verdict_reason": "<script>alert(1)</script>.csv: too short"}, [drop.recording])
    page = fit._repr_html_()
    assert "<script>" not in page and "&lt;script&gt;" in page


@pytest.mark.slow
def test_tune_is_the_commands_tuning(fits, tmp_path):
    """api.tune gives what `rwp tune` writes for the same parameters and fits (a small search; two
    tunes, in this process and in the command's: slow)."""
    import subprocess
    import sys

    from pipeline.tune import tuned_file

    friction, motor = fits
    small = dict(tune__draws=4, tune__budget=1, tune__popsize=2, tune__validation__draws=16,
                 tune__validation__replicates=2, tune__validation__shortlist=1)
    ours = api.tune("pd", "paper", PARAMS, friction=friction, motor=motor, **small)
    f, m = friction.write(tmp_path / "f.json"), motor.write(tmp_path / "m.json")
    sets = [a for k, v in small.items() for a in ("--set", f"{k.replace('__', '.')}={v}")]
    out = tmp_path / "pd.yaml"
    r = subprocess.run([sys.executable, "-m", "pipeline", "tune", "--controller", "pd", "--mode", "paper",
                        "--no-progress", "--params", str(PARAMS), "--friction", str(f), "--motor", str(m),
                        *sets, "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    theirs = tuned_file.read(out)
    assert ours.values == theirs.values and ours.cost["tuned"]["cost"] == theirs.cost["tuned"]["cost"]
