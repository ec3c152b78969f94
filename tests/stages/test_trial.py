"""``rwp trial`` (pipeline/stages/trial.py): the progress file beside the result, the sub-command's run."""

from __future__ import annotations

from pathlib import Path

from pipeline.stages import trial


def test_the_progress_file_sits_beside_the_result_named_after_it():
    assert trial.progress_path_of(Path("data/processed/trial/smc_paper.json")) == Path(
        "data/processed/trial/smc_paper.progress.json")


def test_every_way_a_set_of_trials_can_stop_has_a_distinct_non_zero_exit():
    codes = trial.STOPPING_ENDS
    assert {"interrupted", "terminated", "disconnected"} <= set(codes)
    assert all(c != 0 for c in codes.values())
    assert codes["interrupted"] == 130        # Ctrl-C's status (128 + SIGINT)
