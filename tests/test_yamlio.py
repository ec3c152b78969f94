"""Setting values in a YAML document without losing its comments (``rwp init``'s edit of params.yaml)."""

from __future__ import annotations

import pytest

from pipeline import yamlio

DOC = """\
# the rig
plant:               # geometry
  m1: 0.21           # wheel 1 mass [kg]
  l: 0.5
rig:
  port: sim          # sim = the virtual rig
  trial:
    duration_s: 10.0
"""


def test_a_value_is_replaced_where_it_stands_and_its_comment_keeps_its_column():
    out = yamlio.set_values(DOC, {"plant.m1": 0.3, "rig.port": "/dev/ttyACM0", "rig.trial.duration_s": 5e-05})
    lines = out.splitlines()
    assert lines[2] == "  m1: 0.3            # wheel 1 mass [kg]"
    assert lines[5] == "  port: /dev/ttyACM0 # sim = the virtual rig"       # longer: one space left
    assert yamlio.load(out) == {"plant": {"m1": 0.3, "l": 0.5},
                                "rig": {"port": "/dev/ttyACM0", "trial": {"duration_s": 5e-05}}}
    assert [ln for ln in lines if "#" in ln][:2] == ["# the rig", "plant:               # geometry"]


def test_a_missing_key_or_section_is_added_to_its_block():
    out = yamlio.set_values(DOC, {"plant.mp": 0.2, "sensor.pot_turns": 5, "rig.trial.hold_deg": -3.5})
    assert yamlio.load(out) == {"plant": {"m1": 0.21, "l": 0.5, "mp": 0.2},
                                "rig": {"port": "sim", "trial": {"duration_s": 10.0, "hold_deg": -3.5}},
                                "sensor": {"pot_turns": 5}}
    assert yamlio.set_values("", {"a.b": True}) == "a:\n  b: true\n"


@pytest.mark.parametrize("value", ["COM3", "socket://127.0.0.1:5000", "yes", "1.5", "", "a # b", True, 3, 1e-08])
def test_every_scalar_reads_back_as_itself(value):
    assert yamlio.load(yamlio.set_values(DOC, {"rig.port": value}))["rig"]["port"] == value


def test_a_key_under_a_value_or_a_flow_mapping_is_refused():
    with pytest.raises(ValueError, match="plant.m1"):
        yamlio.set_values(DOC, {"plant.m1.x": 1})
    with pytest.raises(ValueError, match="not a block mapping"):
        yamlio.set_values("a: {b: 1}\n", {"a.c": 2})
