"""The command line: JSON output, and one-line errors for user mistakes."""

from __future__ import annotations

import json

import pytest

from tests import inprocess
from tests.paths import ROOT


def rwp(*args: str, cwd=ROOT):
    return inprocess.rwp(*args, cwd=cwd)


def test_simulate_json_has_the_metrics_and_its_configuration():
    out = rwp("simulate", "--controller", "smc", "--rate-hz", "1000", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    for key in ("iae", "itae", "rms_v_alpha", "rms_v_beta", "settle_time", "overshoot_deg",
                "final_error_deg"):
        assert isinstance(data[key], float)
    cfg = data["config"]
    assert cfg["source"] == "simulation" and cfg["model"] == "lagrange"
    assert cfg["controller"] == "smc" and cfg["rate_hz"] == 1000
    assert cfg["params"]["control"]["smc"]["eta"] == 10.0


@pytest.mark.parametrize("args, fragment", [
    (["--set", "plant.mp=-0.1"], "plant.mp"),
    (["--set", "plant.nonsense=1"], "plant.nonsense"),
    (["--rate-hz", "0"], "control.rate_hz"),
    (["--controller", "pd", "--rate-hz", "200"], "unstable"),
    (["--set", "control.allocation=both"], "control.allocation"),
    (["--params", "missing.yaml"], "missing.yaml"),
])
def test_user_mistakes_get_one_line_and_exit_2(args, fragment, tmp_path):
    out = rwp("simulate", *args, "--out", str(tmp_path / "run.csv"))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert fragment in lines[0]
    assert not (tmp_path / "run.csv").exists(), "no partial output on error"


def test_simulate_writes_recording_with_provenance(tmp_path):
    out = rwp("simulate", "--controller", "pd", "--duration", "1", "--out", str(tmp_path / "r.csv"))
    assert out.returncode == 0, out.stderr
    meta = json.loads((tmp_path / "r.meta.json").read_text())
    assert meta["controller"] == "pd" and meta["allocation"] == "equal_torque"
    header = (tmp_path / "r.csv").read_text().splitlines()[0].split(",")
    assert {"t_s", "theta_rad", "v_alpha_V", "pwm_beta", "sigma_rad_s"} <= set(header)
    assert len((tmp_path / "r.csv").read_text().splitlines()) == 1 + 1001   # 1 s at dt = 1 ms


# --------------------------------------------------------------------------- figures, progress, help

def test_the_rwp_process_draws_into_files_and_leaves_a_callers_backend_alone(monkeypatch, capsys):
    """``rwp`` (its own command line) picks Agg unless MPLBACKEND says otherwise; main(argv) from a
    notebook or a test does not touch the caller's choice."""
    import os
    import sys

    from pipeline.cli import main

    monkeypatch.delenv("MPLBACKEND", raising=False)
    assert main(["ports"]) == 0 and "MPLBACKEND" not in os.environ
    monkeypatch.setattr(sys, "argv", ["rwp", "ports"])
    assert main() == 0 and os.environ["MPLBACKEND"] == "Agg"
    monkeypatch.setenv("MPLBACKEND", "svg")
    assert main() == 0 and os.environ["MPLBACKEND"] == "svg"
    capsys.readouterr()


IMPORT_EVERYTHING = """
import importlib, pkgutil
import matplotlib
matplotlib.use("module://matplotlib_inline.backend_inline")     # what a notebook has chosen
import pipeline
for m in pkgutil.walk_packages(pipeline.__path__, "pipeline."):
    if m.name != "pipeline.__main__":
        importlib.import_module(m.name)
print(matplotlib.get_backend())
"""


def test_importing_any_module_keeps_a_notebooks_inline_backend():
    """No module chooses a backend when imported (a notebook's figures would stop showing)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    out = subprocess.run([sys.executable, "-c", IMPORT_EVERYTHING], cwd=ROOT, capture_output=True, text=True,
                         timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "module://matplotlib_inline.backend_inline"


def _leaves(parser, prefix=()):
    import argparse

    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield " ".join(prefix), parser
    for action in subs:
        for name, child in action.choices.items():
            yield from _leaves(child, (*prefix, name))


# the commands that show progress (a bar or the operator's live readout) while they work
PROGRESSING = {"simulate", "tune", "trial", "estimate", "init", "rig calibrate", "rig check", "capture drop",
               "capture step", "capture trial"}


def test_every_command_that_shows_progress_takes_no_progress():
    from pipeline.cli import build_parser

    leaves = dict(_leaves(build_parser()))
    assert PROGRESSING <= set(leaves)
    missing = sorted(name for name in PROGRESSING
                     if "--no-progress" not in {s for a in leaves[name]._actions for s in a.option_strings})
    assert missing == []


def test_a_capture_into_a_log_writes_no_bar_and_no_terminal_codes(tmp_path):
    """Progress is on (no --no-progress) but stderr is not a terminal: no bar, no readout, no ANSI."""
    out = rwp("capture", "drop", "--port", "sim", "--speed", "max", "--duration", "2", "--yes",
              "--out", str(tmp_path / "d.csv"), "--out-root", str(tmp_path / "raw"), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "\x1b" not in out.stderr and "\r" not in out.stderr
    assert "frame/s" not in out.stderr and "Released: recording the swing." in out.stderr


def test_group_help_says_what_each_group_holds():
    out = rwp("--help")
    rig_line = next(ln for ln in out.stdout.splitlines() if ln.strip().startswith("rig "))
    assert "calibrate" in rig_line and "check" in rig_line and "virtual" in rig_line
    recover = rwp("capture", "recover", "--help")
    assert recover.returncode == 0 and "incomplete" in recover.stdout and "still running" in recover.stdout
