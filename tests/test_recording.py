"""One recording schema: every writer's columns are declared with their unit, the one reader
refuses what is not, and the README's table is the declaration."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from pipeline import recording
from pipeline.errors import UserError
from pipeline.sim.synthetic import synth_drop, synth_step
from pipeline.sim.runner import drop
from tests.identify import cases
from tests.paths import ROOT


def test_every_writer_writes_declared_columns_only(params):
    sim = drop(params, 30.0, duration=0.05).to_frame()
    drop_frame, _ = synth_drop(cases.truth_params(3.0, 0.3), duration_s=1.0, seed=1)
    step_frame, _ = synth_step(cases.motor_truth_params(), wheel=2, duration_s=1.0, seed=1)
    for frame in (sim, drop_frame, step_frame):
        assert recording.check_names(frame.columns, "writer") == list(frame.columns)
        assert frame.columns[0] == "t_s"


def test_a_recording_reads_back_the_values_written(tmp_path, params):
    frame = drop(params, 30.0, duration=0.05).to_frame()
    rec = recording.read(recording.write(tmp_path / "r.csv", frame))
    # written with repr precision: the same doubles come back
    for name in frame.columns:
        assert np.array_equal(rec[name], frame[name].to_numpy(float)), name


def test_the_writer_refuses_an_undeclared_column(tmp_path):
    with pytest.raises(ValueError, match="'theta'"):
        recording.write(tmp_path / "r.csv", {"t_s": [0.0, 1.0], "theta": [0.0, 0.1]})
    assert not (tmp_path / "r.csv").exists()


@pytest.mark.parametrize("text, needed, problem", [
    ("t,theta\n0,1\n0.1,1\n", ("t_s", "theta_rad"), "column 't' is not in the recording schema: t is recorded as 't_s' [s]"),
    ("t_s,theta_deg\n0,1\n0.1,1\n", ("t_s", "theta_rad"), "theta is recorded as 'theta_rad' [rad]"),
    ("t_s,angle\n0,1\n0.1,1\n", ("t_s",), "column 'angle' is not in the recording schema"),
    ("t_s,v_alpha_V\n0,1\n0.1,1\n", ("t_s", "theta_rad"), "missing column theta_rad"),
    ("t_s,theta_rad,v_alpha_V\n0,1,0\n0.1,1,abc\n", ("t_s", "theta_rad"), "line 3: column v_alpha_V: 'abc' is not a number"),
    ("t_s,theta_rad,omega_rad_s\n0,1,0\n0.1,1,2e6\n", ("t_s",), "line 3: omega_rad_s = 2e+06 is beyond any recording"),
    ("t_s,theta_rad\n0,1\n0,1\n", ("t_s",), "time not increasing at line 3"),
    ("t_s,theta_rad,theta_rad\n0,1,1\n0.1,1,1\n", ("t_s",), "appears twice"),
])
def test_a_bad_recording_is_one_line_naming_file_and_column(tmp_path, text, needed, problem):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(UserError) as err:
        recording.read(path, needed)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(path)) and problem in msg, msg


def test_an_unmeasured_sample_is_empty_not_invented(tmp_path):
    """A step's wheel speed without a pulse is empty: read as NaN where only time is needed, refused
    where the fit needs it."""
    path = tmp_path / "s.csv"
    path.write_text("t_s,voltage_V,omega_rad_s\n0,0,\n0.1,6,1.5\n")
    assert math.isnan(recording.read(path)["omega_rad_s"][0])
    with pytest.raises(UserError, match="column omega_rad_s has 1 NaN"):
        recording.read(path, recording.STEP)


def test_the_readme_table_is_the_schema():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Recordings: columns and units"):]
    rows = dict(re.findall(r"^\| `([a-z_A-Z0-9]+)` \| ([^|]+) \|", section, flags=re.M)[:len(recording.COLUMNS)])
    assert {k: v.strip() for k, v in rows.items()} == {k: c.unit for k, c in recording.COLUMNS.items()}
