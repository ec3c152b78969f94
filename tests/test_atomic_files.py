"""A stage that writes several files writes them as one set: all new, or all as they were.

Named for pipeline/atomic_files.py (the writes); the stages that write sets are pipeline/stages/.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
from pathlib import Path

import pytest

import pipeline.atomic_files as io
import pipeline.stages.simulate as sim_commands
from pipeline.cli import main
from pipeline.atomic_files import output_set, write_text
from tests.conftest import KILL_AT_NTH_REPLACE, sigint_as_default
from tests.paths import ROOT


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


# ---- kills, full disks and signals: the set is all old or all new, and nothing is left behind

def _old_set(out: Path, n: int = 12) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        (out / f"f{i:02d}.txt").write_text("old\n")
    (out / "metrics.json").write_text("old\n")


_KILL_AT_RENAME = """
import os, sys
import pipeline.atomic_files as io
real, n, k = os.replace, [0], int(sys.argv[2])
def replace(a, b):
    if ".set-" in str(a) and ".set-" not in str(b):      # a move into place, not a file's own rename
        n[0] += 1
        if n[0] == k:
            os.kill(os.getpid(), 9)
    real(a, b)
io.os.replace = replace
with io.output_set(sys.argv[1]) as tmp:
    for i in range(12):
        io.write_text(tmp / f"f{i:02d}.txt", "new\\n")
    io.write_text(tmp / "metrics.json", "new\\n")
"""


@pytest.mark.parametrize("kill_at", [1, 7, 13])
def test_kill_9_while_a_set_moves_in_is_finished_by_the_next_set(tmp_path, kill_at):
    """kill -9 cannot be held off: the next set written into the folder moves the rest in first."""
    import subprocess
    import sys

    out = tmp_path / "set"
    _old_set(out)
    proc = subprocess.run([sys.executable, "-c", _KILL_AT_RENAME, str(out), str(kill_at)], capture_output=True,
                          timeout=60)
    assert proc.returncode == -signal.SIGKILL
    moved = [p.read_text() for p in sorted(out.glob("f*.txt"))] + [(out / "metrics.json").read_text()]
    assert moved.count("new\n") == kill_at - 1, "killed mid-way: a mixed set on disk until the next run"
    assert len(list(out.glob(".set-*.tmp"))) == 1
    with output_set(out) as tmp:             # the next run of any set into the folder
        write_text(tmp / "other.txt", "x\n")
    assert {p.read_text() for p in out.glob("f*.txt")} == {"new\n"}
    assert (out / "metrics.json").read_text() == "new\n" and (out / "other.txt").exists()
    assert not list(out.glob(".set-*"))


def test_a_set_killed_before_its_renames_is_removed_and_the_old_set_kept(tmp_path):
    out = tmp_path / "set"
    _old_set(out)
    stale = out / ".set-killed.tmp"          # a killed writer's: written, never committed, its lock free
    (stale / "figures").mkdir(parents=True)
    (stale / "figures" / "fig.png").write_bytes(b"\0" * 3000)
    (stale / "f00.txt").write_text("new\n")
    with output_set(out) as tmp:
        write_text(tmp / "f01.txt", "newer\n")
    assert not stale.exists() and (out / "f00.txt").read_text() == "old\n" and not (out / "figures").exists()


def test_a_live_writers_temporary_folder_is_left_alone(tmp_path):
    out = tmp_path / "set"
    _old_set(out)
    with output_set(out) as first:
        write_text(first / "f00.txt", "first\n")
        with output_set(out) as second:       # another process's set into the same folder meanwhile
            write_text(second / "f01.txt", "second\n")
        assert first.is_dir() and (first / "f00.txt").exists()
    assert (out / "f00.txt").read_text() == "first\n" and (out / "f01.txt").read_text() == "second\n"


def test_full_disk_in_a_set_is_one_line_exit_1_and_the_old_set_kept(built_report, tmp_path, monkeypatch):
    import errno

    sim, out = _report_copy(built_report, tmp_path)
    before, dirs = _files(out), _dirs(out)
    real = io.atomic_path
    count = []

    @contextlib.contextmanager
    def full(path, mode="w"):
        count.append(path)
        if len(count) == 3:                  # the third file finds the disk full
            raise io.os_error(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)), str(path))
        with real(path, mode) as fh:
            yield fh

    monkeypatch.setattr(io, "atomic_path", full)
    from tests.inprocess import rwp

    res = rwp(*_report_args(sim, out, *_report_changed(sim)))
    assert res.returncode == 1, res.stderr
    err = res.stderr.strip().splitlines()
    assert "Traceback" not in res.stderr and "the disk is full" in err[-1] and "free some space" in err[-1]
    assert _files(out) == before and _dirs(out) == dirs


def test_a_real_write_error_inside_atomic_path_names_the_file_and_keeps_the_old_one(tmp_path):
    """RLIMIT_FSIZE in a child: the kernel refuses the write (EFBIG) as a full disk would."""
    import subprocess
    import sys

    target = tmp_path / "big.txt"
    target.write_text("the earlier file\n")
    code = ("import resource, signal, sys\n"
            "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
            "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))\n"
            "from pipeline.errors import UserError\n"
            "from pipeline.atomic_files import write_text\n"
            "try:\n"
            "    write_text(sys.argv[1], 'x' * 100000)\n"
            "except UserError as exc:\n"
            "    print(exc.exit_code, exc)\n")
    proc = subprocess.run([sys.executable, "-c", code, str(target)], capture_output=True, text=True, timeout=60)
    assert proc.stdout.startswith("1 ") and str(target) in proc.stdout and "disk is full" in proc.stdout
    assert target.read_text() == "the earlier file\n" and sorted(p.name for p in tmp_path.iterdir()) == ["big.txt"]


def test_sigterm_while_a_set_moves_in_waits_for_the_whole_set(tmp_path, monkeypatch):
    from pipeline.errors import Terminated

    out = tmp_path / "set"
    _old_set(out)
    real = os.replace
    sent = []

    def replace(src, dst):
        if ".set-" in str(src) and ".set-" not in str(dst) and not sent:
            sent.append(dst)
            signal.raise_signal(signal.SIGTERM)
        real(src, dst)

    monkeypatch.setattr(io.os, "replace", replace)
    previous = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        with pytest.raises(Terminated):
            with output_set(out) as tmp:
                for i in range(12):
                    write_text(tmp / f"f{i:02d}.txt", "new\n")
                write_text(tmp / "metrics.json", "new\n")
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert sent and {p.read_text() for p in out.iterdir()} == {"new\n"}


_KILL_IN_PAIR = KILL_AT_NTH_REPLACE + """
data = sys.argv[1]
with io.file_pair(data, io.sidecar_path(data)) as (d, s):
    io.write_text(d, sys.argv[2] + "\\n")
    io.write_json(s, {"of": sys.argv[2]})
"""


def test_a_file_pair_killed_at_any_rename_is_never_mixed(tmp_path):
    """The new data beside the old sidecar must never happen: old pair, new pair, or no sidecar."""
    import json
    import subprocess
    import sys

    data = tmp_path / "x.csv"
    states = set()
    for k in range(1, 6):
        data.write_text("old\n")
        io.sidecar_path(data).write_text(json.dumps({"of": "old"}))
        subprocess.run([sys.executable, "-c", _KILL_IN_PAIR, str(data), "new", str(k)], timeout=60)
        side = io.sidecar_path(data)
        state = (data.read_text().strip(), json.loads(side.read_text())["of"] if side.exists() else None)
        assert state in {("old", "old"), ("new", "new"), ("old", None), ("new", None)}, (k, state)
        states.add(state)
        for p in tmp_path.glob(".*"):
            p.unlink()
    assert ("new", "new") in states and ("new", None) in states      # both sides of the kill were reached


# ---- under DVC: a stage's cache: false outputs are deleted before its command runs, unless persisted

def _stage_outs(stage: dict) -> list[tuple[str, dict]]:
    return [(name, opts or {}) for kind in ("outs", "metrics", "plots") for entry in stage.get(kind, [])
            for name, opts in (entry.items() if isinstance(entry, dict) else [(entry, {})])]


def test_the_report_stage_persists_what_it_writes_as_one_set():
    """rwp report writes its outputs (reports/) as one set; DVC deleting them first would defeat it.
    (The stage smooths the trials' rates first, into a folder of its own that DVC may delete.)"""
    import yaml

    stage = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]["report"]
    outs = [(path, opts) for path, opts in _stage_outs(stage) if path.startswith("reports/")]
    assert outs and all(opts.get("persist") is True for _, opts in outs), outs


_WRITER = """
import os, sys, time
from pipeline.atomic_files import output_set, write_text
v = open("dep.txt").read().strip()
with output_set("out") as tmp:
    for i in range(3):
        write_text(tmp / f"f{i}.txt", v)
    open("started", "w").close()
    time.sleep(float(os.environ.get("SLOW", "0")))
    write_text(tmp / "metrics.json", v)
"""


@pytest.mark.slow
@pytest.mark.parametrize("persist", [False, True])
def test_an_interrupted_dvc_repro_keeps_a_persisted_set(tmp_path, persist):
    """Ctrl-C (to the whole process group, as a terminal sends it) while the stage writes its set."""
    import subprocess
    import sys
    import time

    import yaml

    (tmp_path / "writer.py").write_text(_WRITER)
    (tmp_path / "dep.txt").write_text("v1\n")
    opts = {"cache": False, **({"persist": True} if persist else {})}
    outs = [{f"out/f{i}.txt": dict(opts)} for i in range(3)] + [{"out/metrics.json": dict(opts)}]
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": {"s": {
        "cmd": f"{sys.executable} writer.py", "deps": ["dep.txt", "writer.py"], "outs": outs}}}))
    dvc = [sys.executable, "-m", "dvc"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "DVC_NO_ANALYTICS": "1"}
    subprocess.run(dvc + ["init", "--no-scm", "-q"], cwd=tmp_path, check=True, env=env)
    subprocess.run(dvc + ["repro", "-q"], cwd=tmp_path, check=True, env=env, capture_output=True)
    (tmp_path / "dep.txt").write_text("v2\n")
    (tmp_path / "started").unlink()
    proc = subprocess.Popen(dvc + ["repro"], cwd=tmp_path, env={**env, "SLOW": "30"}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True, preexec_fn=sigint_as_default)
    t_end = time.monotonic() + 120
    while not (tmp_path / "started").exists() and time.monotonic() < t_end:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    proc.communicate(timeout=60)
    left = {p.name: p.read_text() for p in (tmp_path / "out").glob("*")} if (tmp_path / "out").exists() else {}
    if persist:
        assert left == {"f0.txt": "v1", "f1.txt": "v1", "f2.txt": "v1", "metrics.json": "v1"}
    else:       # what the report stage did before: DVC had deleted the report
        assert left == {}
