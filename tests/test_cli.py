"""The command line: JSON output, and one-line errors for user mistakes."""

from __future__ import annotations

import json

import pytest

from tests import inprocess
from tests.conftest import ROOT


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
