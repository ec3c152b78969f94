"""Two processes, one rig: the port and each capture's partial files are held exclusively."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd
import pytest
import yaml

from pipeline.errors import UserError
from pipeline.stages.rig import open_rig
from pipeline.rig.locks import PortLock
from pipeline.rig.rawfile import RAW_COLUMNS, RawWriter, meta_path, partial_paths, recover
from pipeline.vrig.bench import PtyServer, VirtualRig, spec_from_dict

REPO = Path(__file__).resolve().parents[1]
PARAMS = yaml.safe_load((REPO / "params.yaml").read_text())


@pytest.fixture(autouse=True)
def _lock_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("RWP_LOCK_DIR", str(tmp_path / "locks"))


def test_second_opener_of_a_port_is_told_the_holders_pid(tmp_path):
    with PtyServer(VirtualRig(spec_from_dict(PARAMS)), speed=0) as server:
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
