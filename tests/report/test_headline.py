"""The headline metrics: the few numbers DVC shows (``reports/headline.json``), from the report's own."""

from __future__ import annotations

import json
import math

import pytest

from pipeline.report.headline import IDENTIFIED, LAWS, SETS, headline, rms_both
from tests.paths import ROOT


def _trial(iae: float) -> dict:
    return {"iae": iae, "itae": 2 * iae, "rms_v_alpha": 3.0, "rms_v_beta": 4.0, "rms_v_after_recovery": 0.1,
            "iae_std": 0.5, "repeats": 3}


def _leaves(obj) -> list[float]:
    if isinstance(obj, dict):
        return [x for v in obj.values() for x in _leaves(v)]
    return [obj]


def test_per_law_and_set_four_indices_and_each_identified_value_with_its_stderr():
    trial_m = {s: {law: _trial(1.0 + i) for i, law in enumerate(LAWS)} for s in SETS}
    rows = [{"parameter": p, "identified": 0.1 * (i + 1), "stderr": 0.001} for i, p in enumerate(IDENTIFIED)]
    rows.append({"parameter": "dead time", "identified": 1e-4, "stderr": 1e-3})     # not a headline
    out = headline(trial_m, rows)
    assert set(out) == {"trial", "identified"}
    assert out["trial"]["tuned"]["pd"] == {"iae": 2.0, "itae": 4.0, "rms_v": math.sqrt(12.5),
                                           "rms_v_after_recovery": 0.1}
    assert out["identified"]["Ra"] == pytest.approx(0.6) and out["identified"]["Ra_stderr"] == 0.001
    assert len(_leaves(out)) == 2 * 3 * 4 + 2 * len(IDENTIFIED) == 38


def test_the_rms_voltage_is_over_both_motors():
    assert rms_both({"rms_v_alpha": 1.0, "rms_v_beta": 1.0}) == 1.0
    assert rms_both({"rms_v_alpha": 0.0, "rms_v_beta": 2.0}) == pytest.approx(math.sqrt(2.0))


def test_what_a_run_has_not_got_is_left_out_not_filled_in():
    assert headline({}, None) == {}
    out = headline({"tuned": {"smc": _trial(1.0)}}, [{"parameter": "Cv", "identified": None, "stderr": None}])
    assert out == {"trial": {"tuned": {"smc": {"iae": 1.0, "itae": 2.0, "rms_v": math.sqrt(12.5),
                                                "rms_v_after_recovery": 0.1}}}}


def test_the_committed_headline_fits_a_terminal():
    path = ROOT / "reports" / "headline.json"
    if not path.exists():
        pytest.skip("reports/headline.json not made yet (dvc repro report)")
    numbers = _leaves(json.loads(path.read_text()))
    assert 0 < len(numbers) <= 40 and all(isinstance(x, (int, float)) for x in numbers)
