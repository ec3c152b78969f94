"""A stage that writes several files writes them as one set: all new, or all as they were."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
from pathlib import Path

import pytest

import pipeline.io as io
import pipeline.stages.simulate as sim_commands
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
    real = sim_commands.recording.write

    def interrupted(path, frame, **kw):     # Ctrl-C after the first law's CSV is written
        calls.append(path)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(path, frame, **kw)

    monkeypatch.setattr(sim_commands.recording, "write", interrupted)
    assert main(args + ["--set", "control.pd.kp=30"]) == 130
    assert _snapshot(out) == before


# ---- rwp report and rwp estimate figure: every file of the set new, or every one as it was

def _files(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden ones too: a leftover temporary shows) by relative path."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _dirs(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_dir())


def _set_name(path: Path, out: Path) -> str:
    """``path``'s name in the set, whether it was written in place or inside output_set's temporary folder."""
    parts = Path(path).relative_to(out).parts
    return "/".join(parts[1:] if parts[0].startswith(".set-") else parts)


def _interrupt_after(monkeypatch, n: int) -> list[tuple[Path, bytes]]:
    """Ctrl-C when the ``n+1``-th file is about to be written; returns the ``n`` files written before."""
    real = io.atomic_path
    written: list[tuple[Path, bytes]] = []

    @contextlib.contextmanager
    def interrupted(path, mode="w"):
        if len(written) == n:
            raise KeyboardInterrupt
        with real(path, mode) as fh:
            yield fh
        written.append((Path(path), Path(path).read_bytes()))

    monkeypatch.setattr(io, "atomic_path", interrupted)
    return written


def _report_args(sim: Path, out: Path, *extra: str) -> list[str]:
    return ["report", "--sim-dir", str(sim), "--no-pdf", "--firmware-timing", str(sim / "none.json"),
            "--model-evidence", str(sim.parent / "model"), "--estimate-figure", str(sim / "none"),
            "--out", str(out), "--params", str(ROOT / "params.yaml"), *extra]


# a change to the SMC's parameters: the estimator figure's, and in the report the first table it
# writes (the unpublished parameters, from the model evidence)
CHANGED = ("--set", "control.smc.delta=0.2")


def _report_changed(sim: Path) -> tuple[str, ...]:
    return ("--model-evidence", str(sim.parent / "model_changed"))


@pytest.fixture(scope="module")
def built_report(tmp_path_factory):
    """A small report (two laws, 0.5 s of simulation) and the number of files it writes."""
    base = tmp_path_factory.mktemp("report_set")
    sim = base / "sim"
    assert main(["simulate", "--controller", "pd", "--controller", "smc", "--duration", "0.5",
                 "--out-dir", str(sim), "--params", str(ROOT / "params.yaml")]) == 0
    for name, extra in (("model", ()), ("model_changed", CHANGED)):
        assert main(["model", "evidence", "--out-dir", str(base / name), "--params", str(ROOT / "params.yaml"),
                     *extra]) == 0
    out = base / "reports"
    with pytest.MonkeyPatch.context() as mp:
        written = _interrupt_after(mp, 10**9)    # never interrupts: counts the files
        assert main(_report_args(sim, out)) == 0
    return sim, out, len(written)


def _report_copy(built_report, tmp_path) -> tuple[Path, Path]:
    """The built report copied to ``tmp_path``, beside a file of the user's the report does not write."""
    sim, built, _ = built_report
    out = tmp_path / "reports"
    shutil.copytree(built, out)
    (out / "estimate").mkdir()
    (out / "estimate" / "note.md").write_text("a note kept beside the report\n")
    return sim, out


def test_ctrl_c_after_the_reports_first_file_keeps_every_earlier_file(built_report, tmp_path, monkeypatch):
    sim, out = _report_copy(built_report, tmp_path)
    before, dirs = _files(out), _dirs(out)
    written = _interrupt_after(monkeypatch, 1)
    assert main(_report_args(sim, out, *_report_changed(sim))) == 130
    assert _files(out) == before and _dirs(out) == dirs     # byte for byte, and no temporary left
    (first, new), = written
    assert new != before[_set_name(first, out)], "the interrupted run had a new first file to lose"


@pytest.mark.slow
def test_ctrl_c_before_the_reports_last_file_keeps_every_earlier_file(built_report, tmp_path, monkeypatch):
    sim, out = _report_copy(built_report, tmp_path)
    before, dirs = _files(out), _dirs(out)
    written = _interrupt_after(monkeypatch, built_report[2] - 1)
    assert main(_report_args(sim, out, *_report_changed(sim))) == 130
    assert _files(out) == before and _dirs(out) == dirs
    assert any(new != before[_set_name(p, out)] for p, new in written)


def test_ctrl_c_while_the_report_moves_into_place_waits_for_the_whole_set(built_report, tmp_path, monkeypatch,
                                                                          sigint_raises):
    """Ctrl-C at the first rename: held off until every file is in place, then honoured (exit 130)."""
    sim, out = _report_copy(built_report, tmp_path)
    before = _files(out)
    inodes = {p: (out / p).stat().st_ino for p in before}
    real = os.replace
    sent = []

    def replace(src, dst):
        if ".set-" in str(src) and ".set-" not in str(dst) and not sent:   # the first move into place
            sent.append(dst)
            signal.raise_signal(signal.SIGINT)
        real(src, dst)

    monkeypatch.setattr(io.os, "replace", replace)
    assert main(_report_args(sim, out)) == 130 and sent
    moved = {p for p in before if (out / p).stat().st_ino != inodes[p]}
    assert moved == set(before) - {"estimate/note.md"}, "every file of the set moved in despite the Ctrl-C"
    assert _files(out) == before, "the same inputs make the same report, byte for byte"


def test_ctrl_c_after_the_estimator_png_keeps_the_earlier_png_and_pdf(tmp_path, monkeypatch):
    out = tmp_path / "figures"
    out.mkdir()
    (out / "fig5_angle_simulation.png").write_bytes(b"another command's figure\n")
    args = ["estimate", "figure", "--out-dir", str(out), "--params", str(ROOT / "params.yaml")]
    assert main(args) == 0
    before, dirs = _files(out), _dirs(out)
    assert {"estimate_theta_dot.png", "estimate_theta_dot.pdf"} < set(before)
    written = _interrupt_after(monkeypatch, 1)
    assert main(args + list(CHANGED)) == 130
    assert _files(out) == before and _dirs(out) == dirs
    (first, new), = written
    assert new != before[_set_name(first, out)], "the interrupted run had a new first file to lose"
