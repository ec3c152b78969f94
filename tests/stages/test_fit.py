"""``rwp fit friction|motor`` and ``rwp synth`` end to end, and every bad input.

Each bad input must give one line naming the file and the problem, exit
status 2, and no output file.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.identify import cases
from pipeline.cli import main
from pipeline.sim.synthetic import synth_drop, synth_step
from tests.paths import ROOT

PARAMS = str(ROOT / "params.yaml")


def _drop_csv(path: Path, **kw) -> Path:
    frame, _ = synth_drop(cases.truth_params(3.0, 0.3), seed=11, **{"duration_s": 20.0, **kw})
    frame.to_csv(path, index=False)
    return path


def _step_csv(path: Path, frame: pd.DataFrame | None = None) -> Path:
    if frame is None:
        frame, _ = synth_step(cases.motor_truth_params(), wheel=2, noise_rad_s=2.0, seed=3)
    frame.to_csv(path, index=False)
    return path


def _run(argv: list[str], capsys) -> tuple[int, str]:
    rc = main(argv + ["--params", PARAMS])
    return rc, capsys.readouterr().err


def _assert_one_line_error(rc: int, err: str, *must_contain: str) -> None:
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rwp: error: "), err
    for text in must_contain:
        assert text in lines[0], (text, lines[0])


@pytest.fixture
def good_drop(tmp_path):
    return _drop_csv(tmp_path / "good.csv")


def _bad_drops(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    t = np.arange(2000) / 500.0
    theta = np.full(t.size, math.pi)
    good, _ = synth_drop(cases.truth_params(3.0, 0.3), duration_s=20.0, seed=5)
    bad = {}

    def write(name: str, frame: pd.DataFrame, problem: str) -> None:
        path = tmp_path / f"{name}.csv"
        frame.to_csv(path, index=False)
        bad[name] = (path, problem)

    write("missing_column", pd.DataFrame({"t_s": t}), "missing column theta_rad")
    write("old_layout", pd.DataFrame({"t": t, "theta": theta}), "column 't' is not in the recording schema")
    write("other_unit", pd.DataFrame({"t_s": t, "theta_deg": theta}), "theta is recorded as 'theta_rad' [rad]")
    nan = good.copy()
    nan.loc[1234, "theta_rad"] = np.nan
    write("nan", nan, "NaN")
    back = good.copy()
    back.loc[500, "t_s"] = back.loc[499, "t_s"]
    write("time_not_increasing", back, "time not increasing")
    write("too_few", good.iloc[:40], "too few")
    write("never_moves", pd.DataFrame({"t_s": t, "theta_rad": theta}), "never moves")
    write("under_two_swings", good.iloc[:1500], "full swings")   # 3 s: one swing, still moving
    bad["no_such_file"] = (tmp_path / "absent.csv", "no such file")
    return bad


@pytest.mark.parametrize("name", ["missing_column", "old_layout", "other_unit", "nan", "time_not_increasing", "too_few", "never_moves",
                                  "under_two_swings", "no_such_file"])
def test_bad_drop_is_one_line_error_and_no_output(name, tmp_path, capsys, good_drop):
    path, problem = _bad_drops(tmp_path)[name]
    out = tmp_path / "friction.json"
    rc, err = _run(["fit", "friction", str(good_drop), str(path), "--out", str(out),
                    "--figures", str(tmp_path / "fig")], capsys)
    _assert_one_line_error(rc, err, path.name, problem)
    assert not out.exists() and not (tmp_path / "fig").exists()


def test_fit_that_does_not_converge_is_an_error(tmp_path, capsys, good_drop):
    out = tmp_path / "friction.json"
    rc, err = _run(["fit", "friction", str(good_drop), "--out", str(out),
                    "--set", "identify.friction.max_nfev=3"], capsys)
    _assert_one_line_error(rc, err, good_drop.name, "did not converge")
    assert not out.exists()


def test_step_with_no_response_is_an_error(tmp_path, capsys):
    frame, _ = synth_step(cases.motor_truth_params(), wheel=2, noise_rad_s=2.0, seed=3)
    frame["omega_rad_s"] = np.random.default_rng(0).normal(0.0, 2.0, len(frame))
    path = _step_csv(tmp_path / "dead_motor.csv", frame)
    out = tmp_path / "motor.json"
    rc, err = _run(["fit", "motor", str(path), "--wheel", "2", "--out", str(out)], capsys)
    _assert_one_line_error(rc, err, "dead_motor.csv", "does not respond")
    assert not out.exists()


def test_step_without_voltage_change_is_an_error(tmp_path, capsys):
    frame, _ = synth_step(cases.motor_truth_params(), wheel=2, seed=3)
    frame["voltage_V"] = 6.0
    path = _step_csv(tmp_path / "flat.csv", frame)
    rc, err = _run(["fit", "motor", str(path), "--wheel", "2", "--out", str(tmp_path / "m.json")], capsys)
    _assert_one_line_error(rc, err, "flat.csv", "voltage never changes")


def test_step_missing_column_is_an_error(tmp_path, capsys):
    frame, _ = synth_step(cases.motor_truth_params(), wheel=2, seed=3)
    path = _step_csv(tmp_path / "nospeed.csv", frame.drop(columns=["omega_rad_s"]))
    rc, err = _run(["fit", "motor", str(path), "--wheel", "2", "--out", str(tmp_path / "m.json")], capsys)
    _assert_one_line_error(rc, err, "nospeed.csv", "missing column omega_rad_s")


def test_motor_needs_a_wheel(tmp_path, capsys):
    path = _step_csv(tmp_path / "s.csv")
    rc, err = _run(["fit", "motor", str(path), "--out", str(tmp_path / "m.json")], capsys)
    _assert_one_line_error(rc, err, "s.csv", "--wheel")


# 7.5 s of CPU (three 25-s drops and two steps synthesized, then both fits with their figures): the
# slow tier (CI runs it); tests/test_identify_pipeline.py fits the same synth recordings in the default tier
@pytest.mark.slow
def test_synth_then_fit_end_to_end(tmp_path, capsys):
    """The stage as dvc runs it: recordings from params.yaml synth:, both fits, figures, provenance."""
    raw = tmp_path / "raw"
    assert main(["synth", "--out-dir", str(raw), "--params", PARAMS]) == 0
    drops = sorted(raw.glob("drop_*.csv"))
    steps = sorted(raw.glob("step_*.csv"))
    assert len(drops) == 3 and len(steps) == 2
    fr, mo, fig = tmp_path / "friction.json", tmp_path / "motor.json", tmp_path / "fig"
    assert main(["fit", "friction", *map(str, drops), "--out", str(fr), "--figures", str(fig),
                 "--params", PARAMS]) == 0
    assert main(["fit", "motor", *map(str, steps), "--out", str(mo), "--figures", str(fig),
                 "--params", PARAMS]) == 0
    f, m = json.loads(fr.read_text()), json.loads(mo.read_text())
    truth = json.loads(drops[0].with_name("drop_1.meta.json").read_text())["truth"]
    # Free wheels with bearing drag b add about 2 b of viscous friction through the rod (docs/model.md section 3).
    assert f["Cv"] == pytest.approx(truth["Cv"], rel=0.05)
    assert f["Cc"] == pytest.approx(truth["Cc"], rel=0.05)
    assert f["wheels"] == "free"
    assert [s["file"] for s in f["sources"]] == [str(p) for p in drops]
    assert m["wheel"] == 2   # from the sidecars
    for key in ("K", "tau", "dead_time", "Kt", "Kv", "Ra", "b"):
        assert key in m
    assert sorted(p.name for p in fig.iterdir()) == sorted(
        [f"drop_fit_{i}.{e}" for i in (1, 2, 3) for e in ("png", "pdf")] + ["step_fit.png", "step_fit.pdf"])


def test_angle_step_from_a_capture_sidecar():
    """The capture stage nests the ADC calibration; the quantum is read from there first."""
    from pipeline.identify.fit_recordings import angle_quantum

    theta = np.linspace(0, 1, 1000)   # not on a grid: the data alone would say 0
    assert angle_quantum(theta, {"calibration": {"rad_per_count": 0.0184}}) == 0.0184
    assert angle_quantum(theta, {"adc_bits": 10, "pot_turns": 3}) == pytest.approx(2 * math.pi * 3 / 1024)
    assert angle_quantum(theta, {}) == 0.0


def test_a_recapture_at_another_time_gives_a_byte_identical_fit(tmp_path, capsys):
    """Only the host's clock differs between two captures of the seeded virtual rig.

    The fit keeps the sidecar's rig, request and calibration but not when the
    capture ran, its frames' host arrival times or the raw files' hashes, so
    its JSON (a DVC dependency of tuning) does not change and nothing
    downstream reruns; the sidecar still has them.
    """
    outs = []
    for i, when in enumerate(("2026-01-01T00:00:00+00:00", "2026-06-30T12:34:56+00:00")):
        folder = tmp_path / str(i)
        folder.mkdir()
        drop = _drop_csv(folder / "drop.csv")
        meta = {"kind": "drop", "rig_id": "VRIG-01", "started_utc": when, "source_sha256": when * 2,
                "source_meta_sha256": when[::-1], "events": [{"event": "END", "tick": 9, "t_host_s": 0.1 * i}]}
        (folder / "drop.meta.json").write_text(json.dumps(meta))
        out = folder / "friction.json"
        assert _run(["fit", "friction", str(drop), "--out", str(out)], capsys)[0] == 0
        outs.append(json.loads(out.read_text()))
    for o in outs:
        o["drops"][0].pop("file"), o["drops"][0].pop("meta_file"), o.pop("sources")   # the folder differs
    assert outs[0] == outs[1]
    meta = outs[0]["drops"][0]["meta"]
    assert meta["rig_id"] == "VRIG-01" and meta["events"] == [{"event": "END", "tick": 9}]
    assert "started_utc" not in meta and "source_sha256" not in meta


def test_the_help_says_what_the_schema_requires(capsys):
    for what, words in (("friction", ("t_s [s]", "theta_rad [rad, 0 = upright, pi = hanging]", "--columns")),
                        ("motor", ("t_s [s]", "voltage_V [V]", "omega_rad_s [rad/s", "--columns"))):
        with pytest.raises(SystemExit):
            main(["fit", what, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        for w in words:
            assert w in text, (what, w)


def test_a_plain_pendulum_given_directly_is_one_hypothesis(tmp_path, capsys):
    """--pendulum G/I I instead of a point mass faked through five plant masses: I compared with that I."""
    path = _drop_csv(tmp_path / "pendulum.csv")
    I = cases.truth_inertia("free")
    out = tmp_path / "f.json"
    rc, _ = _run(["fit", "friction", str(path), "--pendulum", str(cases.TRUTH_PLANT.G / I), str(I),
                  "--out", str(out)], capsys)
    fit = json.loads(out.read_text())
    assert rc == 0 and fit["wheels"] == "none (plain pendulum)" and fit["wheels_verdict"] == "supported"
    assert fit["I"] == pytest.approx(I, rel=0.02)
    assert fit["parameters"]["pendulum"]["I"] == pytest.approx(I, rel=1e-7)      # written at 8 digits
    assert "plain pendulum" in fit["assumptions"]["G_from"]


def test_each_fit_parses_to_its_own_run_and_the_summary_gives_each_value_with_its_stderr():
    from pipeline.stages import fit
    from tests.stages.conftest import parse_with

    assert parse_with(fit, "fit", "friction", "d.csv", "--out", "f.json").func is fit.run_friction
    assert parse_with(fit, "fit", "motor", "s.csv", "--out", "m.json").func is fit.run_motor
    assert parse_with(fit, "synth", "--out-dir", "o").func is fit.run_synth
    assert fit._summary({"Cv": 0.0031234, "Cv_stderr": 0.00012, "Cc": 0.011}, ("Cv", "Cc")) == (
        "Cv = 0.0031234 +- 0.00012, Cc = 0.011")
