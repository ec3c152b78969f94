"""``rwp batch`` (:mod:`pipeline.batch`): several independent commands as one stage, each in a child process of its own."""

from __future__ import annotations

from pipeline import batch
from tests import inprocess

GAINS = "estimate gains --out {}"     # a quick command that writes one file


def test_a_batch_writes_what_each_command_writes_alone(tmp_path):
    out = inprocess.rwp("batch", "--jobs", "2", GAINS.format("a.json"), GAINS.format("b.json"), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    alone = inprocess.rwp(*GAINS.format("alone.json").split(), cwd=tmp_path)
    assert alone.returncode == 0, alone.stderr
    want = (tmp_path / "alone.json").read_bytes()
    assert (tmp_path / "a.json").read_bytes() == want
    assert (tmp_path / "b.json").read_bytes() == want


def test_a_bad_command_line_runs_none_of_them(tmp_path):
    out = inprocess.rwp("batch", GAINS.format("a.json"), "simulat --controller pd", cwd=tmp_path)
    assert out.returncode == 2
    assert "batch command 2" in out.stderr and "simulat" in out.stderr and len(out.stderr.splitlines()) == 1
    assert not (tmp_path / "a.json").exists()


def test_a_failed_command_fails_the_batch_with_its_status_and_the_others_finish(tmp_path):
    out = inprocess.rwp("batch", "simulate --controller pd --params missing.yaml --out run.csv",
                        GAINS.format("a.json"), cwd=tmp_path)
    assert out.returncode == 2, out.stderr           # the missing params file: a user's mistake
    assert "1 of 2 commands failed" in out.stderr and "rwp simulate" in out.stderr
    assert (tmp_path / "a.json").is_file() and not (tmp_path / "run.csv").exists()


def test_commands_on_a_real_rig_run_in_turn(tmp_path):
    trial = "trial --controller pd --out t.json"
    assert batch._batch_argvs([trial])[1] is False                         # rig.port: sim
    assert batch._batch_argvs([trial + " --port /dev/ttyACM7", GAINS.format("a.json")])[1] is True
    assert batch._batch_argvs([trial + " --set rig.port=/dev/ttyACM7"])[1] is True


def test_each_command_module_is_warmed_once_before_the_children_fork(monkeypatch):
    from pipeline.stages import simulate, trial

    calls = []
    monkeypatch.setattr(simulate, "warm", lambda: calls.append("simulate"))
    monkeypatch.setattr(trial, "warm", lambda: calls.append("trial"))
    batch._warm([["simulate", "--controller", "pd"], ["trial", "--controller", "pd"], ["simulate"],
                 ["estimate", "gains"]])      # rwp estimate has no warm(): nothing to call
    assert calls == ["simulate", "trial"]


def test_only_a_batch_that_forks_warms(monkeypatch, tmp_path):
    warmed = []
    monkeypatch.setattr(batch, "_warm", lambda argvs: warmed.append(len(argvs)))
    for jobs in ("1", "2"):
        out = inprocess.rwp("batch", "--jobs", jobs, GAINS.format(f"a{jobs}.json"), GAINS.format(f"b{jobs}.json"),
                            cwd=tmp_path)
        assert out.returncode == 0, out.stderr
    assert warmed == ([2] if batch._forks() else [])     # in turn, each command imports as it runs



def test_then_groups_run_in_order_each_after_the_one_before_succeeded(monkeypatch, tmp_path):
    steps = []

    def run_all(argvs, jobs):
        steps.append([argv[-1] for argv in argvs])
        return [2 if argv[-1] == "bad.json" else 0 for argv in argvs]

    monkeypatch.setattr(batch, "_run_all", run_all)
    monkeypatch.setattr(batch, "_warm", lambda argvs: None)
    out = inprocess.rwp("batch", "--jobs", "2", GAINS.format("a.json"), GAINS.format("b.json"),
                        "--then", GAINS.format("c.json"), "--then", GAINS.format("d.json"), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert steps == [["a.json", "b.json"], ["c.json"], ["d.json"]]
    steps.clear()
    out = inprocess.rwp("batch", "--jobs", "2", GAINS.format("a.json"), GAINS.format("bad.json"),
                        "--then", GAINS.format("c.json"), GAINS.format("d.json"), cwd=tmp_path)
    assert out.returncode == 2
    assert steps == [["a.json", "bad.json"]]          # the failed group runs no later one
    assert "1 of 4 commands failed" in out.stderr and "2 after --then not run" in out.stderr

