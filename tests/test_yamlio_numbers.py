"""Numbers in every YAML 1.2 / JSON form reach the parameters as numbers.

YAML 1.1 (PyYAML's default) reads ``1e-08`` as a string; JSON and Python write
small numbers exactly that way, so a tuned estimator noise in
``estimator.json`` or ``--set plant.m2=1e-6`` would be refused as "not a
number" and the re-fit after a rebuild would stop at the estimator's gains.
"""

from __future__ import annotations

import json

import pytest

from pipeline import yamlio
from pipeline.cli import main
from pipeline.model.params import load_params
from tests.paths import ROOT


@pytest.mark.parametrize("text, value", [
    ("1e-08", 1e-08), ("1e-6", 1e-6), ("1E5", 1e5), ("-2.5e+3", -2500.0), ("1.0e-3", 1e-3),
    (".5", 0.5), ("-.5e3", -500.0), ("3", 3), ("0.031", 0.031),
])
def test_yaml_12_and_json_floats_are_numbers(text, value):
    got = yamlio.load(text)
    assert got == value and type(got) is type(value)


@pytest.mark.parametrize("text", ["1e", "e5", ".", "abc", "1e-08x", "v1.0"])
def test_strings_that_only_look_numeric_stay_strings(text):
    assert isinstance(yamlio.load(text), str)


def test_every_float_python_writes_reads_back_equal():
    # repr and JSON are how the stages write numbers; both must read back bit for bit
    for x in (1e-08, 1e-6, 2.2250738585072014e-308, 6.02e23, 0.1, 1 / 3, -7e-5, 1e16):
        assert yamlio.load(repr(x)) == x
        assert yamlio.load(json.dumps({"v": x}))["v"] == x


def test_set_accepts_an_exponent_without_a_dot():
    p = load_params(ROOT / "params.yaml", ["plant.m2=1e-6", "estimate.accel_psd=1e-08"])
    assert p.plant.m2 == 1e-6 and p.estimate.accel_psd == 1e-08


def test_estimator_gains_accept_a_tuned_noise_written_as_json(tmp_path):
    # the re-fit path: estimate tune writes JSON, estimate gains reads it as an override file
    tuned = tmp_path / "estimator.json"
    tuned.write_text(json.dumps({"overrides": {"estimate.accel_psd": 1e-08}}))
    out = tmp_path / "gains.json"
    code = main(["estimate", "gains", "--params", str(ROOT / "params.yaml"), "--overrides", str(tuned),
                 "--set", "plant.m2=1e-6", "--set", "control.estimator=kalman_model", "--out", str(out)])
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc["override_files"] == [str(tuned)] and "plant.m2=1e-6" in doc["overrides"]


# ---- limits: YAML from a file is data, and may be hostile

def _laughs(levels: int = 9) -> str:
    """The "billion laughs": each level nine aliases of the one before (9**9 = 387 million leaves)."""
    lines = ["  _a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    names = "abcdefghijk"
    for i in range(1, levels):
        lines.append(f"  _{names[i]}: &{names[i]} [" + ", ".join([f"*{names[i - 1]}"] * 9) + "]")
    return "plant:\n" + "\n".join(lines) + f"\n  m1: *{names[levels - 1]}\n"


def test_a_billion_laughs_is_refused_before_anything_is_built(tmp_path, capsys):
    import time

    path = tmp_path / "lol.yaml"
    path.write_text(_laughs())
    t0 = time.process_time()
    assert main(["simulate", "--controller", "pd", "--duration", "0.1", "--params", str(path)]) == 2
    # the refusal walks the parser's events once: a few hundred, not 387 million nodes (once > 100 s)
    assert time.process_time() - t0 < 1.0
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith(f"rwp: error: {path}: more than 1,000,000 values once its aliases")


def test_aliases_that_stay_small_are_read_as_before():
    doc = yamlio.load(_laughs(levels=3))          # 9**3 = 729 leaves
    assert len(doc["plant"]["m1"]) == 9 and doc["plant"]["m1"][0][0][0] == "lol"


def test_deep_nesting_and_a_huge_text_are_refused(monkeypatch):
    from pipeline.errors import UserError

    with pytest.raises(UserError, match=r"--set plant.m1 line 1: nested more than 64 levels deep"):
        yamlio.load("[" * 65 + "1" + "]" * 65, where="--set plant.m1")
    yamlio.load("[" * 64 + "1" + "]" * 64)
    monkeypatch.setattr(yamlio, "MAX_BYTES", 100)
    with pytest.raises(UserError, match=r"x.yaml: .* MB of YAML, above the limit"):
        yamlio.load("a: " + "1" * 200, where="x.yaml")
