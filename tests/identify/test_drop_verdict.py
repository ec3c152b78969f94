"""The friction fit's verdict as values (pipeline/identify/drop_verdict.py): each cause reached from
its numbers, in its order, with no words in it (those are drop_words')."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from pipeline.identify import drop_verdict
from pipeline.identify.drop_faults import Finding
from pipeline.identify.drop_verdict import CAUSES, MISFIT_FLOOR_RATIO, FrictionVerdict, judge

FLOOR = math.radians(0.4)    # the sensor's floor the residuals are judged against [rad]


def _structure(structured: bool = False) -> dict:
    return {"structured": structured, "pattern_deg": 0.12, "p_value": 1e-4 if structured else 0.61,
            "half_swings": 9}


def _inputs(model="vc", rmse_deg=0.36, drag=False, structured=False):
    """A chosen candidate, both candidates assessed (vcq's Cq z = 10 when drag shows, else 1), compared."""
    fit = SimpleNamespace(model=model, rmse=math.radians(rmse_deg))
    cq_se = 2e-5 if drag else 2e-4
    assessed = {"vc": {"structure": _structure(structured), "rmse": math.radians(rmse_deg),
                       "vals": {"Cq": 0.0}, "se": {"Cq": 0.0}},
                "vcq": {"structure": _structure(structured), "rmse": math.radians(0.3),
                        "vals": {"Cq": 2e-4}, "se": {"Cq": cq_se}}}
    comparison = {"delta_bic_vcq_minus_vc": -40.0 if drag else 3.0}
    return fit, assessed, comparison


PUSH = Finding("hand_push", 0.05, estimate_stderr=0.002, z=25.0, drop=0, at_s=1.0,
               evidence={"by": "release angle"})


def test_a_clean_fit_within_its_floor_is_good_with_its_numbers():
    v = judge(*_inputs(), FLOOR, [])
    assert (v.verdict, v.cause, v.model) == ("good", "within_floor", "vc")
    assert v.floor_ratio == pytest.approx(0.36 / 0.4) and (v.p_value, v.half_swings) == (0.61, 9)
    assert v.drag is None and v.findings == ()


def test_the_causes_are_tried_in_their_order():
    """Drag beats a fault, a fault beats a structured residual, which beats a residual far above the floor."""
    far = 1.01 * MISFIT_FLOOR_RATIO * 0.4
    assert judge(*_inputs(drag=True, structured=True, rmse_deg=far), FLOOR, [PUSH]).cause == "friction_model"
    assert judge(*_inputs(structured=True, rmse_deg=far), FLOOR, [PUSH]).cause == "fault"
    assert judge(*_inputs(structured=True, rmse_deg=far), FLOOR, []).cause == "structured_residual"
    assert judge(*_inputs(rmse_deg=far), FLOOR, []).cause == "far_above_floor"
    assert judge(*_inputs(rmse_deg=0.99 * MISFIT_FLOOR_RATIO * 0.4), FLOOR, []).cause == "within_floor"


def test_drag_counts_only_against_a_fitted_vc_and_carries_its_evidence():
    v = judge(*_inputs(drag=True), FLOOR, [])
    assert v.verdict == "misfit" and v.drag is not None
    assert v.drag.delta_bic == -40.0 and v.drag.cq_z == pytest.approx(10.0)
    assert v.drag.rmse_rad == pytest.approx(math.radians(0.3))
    assert judge(*_inputs(model="vcq", drag=True), FLOOR, []).cause == "within_floor"


def test_a_fault_that_is_a_note_leaves_the_verdict_good():
    handled = dataclasses.replace(PUSH, biases_fit=False)
    v = judge(*_inputs(), FLOOR, [handled])
    assert v.verdict == "good" and v.findings == (handled,) and v.biasing == ()


def test_a_cause_it_does_not_know_is_refused():
    with pytest.raises(ValueError, match="gremlins"):
        FrictionVerdict("misfit", "gremlins", "vc", 0.0, 0.0, 0.0, 1.0, 0, ())
    assert CAUSES[-1] == "within_floor"


def test_the_decision_builds_no_sentence():
    """No f-string and no string with a space in the code of judge or its drag test (their docstrings
    aside): the words are drop_words'."""
    tree = ast.parse(Path(drop_verdict.__file__).read_text())
    bodies = [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name in ("judge", "_drag_shows")]
    assert len(bodies) == 2
    for body in bodies:
        code = body.body[1:] if ast.get_docstring(body) else body.body
        for node in (n for statement in code for n in ast.walk(statement)):
            assert not isinstance(node, ast.JoinedStr), (body.name, node.lineno)
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert " " not in node.value, (body.name, node.value)
