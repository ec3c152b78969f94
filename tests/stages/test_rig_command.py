"""``rwp rig|capture|ingest`` (pipeline/stages/rig_command.py): their options and where they lead."""

from __future__ import annotations

import argparse

import pytest

from pipeline.stages import rig_command


@pytest.mark.parametrize("text, value", [("max", 0.0), ("0", 0.0), ("1", 1.0), ("2.5", 2.5)])
def test_speed_is_a_positive_factor_of_real_time_or_max(text, value):
    assert rig_command._speed(text) == value


@pytest.mark.parametrize("text", ["-1", "fast", "nan"])
def test_a_speed_that_is_not_one_names_itself(text):
    with pytest.raises(argparse.ArgumentTypeError, match=repr(text)):
        rig_command._speed(text)


def test_each_sub_command_runs_its_own_function(parse):
    assert parse(rig_command, "ports").func is rig_command.run_ports
    sim = parse(rig_command, "rig", "sim", "--speed", "max", "--transport", "pty")
    assert sim.func is rig_command.run_sim and sim.speed == 0.0 and sim.transport == "pty"
    assert parse(rig_command, "capture", "recover").func is rig_command.run_recover
