"""Two processes, one rig: the port and each capture's partial files are held exclusively.

The port's lock is found by every process whatever its environment (TMPDIR, RWP_LOCK_DIR), and
the port itself is opened exclusively, so a program that is not rwp is kept out too.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd
import pytest

from pipeline.model.params import params_from_dict
from pipeline.errors import UserError
from pipeline.stages.rig_port import open_rig
from pipeline.rig.locks import PortLock
from pipeline.rig.rawfile import RAW_COLUMNS, RawWriter, meta_path, partial_paths, recover
from pipeline.vrig.bench import PtyServer, PythonEngine, spec_of

from tests.conftest import params_data
from tests.paths import ROOT
PARAMS = params_data()


def test_second_opener_of_a_port_is_told_the_holders_pid(tmp_path):
    with PtyServer(PythonEngine(spec_of(params_from_dict(PARAMS))), speed=0) as server:
        with open_rig(server.path):
            with pytest.raises(UserError, match=rf"in use by PID {os.getpid()}\b") as err:
                with open_rig(server.path):
                    pass
            assert "\n" not in str(err.value)
        with open_rig(server.path):     # released when the first holder is done
            pass


def test_port_lock_follows_the_device_not_its_spelling(tmp_path):
    target = tmp_path / "ttyFAKE"
    target.write_text("")
    link = tmp_path / "alias"
    link.symlink_to(target)
    with PortLock(str(target)):
        with pytest.raises(UserError, match="in use by PID"):
            PortLock(str(link)).acquire()


def test_recover_leaves_a_live_capture_alone_and_finishes_a_dead_one(tmp_path):
    live = RawWriter(tmp_path / "live.csv", {"kind": "drop"})
    live.write_rows([(0, 0, 600, 0, 0, 0, 1, 0, 0.0)], {})
    # a dead writer's leftovers: a partial pair nobody holds, the last row cut short
    dead = tmp_path / "dead.csv"
    part, pmeta = partial_paths(dead)
    part.write_text(",".join(RAW_COLUMNS) + "\n0,0,600,0,0,0,1,0,0.0\n1,1,6")
    pmeta.write_text(json.dumps({"kind": "drop", "writer_pid": 999999}))
    busy: list = []
    assert recover(tmp_path, busy) == [dead]
    assert [p for p, _ in busy] == [live.partial] and f"PID {os.getpid()}" in busy[0][1]
    assert len(pd.read_csv(dead)) == 1 and json.loads(meta_path(dead).read_text())["recovered"] is True
    # the live capture finishes normally afterwards, its own sidecar intact
    live.write_rows([(1, 1, 601, 0, 0, 0, 1, 0, 0.002)], {})
    path = live.finish(True, {"end_reason": "END"})
    meta = json.loads(meta_path(path).read_text())
    assert meta["rows"] == 2 and meta["complete"] is True and "recovered" not in meta
    assert "writer_pid" not in meta                       # a property of the run, not of the data


def test_sidecar_name_keeps_the_data_files_full_name():
    assert meta_path(Path("d/x.csv")) == Path("d/x.meta.json")
    assert meta_path(Path("d/x")) == Path("d/x.meta.json")
    assert meta_path(Path("d/x.dat")) != meta_path(Path("d/x.txt"))


def test_the_port_lock_is_the_same_whatever_the_environment(monkeypatch, tmp_path):
    import tempfile

    from pipeline.rig.locks import lock_dir, port_lock_path

    first = port_lock_path("/dev/ttyACM0")
    monkeypatch.setenv("TMPDIR", str(tmp_path / "a"))
    monkeypatch.setenv("RWP_LOCK_DIR", str(tmp_path / "b"))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "c"))
    assert port_lock_path("/dev/ttyACM0") == first and first.parent == lock_dir()


def test_a_url_ports_lock_is_keyed_by_the_url_not_the_working_folder(monkeypatch, tmp_path):
    """A pyserial URL names no file: resolving it as a path made its lock depend on the folder."""
    from pipeline.rig.locks import port_lock_path

    url = "socket://127.0.0.1:5000"
    first = port_lock_path(url)
    monkeypatch.chdir(tmp_path)
    assert port_lock_path(url) == first
    assert port_lock_path("socket://127.0.0.1:5001") != first


@pytest.mark.slow   # real time: two captures at the rig's own pace (5 s of waiting)
def test_a_second_capture_from_another_environment_is_refused_and_the_first_loses_nothing(tmp_path):
    import subprocess
    import sys
    import time

    from tests.inprocess import rwp

    with PtyServer(PythonEngine(spec_of(params_from_dict(PARAMS))), speed=1.0) as server:
        env = {**os.environ, "TMPDIR": str(tmp_path), "RWP_LOCK_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
        first = subprocess.Popen([sys.executable, "-m", "pipeline", "capture", "drop", "--port", server.path,
                                  "--duration", "4", "--yes", "--no-progress", "--out", str(tmp_path / "a.csv"),
                                  "--params", str(ROOT / "params.yaml")], env=env, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        partial = tmp_path / ".a.csv.partial"
        t_end = time.monotonic() + 60
        while not partial.exists() and time.monotonic() < t_end:
            time.sleep(0.05)
        second = rwp("capture", "drop", "--port", server.path, "--duration", "1", "--yes", "--no-progress",
                     "--out", tmp_path / "b.csv", "--params", ROOT / "params.yaml",
                     env={**os.environ, "TMPDIR": "/nonexistent", "RWP_LOCK_DIR": str(tmp_path / "other")})
        _, err = first.communicate(timeout=60)
    assert second.returncode == 1, second.stderr
    assert f"in use by PID {first.pid} (rwp capture drop)" in second.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "b.csv").exists()
    meta = json.loads((tmp_path / "a.meta.json").read_text())
    assert first.returncode == 0, err
    assert meta["complete"] and meta["frames_lost"] == 0 and meta["frames_received"] == 2000


def test_the_port_is_opened_exclusively(tmp_path):
    import serial

    with PtyServer(PythonEngine(spec_of(params_from_dict(PARAMS))), speed=0) as server:
        with open_rig(server.path):
            with pytest.raises(serial.SerialException, match="exclusively lock"):
                serial.Serial(server.path, 250000, exclusive=True)    # another program: not rwp
        other = serial.Serial(server.path, 250000, exclusive=True)
        try:
            with pytest.raises(UserError, match="in use by another program") as err:
                with open_rig(server.path):
                    pass
            assert err.value.exit_code == 1
        finally:
            other.close()


def test_the_host_side_imports_no_posix_only_module_at_load():
    """The host side runs on Windows and macOS too: fcntl, termios (POSIX) or msvcrt only inside functions."""
    import ast

    posix_only = {"fcntl", "termios", "tty", "msvcrt", "pty"}
    found = []
    for path in sorted((ROOT / "pipeline").rglob("*.py")):
        if "vrig" in path.parts:          # the virtual devices serve pseudo-terminals: POSIX by nature
            continue
        for node in ast.parse(path.read_text()).body:
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            found += [f"{path.relative_to(ROOT)}: {n}" for n in names if n.split(".")[0] in posix_only]
    assert found == []
