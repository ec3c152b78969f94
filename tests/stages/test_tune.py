"""``rwp tune`` (pipeline/stages/tune.py): what a tuning run sets, and its command line."""

from __future__ import annotations

import pytest

from pipeline.stages import tune


@pytest.mark.parametrize("mode, rest", [("tuned", True), ("paper", False)])
def test_a_tuning_run_senses_through_the_adc_with_the_tuned_estimator_and_rests_only_when_tuned(params, mode, rest):
    assert tune.tune_options(params, mode) == {"sim.sensing": "adc", "control.estimator": params.tune.estimator,
                                               "control.rest.enabled": rest}


def test_the_law_is_required_and_the_mode_defaults_to_tuned(parse, capsys):
    args = parse(tune, "tune", "--controller", "smc")
    assert args.func is tune.run and args.mode == "tuned" and args.controller == "smc"
    with pytest.raises(SystemExit) as exc:
        parse(tune, "tune")
    assert exc.value.code == 2 and "--controller" in capsys.readouterr().err
