"""The motor fit's checks return typed findings (pipeline/identify/motor_findings.py), not sentences:
the words come from one place (motor_words), and a fit's words are its findings'."""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path

import pytest

from pipeline.api import Fit
from pipeline.identify import motor_ceiling, motor_fit, motor_prep
from pipeline.identify.fit_results import MotorFit, read_motor, write
from pipeline.identify.motor_findings import FIELDS, NOTE_KINDS, MotorFinding
from pipeline.identify.motor_words import warning_text
from pipeline.sim.synthetic_steps import MotorTruth, synth_motor_step
from pipeline.identify.fit_recordings import from_frame
from pipeline.model.params import Params

CHECKS = (motor_prep, motor_ceiling, motor_fit)


def _sentences_collected(source: str) -> list[int]:
    """The lines of ``source`` where ``x.append/extend/insert(...)`` is given a string or an f-string."""
    hits = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                node.func.attr in ("append", "extend", "insert"):
            if any(isinstance(a, ast.JoinedStr) or (isinstance(a, ast.Constant) and isinstance(a.value, str))
                   for a in node.args):
                hits.append(node.lineno)
    return hits


@pytest.mark.parametrize("module", CHECKS, ids=lambda m: m.__name__.rsplit(".", 1)[1])
def test_the_checks_collect_findings_not_sentences(module):
    source = Path(module.__file__).read_text()
    assert _sentences_collected(source) == []
    assert "warnings.append" not in source and "notes.append" not in source


def test_the_sentence_detector_sees_a_sentence_collected_the_old_way():
    assert _sentences_collected('w = []\nw.append(f"{1}: the speed falls")\nw.append(("a", 1))\n') == [2]


def test_a_finding_is_frozen_and_notes_are_named_kinds():
    f = MotorFinding("dead_zone", "step.csv", {"V0_V": 0.7, "V0_stderr_V": 0.1})
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.kind = "not_converged"  # type: ignore[misc]
    assert not f.is_note and MotorFinding("drag_near_zero", "", {"K_Kv": 1.01}).is_note
    assert NOTE_KINDS <= set(FIELDS)


def test_a_fits_words_are_its_findings_and_the_file_keeps_the_words(tmp_path):
    """A saturating sensor (400 rad/s against K V = 508): the plateau's finding carries the numbers
    the step's record states, its words are the fit's warnings, and the file written and read back
    is the same fit (the findings are the fit's, not the file's)."""
    frame, meta = synth_motor_step(MotorTruth(Ra=1.2, b=6.0e-5), volts=9.0, rate_hz=25.0, duration_s=40.0,
                                   seed=0, noise_rad_s=1.0, saturate_rad_s=400.0)
    out = motor_fit.fit_motor([from_frame(frame, meta, "step_9V.csv")], Params(), 2)
    assert isinstance(out, MotorFit) and out.findings
    assert all(isinstance(f, MotorFinding) for f in out.findings)
    saturates = [f for f in out.findings if f.kind == "sensor_saturates"]
    assert len(saturates) == 1 and saturates[0].values["plateau_rad_s"] == out.steps[0]["plateau_rad_s"]
    assert out.warnings == [warning_text(f) for f in out.findings if not f.is_note]
    assert out.notes == [warning_text(f) for f in out.findings if f.is_note]
    assert out.verdict == "misfit" and out.verdict_reason == out.warnings[0]
    assert out.steps[0]["warnings"] == [warning_text(saturates[0])]
    path = tmp_path / "motor.json"
    write(path, out)
    assert "findings" not in json.loads(path.read_text())
    back = read_motor(path)
    assert back.findings == () and back.warnings == json.loads(json.dumps(out.warnings))
    # the API's fit (its values at the written precision) keeps the findings the file cannot hold
    assert Fit("motor", out, []).result.findings == out.findings
