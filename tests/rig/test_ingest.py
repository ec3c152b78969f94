"""Ingest's guards: ticks that go back or repeat, files too large, kills between its two files."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import UserError
from pipeline.rig import ingest as ingest_mod
from pipeline.rig.capture import Request
from pipeline.rig.ingest import ingest
from pipeline.rig.rawfile import meta_path
from tests.conftest import KILL_AT_NTH_REPLACE
from tests.inprocess import rwp

from tests.conftest import params_data
from tests.virtual_rig import capture_virtual
PARAMS = params_data()
RATE_HZ = 500


@pytest.fixture(scope="module")
def drop_raw(tmp_path_factory) -> tuple[list[str], str]:
    """A 3 s drop from the virtual rig: its raw lines and its sidecar's text."""
    folder = tmp_path_factory.mktemp("raw")
    out, _ = capture_virtual(folder / "d.csv", Request("drop", 3.0), PARAMS)
    return out.path.read_text().splitlines(keepends=True), meta_path(out.path).read_text()


def _raw(tmp_path: Path, lines: list[str], meta: str, name: str = "r") -> Path:
    path = tmp_path / f"{name}.csv"
    path.write_text("".join(lines))
    meta_path(path).write_text(meta)
    return path


def _with_tick(line: str, tick: int) -> str:
    f = line.split(",")
    f[1] = str(tick)
    return ",".join(f)


def test_swapped_rows_are_refused_naming_their_lines(drop_raw, tmp_path):
    lines, meta = drop_raw
    lines = list(lines)
    lines[201], lines[202] = lines[202], lines[201]        # file lines 202 and 203
    with pytest.raises(UserError, match=r"lines 202-203: tick \d+ after \d+: rows out of order") as err:
        ingest(_raw(tmp_path, lines, meta), tmp_path / "p.csv")
    assert "\n" not in str(err.value)
    assert not (tmp_path / "p.csv").exists()


def test_a_restarted_tick_is_refused_where_it_restarts(drop_raw, tmp_path):
    lines, meta = drop_raw
    restarted = lines[:801] + [_with_tick(ln, i) for i, ln in enumerate(lines[801:1201])]
    with pytest.raises(UserError, match=r"line 802: tick 0 after 799 \(line 801\): the rig's tick restarted"):
        ingest(_raw(tmp_path, restarted, meta), tmp_path / "p.csv")


def test_a_repeated_row_is_dropped_and_named(drop_raw, tmp_path):
    lines, meta = drop_raw
    doubled = lines[:301] + [lines[300]] + lines[301:]     # file line 301 written twice
    out = ingest(_raw(tmp_path, doubled, meta), tmp_path / "p.csv")
    t = pd.read_csv(out)["t_s"].to_numpy()
    clean = pd.read_csv(ingest(_raw(tmp_path, lines, meta, "clean"), tmp_path / "clean.csv"))["t_s"].to_numpy()
    assert np.array_equal(t, clean) and (np.diff(t) > 0).all()
    fixed = json.loads(meta_path(out).read_text())["repaired"]
    assert fixed["duplicate_rows_dropped"] == 1 and fixed["lines"] == [302]


def test_the_same_tick_with_other_data_is_refused(drop_raw, tmp_path):
    lines, meta = drop_raw
    f = lines[300].split(",")
    f[2] = str(int(f[2]) + 1)                               # another ADC value at the same tick
    with pytest.raises(UserError, match=r"line 302: tick \d+ twice with different data"):
        ingest(_raw(tmp_path, lines[:301] + [",".join(f)] + lines[301:], meta), tmp_path / "p.csv")


def test_a_tick_wrapping_at_65536_is_time_going_on(drop_raw, tmp_path):
    lines, meta = drop_raw
    start = 65536 - 500                                     # the counter wraps one second in
    wrapped = lines[:1] + [_with_tick(ln, (start + i) % 65536) for i, ln in enumerate(lines[1:])]
    t = pd.read_csv(ingest(_raw(tmp_path, wrapped, meta), tmp_path / "p.csv"))["t_s"].to_numpy()
    # every step one control period (dt = 1 / rate: the ticks are exact, no tolerance beyond float)
    assert np.allclose(np.diff(t), 1 / RATE_HZ, rtol=0, atol=1e-12)


def test_a_file_above_the_limit_is_refused_unread(drop_raw, tmp_path, monkeypatch):
    lines, meta = drop_raw
    raw = _raw(tmp_path, lines, meta)
    monkeypatch.setattr(ingest_mod, "MAX_RAW_BYTES", raw.stat().st_size - 1)
    monkeypatch.setattr(Path, "read_bytes", lambda self: pytest.fail("read a file above the limit"))
    with pytest.raises(UserError, match=r"above ingest's limit of .* MB"):
        ingest(raw, tmp_path / "p.csv")


def test_chunks_give_the_same_series_and_line_numbers(drop_raw, tmp_path, monkeypatch):
    lines, meta = drop_raw
    raw = _raw(tmp_path, lines, meta)
    whole = pd.read_csv(ingest(raw, tmp_path / "whole.csv"))
    monkeypatch.setattr(ingest_mod, "CHUNK_ROWS", 7)
    assert pd.read_csv(ingest(raw, tmp_path / "chunked.csv")).equals(whole)
    bad = list(lines)
    bad[1000] = bad[1000].replace(",", ",x", 1)             # file line 1001, in the 143rd chunk
    with pytest.raises(UserError, match=r"line 1001: tick 'x"):
        ingest(_raw(tmp_path, bad, meta, "bad"), tmp_path / "bad_p.csv")


@pytest.mark.slow
def test_memory_of_ingest_stays_bounded_at_the_size_limit(drop_raw, tmp_path):
    """A raw file at the limit ingests under an address-space limit of 1.5 GB (a 235 MB file once took 3.3 GB)."""
    lines, meta = drop_raw
    raw = tmp_path / "big.csv"
    body = lines[1:]
    with open(raw, "w") as fh:
        fh.write(lines[0])
        k = size = 0
        while size < ingest_mod.MAX_RAW_BYTES - 200:
            ln = _with_tick(body[k % len(body)], k % 65536)
            f = ln.split(",")
            f[0] = str(k % 256)
            ln = ",".join(f)
            if size + len(ln) > ingest_mod.MAX_RAW_BYTES:
                break
            fh.write(ln)
            size += len(ln)
            k += 1
    meta_path(raw).write_text(meta)
    code = ("import resource, sys\n"
            "resource.setrlimit(resource.RLIMIT_AS, (1536 << 20, 1536 << 20))\n"
            "from pipeline.cli import main\n"
            "sys.exit(main(['ingest', sys.argv[1], '--out', sys.argv[2]]))\n")
    proc = subprocess.run([sys.executable, "-c", code, str(raw), str(tmp_path / "p.csv")], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(meta_path(tmp_path / "p.csv").read_text())["rows"] == k


_KILL_AT = KILL_AT_NTH_REPLACE + """
from pipeline.cli import main
main(["ingest", sys.argv[1], "--out", sys.argv[2]])
"""


# 5 s of CPU (five interpreters, each importing the package and pandas to be killed at one rename): the
# slow tier, which CI runs; the atomic pair itself is kill-tested in tests/test_output_sets.py
@pytest.mark.slow
def test_kill_9_inside_ingest_never_leaves_the_new_csv_beside_the_old_sidecar(drop_raw, tmp_path):
    lines, meta = drop_raw
    short, long = _raw(tmp_path, lines[:501], meta, "short"), _raw(tmp_path, lines, meta, "long")
    out = tmp_path / "p" / "x.csv"
    seen = set()
    for k in range(1, 6):
        for p in out.parent.glob("*") if out.parent.exists() else []:
            p.unlink()
        for p in out.parent.glob(".*") if out.parent.exists() else []:
            p.unlink()
        assert rwp("ingest", short, "--out", out).returncode == 0
        proc = subprocess.run([sys.executable, "-c", _KILL_AT, str(long), str(out), str(k)], timeout=120,
                              capture_output=True)
        rows = len(pd.read_csv(out))
        side = meta_path(out)
        described = json.loads(side.read_text())["rows"] if side.exists() else None
        assert described in (rows, None), f"kill at rename {k}: a {rows}-row CSV beside a sidecar of {described}"
        seen.add((rows, described))
        assert proc.returncode in (0, -signal.SIGKILL)
    assert (len(lines) - 1, len(lines) - 1) in seen and (len(lines) - 1, None) in seen
