"""``rwp init``: a new rig's params.yaml from options or answers, then its check and calibration.

End to end on the virtual rig with a geometry unlike the paper's (a heavier wheel 1, a
shorter rod, a 5-turn pot): the file the schema accepts, the swing it predicts, the pot's
calibration through ``--port sim`` and, through the socket URL of a served rig, the
calibration written back and a drop test that the friction fit reads with the new geometry.
"""

from __future__ import annotations

import io
import math
import re

import pytest

from pipeline import yamlio
from pipeline.model.params import params_from_dict, read_yaml
from pipeline.stages.common import PACKAGED_DEFAULTS
from tests import inprocess

NEW_RIG = {"--pot-turns": "5", "--m1": "0.3", "--r1": "0.12", "--m2": "0.12", "--r2": "0.09", "--mp": "0.2",
           "--l": "0.4"}
KEYS = {"--pot-turns": "sensor.pot_turns", "--m1": "plant.m1", "--r1": "plant.r1", "--m2": "plant.m2",
        "--r2": "plant.r2", "--mp": "plant.mp", "--l": "plant.l"}


def _options(values: dict[str, str]) -> list[str]:
    return [w for k, v in values.items() for w in (k, v)]


def _value(params, key: str):
    section, name = key.split(".")
    return getattr(getattr(params, section), name)


def test_init_writes_the_new_geometry_and_keeps_the_rest_of_the_file(tmp_path):
    out = tmp_path / "params.yaml"
    run = inprocess.rwp("init", "--yes", "--port", "/dev/ttyACM7", *_options(NEW_RIG), "--out", out, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    params = params_from_dict(read_yaml(out))                      # the schema accepts the whole file
    for option, key in KEYS.items():
        assert _value(params, key) == float(NEW_RIG[option])
    assert params.rig.port == "/dev/ttyACM7"
    old, new = PACKAGED_DEFAULTS.read_text().splitlines(), out.read_text().splitlines()
    changed = [(a, b) for a, b in zip(old, new) if a != b]
    assert len(old) == len(new) and len(changed) == len(KEYS) + 1    # those lines only, nothing added
    assert all(a.split("#")[1:] == b.split("#")[1:] for a, b in changed)    # each line's comment kept
    # small swings about hanging with free wheels: T = 2 pi sqrt(I_arm / G) (docs/model.md section 1),
    # I_arm = mp l^2/12 + (m1 + m2) l^2/4, G = (m1 - m2) g l/2; printed to 0.01 s
    m1, m2, mp, length, g = 0.3, 0.12, 0.2, 0.4, 9.81
    period = 2 * math.pi * math.sqrt((mp * length**2 / 12 + (m1 + m2) * length**2 / 4) / ((m1 - m2) * g * length / 2))
    assert f"lasts {period:.2f} s with the wheels free" in run.stdout
    assert "rebuild and flash it" in run.stdout                     # a real port: the firmware has its copy
    assert "next: rwp rig check" in run.stdout


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_init_asks_for_each_value_and_enter_keeps_the_one_shown(tmp_path, monkeypatch, capsys):
    from pipeline.cli import main

    answers = ["",              # port: keep sim
               "five", "10",    # pot turns: not a number, asked again
               "0.3", "",       # m1, r1 (kept)
               "0.1", "", "",   # m2, r2 and mp kept
               "0.6",           # l
               "n", "n"]        # no check, no calibration now
    monkeypatch.setattr("sys.stdin", Terminal("\n".join(answers) + "\n"))
    monkeypatch.chdir(tmp_path)
    assert main(["init", "--out", str(tmp_path / "rig.yaml")]) == 0
    err = capsys.readouterr().err
    params = params_from_dict(read_yaml(tmp_path / "rig.yaml"))
    assert (params.rig.port, params.sensor.pot_turns, params.plant.m1, params.plant.m2, params.plant.l) == \
        ("sim", 10, 0.3, 0.1, 0.6)
    assert (params.plant.r1, params.plant.r2, params.plant.mp) == (0.11, 0.10, 0.16)   # the defaults shown
    assert "'five' is not a number" in err and "rod mass [kg] (0.16): " in err


def test_init_replaces_a_file_only_with_force_and_keeps_the_old_one(tmp_path):
    out = tmp_path / "params.yaml"
    out.write_text(PACKAGED_DEFAULTS.read_text())
    before = out.read_bytes()
    refused = inprocess.rwp("init", "--yes", "--m1", "0.25", "--out", out, cwd=tmp_path)
    assert refused.returncode == 2 and "exists; --force" in refused.stderr and out.read_bytes() == before
    done = inprocess.rwp("init", "--yes", "--force", "--m1", "0.25", "--out", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "params.yaml.bak").read_bytes() == before
    assert params_from_dict(read_yaml(out)).plant.m1 == 0.25     # from the file itself, its other values kept


def _bound(stdout: str) -> float:
    """The calibrated upright code's bound: a quarter count, or 4 of the stated standard errors.

    The hanging code comes from the free swing's turning points; which swing (and which of the
    virtual rig's noise draws) depends on how long the host's wall-clock waits took, so the
    result varies from run to run by about its stated standard error."""
    stderr = float(re.search(r"upright code \S+ \+- (\S+) counts", stdout).group(1))
    return max(0.25, 4 * stderr)


def test_init_then_calibrate_on_the_virtual_rig_with_a_five_turn_pot(tmp_path):
    """--port sim: the virtual rig is built from the new file, so the calibration finds its pot:
    5 turns on 10 bits (204.8 counts a turn) and the upright code it was built with."""
    out = tmp_path / "params.yaml"
    run = inprocess.rwp("init", "--yes", "--port", "sim", *_options(NEW_RIG), "--out", out, "--calibrate",
                        "--no-progress", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "counts/turn measured" in run.stdout and "stored in VRIG-01's EEPROM" in run.stdout
    assert "half a turn below at 204.8 counts/turn" in run.stdout
    upright = float(re.search(r"EEPROM: \S+ rad/count, upright (\S+) counts", run.stdout).group(1))
    # the calibration's bound (tests/stages/test_operator.py): a quarter count of the true upright
    # code, or 4 of the calibration's own stated standard errors where those are larger
    assert abs(upright - params_from_dict(read_yaml(out)).sensor.upright_counts) < _bound(run.stdout)
    assert "left as it is" in run.stdout                          # the virtual rig's pot is the file's own


@pytest.mark.slow   # rig check (a 10 s link window), calibration, a 20 s drop and its fit
def test_a_new_rig_end_to_end_through_a_served_port(tmp_path):
    """A rig served on a socket URL (as `rwp rig sim` serves one) is a real port to init: the
    check passes, the calibrated upright code lands in sensor.upright_counts, and a drop test
    captured with the new file is fitted with the new rod's gravity over inertia."""
    from pipeline.identify import config, friction
    from pipeline.identify import fit_recordings as recording
    from pipeline.rig.ingest import ingest
    from pipeline.vrig.bench import spec_of
    from pipeline.vrig.serve import start_bench

    # the rig: the new geometry, and a pot whose upright reads 497.3 where its firmware was built for 512
    rig_data = yamlio.load(yamlio.set_values(PACKAGED_DEFAULTS.read_text(),
                                             {**{KEYS[k]: float(v) for k, v in NEW_RIG.items()},
                                              "virtual_rig.truth.sensor.upright_counts": 497.3}))
    out = tmp_path / "params.yaml"
    with start_bench(params_from_dict(rig_data), speed=0, seed=4, transport="socket") as server:
        run = inprocess.rwp("init", "--yes", "--port", server.path, *_options(NEW_RIG), "--out", out,
                            "--check", "--calibrate", "--no-progress", cwd=tmp_path)
        assert run.returncode == 0, run.stderr + run.stdout
        assert "8 of 8 passed" in run.stdout
        params = params_from_dict(read_yaml(out))
        assert abs(params.sensor.upright_counts - 497.3) < _bound(run.stdout)    # as above
        cap = inprocess.rwp("capture", "drop", "--params", out, "--yes", "--no-progress",
                            "--out", tmp_path / "drop.csv", "--out-root", tmp_path / "raw", cwd=tmp_path)
        assert cap.returncode == 0, cap.stderr
    processed = ingest(tmp_path / "drop.csv", tmp_path / "processed" / "drop.csv")
    data = yamlio.load(out.read_text())
    fit = friction.fit_friction([recording.read_drop(processed)], params_from_dict(data),
                                config.load_identify(data).friction)
    truth = spec_of(params_from_dict(rig_data)).truth.plant
    paper_rig = spec_of(params_from_dict(read_yaml(PACKAGED_DEFAULTS))).truth.plant
    # the period pins G/I to a fraction of a percent (tests/system/test_rig_identify.py): the new rod's,
    # 2.3 times the packaged rig's
    assert fit["G_over_I"] == pytest.approx(truth.G / truth.I_arm, rel=0.005)
    assert truth.G / truth.I_arm > 2 * paper_rig.G / paper_rig.I_arm


def test_geometry_problems_name_each_option_that_cannot_be_the_models_rig():
    from pipeline.stages.init import geometry_problems

    good = {"plant.m1": 0.3, "plant.m2": 0.2, "plant.r1": 0.05, "plant.r2": 0.05, "plant.l": 0.3,
            "sensor.pot_turns": 3}
    assert geometry_problems(good) == []
    bad = geometry_problems({**good, "plant.m1": 0.2, "plant.r2": 0.15, "sensor.pot_turns": 0.5})
    assert len(bad) == 3
    assert bad[0].startswith("--m1 0.2 kg must exceed --m2 0.2 kg")
    assert bad[1].startswith("--r2 0.15 m must be under half the rod")      # r = l/2 reaches the pivot
    assert bad[2].startswith("--pot-turns 0.5")


def test_describe_gives_the_swing_period_of_the_plants_inertia_and_gravity(params):
    import math

    from pipeline.stages.init import describe

    pl = params.plant
    free_s = 2 * math.pi * math.sqrt(pl.I_arm / pl.G)     # a compound pendulum's small-swing period
    assert f"lasts {free_s:.2f} s with the wheels free" in describe(params)[1]
