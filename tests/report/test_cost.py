"""The tuning cost as the report prints it: every printed J recomputes from the printed terms and
weights, and a term the report cannot define is refused (pipeline/report/cost.py)."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from pipeline.errors import UserError
from pipeline.report import cost, inference_md
from pipeline.report.loaders import load_tunes
from tests.paths import ROOT

TUNE = ROOT / "data" / "processed" / "tune"


def _md_rows(path: Path) -> list[dict[str, str]]:
    rows = [ln.strip().strip("|").split("|") for ln in path.read_text().splitlines() if ln.startswith("|")]
    head = [c.strip() for c in rows[0]]
    return [dict(zip(head, (c.strip() for c in r))) for r in rows[2:]]


def _half_unit(printed: str) -> float:
    """Half a unit of the last digit a number is printed with ('0.0057' -> 5e-5, '2.344e-06' -> 5e-10)."""
    mant, _, exp = printed.lower().partition("e")
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (-decimals + (int(exp) if exp else 0))


@pytest.fixture(scope="module")
def tunes():
    if not all((TUNE / f"{law}_{mode}.yaml").exists() for law in ("smc", "pd", "pid") for mode in ("paper", "tuned")):
        pytest.skip("tune outputs missing: run `dvc repro` first")
    return load_tunes(TUNE)


def test_every_printed_cost_recomputes_from_its_printed_terms(tunes, tmp_path):
    formula, md = inference_md.cost_section(tunes, tmp_path)
    terms = {r["term"]: r for r in _md_rows(tmp_path / "tuning_cost_terms.md")}
    rows = _md_rows(tmp_path / "tuning_costs.md")
    assert len(rows) == 9        # six tunes: per law the paper gains raw and with the tuned estimator, the retuned
    for r in rows:
        got, slack = 0.0, _half_unit(r["J [deg s²]"])
        for name, *_ in cost.TERMS:
            assert terms[name]["unit"] not in ("", "?") and terms[name]["definition"], f"{name}: undefined"
            w, x = float(terms[name]["weight"]), float(r[name])
            got += cost.contribution(name, x, w)
            slack += abs(w) * _half_unit(r[name])        # each term printed to its last digit
        assert got == pytest.approx(float(r["J [deg s²]"]), abs=slack), (r["Controller"], r["gains"])
    assert formula.startswith("J = ") and all(name in formula for name, *_ in cost.TERMS)


def test_a_term_the_report_cannot_define_is_refused(tunes):
    res = copy.deepcopy(tunes["tuned"]["smc"])
    cost.check(res, "smc_tuned.yaml")                    # as the tuner wrote it: accepted
    extra = copy.deepcopy(res)
    extra["cost"]["tuned"]["overshoot_mean"] = 1.0
    with pytest.raises(UserError, match="cost.tuned.overshoot_mean: a cost term the report does not define"):
        cost.check(extra, "smc_tuned.yaml")
    hidden = copy.deepcopy(res)                          # a term folded into J but not written beside it
    hidden["cost"]["tuned"]["cost"] += 5.0
    with pytest.raises(UserError, match="its terms give"):
        cost.check(hidden, "smc_tuned.yaml")
    weight = copy.deepcopy(res)
    weight["weights"]["overshoot"] = 2.0
    with pytest.raises(UserError, match="weights.overshoot"):
        cost.check(weight, "smc_tuned.yaml")
