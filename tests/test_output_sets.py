"""A stage that writes several files writes them as one set: all new, or all as they were."""

from __future__ import annotations

import pytest

import pipeline.sim.commands as sim_commands
from pipeline.cli import main
from pipeline.io import output_set, write_text
from tests.conftest import ROOT


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_interrupted_set_leaves_the_old_set_and_no_temporary(tmp_path):
    out = tmp_path / "set"
    out.mkdir()
    (out / "pd.csv").write_text("old\n")
    (out / "metrics.json").write_text("{}\n")
    (out / "notes.txt").write_text("the user's own file\n")
    before = _snapshot(out)
    with pytest.raises(KeyboardInterrupt):
        with output_set(out) as tmp:
            write_text(tmp / "pd.csv", "new\n")
            raise KeyboardInterrupt
    assert _snapshot(out) == before


def test_failed_set_in_a_new_folder_leaves_no_folder(tmp_path):
    out = tmp_path / "new" / "set"
    with pytest.raises(KeyboardInterrupt):
        with output_set(out) as tmp:
            write_text(tmp / "sub" / "fig.png", "png\n")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_completed_set_replaces_its_files_and_keeps_others(tmp_path):
    out = tmp_path / "set"
    out.mkdir()
    (out / "notes.txt").write_text("the user's own file\n")
    with output_set(out) as tmp:
        write_text(tmp / "pd.csv", "new\n")
        write_text(tmp / "sub" / "fig.png", "png\n")
        write_text(tmp / "metrics.json", "{}\n")
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == \
        ["metrics.json", "notes.txt", "pd.csv", "sub/fig.png"]


def test_ctrl_c_in_simulate_out_dir_keeps_every_earlier_file(tmp_path, monkeypatch):
    out = tmp_path / "sim"
    args = ["simulate", "--controller", "pd", "--controller", "smc", "--duration", "0.5",
            "--out-dir", str(out), "--params", str(ROOT / "params.yaml")]
    assert main(args) == 0
    before = _snapshot(out)
    calls = []
    real = sim_commands.write_csv

    def interrupted(path, frame, **kw):     # Ctrl-C after the first law's CSV is written
        calls.append(path)
        if len(calls) == 2:
            raise KeyboardInterrupt
        real(path, frame, **kw)

    monkeypatch.setattr(sim_commands, "write_csv", interrupted)
    assert main(args + ["--set", "control.pd.kp=30"]) == 130
    assert _snapshot(out) == before
