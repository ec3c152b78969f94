"""CI's number check (.ci/compare_numbers.py): every number against the committed one, within the
tolerance table; it passes a rounding-boundary flip of the last written digit and fails a change."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
import yaml

from tests.paths import ROOT

SCRIPT = ROOT / ".ci" / "compare_numbers.py"
TABLE = ROOT / ".ci" / "number_tolerances.yaml"

METRICS = {"simulation": {"tuned": {"smc": {"iae": 3.0469687, "itae": 11.338984, "fell": False}}},
           "identification": {"K": {"identified": 55.311279, "stderr": 0.006472}},
           "errata": {"lagrange": {"momentum_drift_rel": 1.8259163e-16}}}
TUNED = {"controller": "smc", "values": {"control.smc.eta": 7.85, "control.smc.delta": 0.0122},
         "equally_good": {"control.smc.eta": [6.0, 40.0], "control.smc.delta": [0.01, 0.02]},
         "cost": {"tuned": {"cost": 82.09}}, "search": {"seconds": 12.3}}


@pytest.fixture
def repo(tmp_path):
    if shutil.which("git") is None:
        pytest.skip("no git")
    (tmp_path / "reports").mkdir()
    (tmp_path / "data" / "processed" / "tune").mkdir(parents=True)
    (tmp_path / "reports" / "metrics.json").write_text(json.dumps(METRICS))
    (tmp_path / "data" / "processed" / "tune" / "smc_tuned.yaml").write_text(yaml.safe_dump(TUNED))
    for cmd in (["init", "-q"], ["add", "."], ["-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x"]):
        subprocess.run(["git", *cmd], cwd=tmp_path, check=True)
    return tmp_path


def _run(repo, metrics=None, tuned=None):
    if metrics is not None:
        (repo / "reports" / "metrics.json").write_text(json.dumps(metrics))
    if tuned is not None:
        (repo / "data" / "processed" / "tune" / "smc_tuned.yaml").write_text(yaml.safe_dump(tuned))
    return subprocess.run([sys.executable, str(SCRIPT), "--table", str(TABLE)], cwd=repo, capture_output=True,
                          text=True, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


def _changed(path, value, base=METRICS):
    out = json.loads(json.dumps(base))
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def test_the_committed_numbers_pass(repo):
    r = _run(repo)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 not" in r.stdout


def test_a_change_in_the_sixth_digit_fails_and_names_the_number(repo):
    r = _run(repo, _changed(("simulation", "tuned", "smc", "iae"), 3.0469787))     # 3.3e-6 relative
    assert r.returncode == 1
    assert "reports/metrics.json: simulation.tuned.smc.iae = 3.0469787, committed 3.0469687" in r.stdout


def test_one_unit_of_the_last_written_digit_passes_and_two_of_a_statistic_fail(repo):
    # the 8th digit of a value: inside 1e-6 anyway; the 4th of a standard error: its written precision
    assert _run(repo, _changed(("simulation", "tuned", "smc", "itae"), 11.338985)).returncode == 0
    assert _run(repo, _changed(("identification", "K", "stderr"), 0.006473)).returncode == 0
    assert _run(repo, _changed(("identification", "K", "stderr"), 0.006474)).returncode == 1


def test_noise_around_zero_passes_a_number_that_appears_or_goes_fails(repo):
    assert _run(repo, _changed(("errata", "lagrange", "momentum_drift_rel"), 3.1e-16)).returncode == 0
    gone = json.loads(json.dumps(METRICS))
    del gone["simulation"]["tuned"]["smc"]["itae"]
    r = _run(repo, gone)
    assert r.returncode == 1 and "simulation.tuned.smc.itae is gone" in r.stdout


def test_tuned_gains_pass_inside_the_committed_equally_good_range_or_within_5_percent(repo):
    inside = {**TUNED, "values": {"control.smc.eta": 30.0, "control.smc.delta": 0.0122}}
    near = {**TUNED, "values": {"control.smc.eta": 7.85, "control.smc.delta": 0.0125}}     # 2.5 %
    outside = {**TUNED, "values": {"control.smc.eta": 7.85, "control.smc.delta": 0.03}}
    slower = {**TUNED, "search": {"seconds": 99.0}}
    assert _run(repo, tuned=inside).returncode == 0
    assert _run(repo, tuned=near).returncode == 0
    assert _run(repo, tuned=slower).returncode == 0
    r = _run(repo, tuned=outside)
    assert r.returncode == 1 and "outside the committed equally-good range" in r.stdout
    assert _run(repo, tuned={**TUNED, "cost": {"tuned": {"cost": 84.0}}}).returncode == 1      # 2.3 % > 1 %
