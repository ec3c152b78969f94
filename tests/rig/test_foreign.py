"""``rwp ingest LOG --columns ...``: another lab's logger file to a recording in one command.

The shared real logs (read in place, skipped when ../shared is absent) must come out
as their authors' converters make them: the galileo CSV as ``convert.py`` writes it (to
the 9 decimals it prints), the rotary pendulum's headerless log at 976.5625 Hz in true
degrees as ``convert.py --rate 976.5625 --true-degrees`` reads it (to half a count, the
rounding of its printed degrees). Synthetic logs check the other units, and every bad
input is one line naming the file, the line and the column, exit 2, nothing written.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from pipeline.identify.fit_recordings import read_drop, read_step
from tests.inprocess import rwp
from tests.paths import EXTERNAL, needs_external

GALILEO = EXTERNAL / "galileo_pendulum"
RIP = EXTERNAL / "rip_freeswing"
shared = needs_external


@shared
def test_the_galileo_csv_ingested_is_what_its_converter_writes(tmp_path):
    raw = GALILEO / "raw" / "galileo_2024-07-19_15-25-54.csv"
    subprocess.run([sys.executable, str(GALILEO / "convert.py"), "--out", str(tmp_path / "conv")], check=True,
                   capture_output=True)
    r = rwp("ingest", raw, "--columns", "t_s=Time,theta=Angle", "--angle-unit", "deg", "--zero", "hanging",
            "--processed-root", tmp_path / "proc")
    assert r.returncode == 0, r.stderr
    ours = read_drop(tmp_path / "proc" / "drop" / raw.name)
    theirs = read_drop(tmp_path / "conv" / raw.name)
    assert np.array_equal(ours.t_s, theirs.t_s)
    # convert prints 9 decimals (half a unit: 5e-10); this file keeps every bit
    assert np.abs(ours.columns["theta_rad"] - theirs.columns["theta_rad"]).max() <= 5e-10 + 1e-15
    assert ours.meta["rad_per_count"] == pytest.approx(theirs.meta["rad_per_count"], rel=1e-12)
    assert ours.meta["source_sha256"] and ours.meta["mapping"] == {"t_s": "Time", "theta_rad": "Angle"}


@shared
def test_the_rotary_pendulums_log_ingested_is_its_corrected_reading(tmp_path):
    raw = RIP / "raw" / "pendulum_free_swing_data_01.txt"
    r = rwp("ingest", raw, "--skip-rows", "2", "--no-header", "--columns", "theta=1", "--angle-unit", "counts",
            "--angle-scale", "11", "--counts-per-rev", "4000", "--zero", "hanging", "--rate", "976.5625",
            "--out", tmp_path / "rip.csv")
    assert r.returncode == 0, r.stderr
    ours = read_drop(tmp_path / "rip.csv")
    angles = np.array([float(s) for s in raw.read_text().splitlines()[2:] if s.strip()])
    k = np.arange(angles.size)
    assert np.array_equal(ours.t_s, k / 976.5625)
    true_deg = angles * 11 / (4000 / 360)
    half_count = math.pi / 4000
    assert np.abs(ours.columns["theta_rad"] - (math.pi + np.radians(true_deg))).max() <= half_count
    assert ours.meta["rad_per_count"] == pytest.approx(2 * math.pi / 4000)


def test_a_step_log_in_ms_and_rpm_becomes_a_step_recording(tmp_path):
    log = tmp_path / "bench.csv"
    t_ms = np.arange(0, 5000, 10.0)
    rpm = np.where(t_ms >= 1000, 3000 * (1 - np.exp(-(t_ms - 1000) / 800)), 0.0)
    pd.DataFrame({"time_ms": t_ms, "V": np.where(t_ms >= 1000, 6.0, 0.0), "speed": rpm}).to_csv(log, sep=";",
                                                                                                index=False)
    r = rwp("ingest", log, "--columns", "t_s=time_ms,voltage=V,omega=speed", "--time-unit", "ms",
            "--speed-unit", "rpm", "--processed-root", tmp_path)
    assert r.returncode == 0, r.stderr
    rec = read_step(tmp_path / "step" / "bench.csv")
    assert rec.t_s[1] == pytest.approx(0.01)
    assert rec.columns["omega_rad_s"].max() == pytest.approx(rpm.max() * 2 * math.pi / 60)


@pytest.mark.parametrize("case", ["missing column", "text cell", "time back", "time twice", "no time",
                                  "counts without resolution", "unknown quantity"])
def test_bad_input_is_one_line_naming_the_place_and_nothing_is_written(tmp_path, case):
    log = tmp_path / "log.csv"
    frame = pd.DataFrame({"Time": np.arange(200) * 0.02, "Angle": 30 * np.cos(np.arange(200) * 0.1)})
    args = ["--columns", "t_s=Time,theta=Angle"]
    if case == "missing column":
        args = ["--columns", "t_s=Time,theta=Angel"]
        want = "no column 'Angel'"
    elif case == "text cell":
        frame = frame.astype(object)
        frame.loc[57, "Angle"] = "n/a"
        want = "line 59: column 'Angle' = 'n/a' is not a finite number"
    elif case == "time back":
        frame.loc[80, "Time"] = frame.loc[78, "Time"]
        want = "line 82: column 'Time' does not increase"
    elif case == "time twice":
        args += ["--rate", "50"]
        want = "one of the two"
    elif case == "no time":
        args = ["--columns", "theta=Angle"]
        want = "one of the two"
    elif case == "counts without resolution":
        args += ["--angle-unit", "counts"]
        want = "--counts-per-rev"
    else:
        args = ["--columns", "t_s=Time,alpha=Angle"]
        want = "'alpha' is not a quantity"
    frame.to_csv(log, index=False)
    r = rwp("ingest", log, *args, "--processed-root", tmp_path / "out")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and want in lines[0], r.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.csv"))


def test_a_foreign_option_without_columns_is_refused(tmp_path):
    r = rwp("ingest", tmp_path / "raw.csv", "--zero", "hanging")
    assert r.returncode == 2 and "--columns" in r.stderr


def test_columns_map_the_logs_names_onto_the_schema_and_a_bad_pair_is_named():
    from pipeline.errors import UserError
    from pipeline.rig.foreign import parse_columns

    assert parse_columns(" t=Time , theta=3 ") == {"t_s": "Time", "theta_rad": "3"}
    for text, says in (("t_s=Time,theta", "'theta' is not NAME=COLUMN"), ("speed=w", "'speed' is not a quantity"),
                       ("t=a,t_s=b", "t_s is mapped twice"), ("theta=", "theta= names no column"), (",", "empty")):
        with pytest.raises(UserError, match=says):
            parse_columns(text)


def test_a_log_in_counts_from_hanging_without_time_stamps_converts_to_the_schema(tmp_path):
    import math

    import numpy as np

    from pipeline.rig.foreign import ForeignFormat, convert

    (tmp_path / "log.txt").write_text("angle\n" + "\n".join(str(c) for c in (0, 100, -250, 1000)) + "\n")
    fmt = ForeignFormat(columns={"theta_rad": "angle"}, angle_unit="counts", counts_per_rev=4000,
                        zero="hanging", rate_hz=200.0)
    frame, meta = convert(tmp_path / "log.txt", fmt)
    np.testing.assert_array_equal(frame["t_s"], np.arange(4) / 200.0)
    # a count is 2 pi / 4000 rad; hanging in the log is pi here (0 = upright)
    np.testing.assert_allclose(frame["theta_rad"], math.pi + np.array([0, 100, -250, 1000]) * 2 * math.pi / 4000,
                               rtol=1e-15)
    assert meta["kind"] == "drop" and meta["sample_rate_hz"] == 200.0
    assert meta["rad_per_count"] == 2 * math.pi / 4000
