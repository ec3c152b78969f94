"""``rwp model`` (pipeline/stages/model.py): its one action, dispatched to the module's run."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.stages import model


def test_model_evidence_parses_to_its_run_with_the_output_folder(parse):
    args = parse(model, "model", "evidence", "--out-dir", "out")
    assert args.func is model.run and args.action == "evidence" and args.out_dir == Path("out")


def test_an_action_the_stage_does_not_have_is_a_usage_error(parse, capsys):
    with pytest.raises(SystemExit) as exc:
        parse(model, "model", "evidenc")
    assert exc.value.code == 2 and "invalid choice 'evidenc'" in capsys.readouterr().err
