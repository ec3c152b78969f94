"""Every benchmark runs, in its short (smoke) setting, so a change that breaks one fails the tests.

Each script in ``benchmarks/`` has one entry in :data:`SMOKE`: the arguments of its short
setting, run as the documented command runs it (``python benchmarks/<name> ARGS``, here
in-process through :func:`runpy.run_path`, so the numba cache and imports are shared), and what
its output must hold. A script without an entry fails :func:`test_every_benchmark_has_a_smoke_run`.
Smoke runs judge no speed target (the figures of a short run on a loaded machine mean
nothing); they check that the script completes and that what it prints is what it measures.
Scripts that need the AVR toolchain and simavr are in the ``firmware`` tier.
"""

from __future__ import annotations

import json
import math
import runpy
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pytest

from tests.paths import ROOT

BENCH = ROOT / "benchmarks"


def last_json(out: str) -> dict:
    """The last JSON object the script printed (indented or on one line)."""
    start = out.rfind("\n{")
    start = 0 if start < 0 else start + 1
    if out[start:start + 1] != "{":
        start = out.find("{")
    return json.loads(out[start:])


def json_lines(out: str) -> list[dict]:
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def _positive(*keys: str) -> Callable[[dict], None]:
    def check(res: dict) -> None:
        for key in keys:
            assert isinstance(res[key], (int, float)) and math.isfinite(res[key]) and res[key] > 0, key
    return check


def check_sim(out: str, tmp: Path) -> None:
    res = last_json(out)
    _positive("single_trajectory_ms", "batch_per_trajectory_ms", "single_trajectory_target_ms")(res)
    assert res["batch"] == 16 and res["batch_fell"] == 0    # SMC from 2-10 deg stands


def check_sim_vs_c(out: str, tmp: Path) -> None:
    res = last_json(out)
    agree = res["agreement"]
    # every law through both loops; any change to the physics, a law or a metric on one side only
    # is far above the tolerance (benchmarks/bench_sim_vs_c.py: AGREE_REL)
    assert agree["agree"] and agree["nan_mismatches"] == 0, agree
    assert agree["runs"] == 2 * 3 * 8 and agree["max_rel_diff"] <= agree["tolerance_rel"]
    for scenario in ("smc_ideal", "smc_rig"):
        _positive("c_single_ms", "numba_single_ms", "batch_per_trajectory_ms")(res["quiet"][scenario])


def check_identify(out: str, tmp: Path) -> None:
    res = last_json(out)
    _positive("fit_s", "target_s")(res)
    assert res["drops"] == 1 and res["samples_used"] > 0
    for key in ("Cv", "Cc"):     # the hidden friction, from a 30-s drop within 20%
        assert abs(res["recovered"][key] / res["truth"][key] - 1) < 0.2, key


def check_estimate(out: str, tmp: Path) -> None:
    _positive("kinematic_filter_smoother_s", "model_filter_smoother_s", "filterpy_step_loop_us_per_step")(
        last_json(out))


def check_rig(out: str, tmp: Path) -> None:
    res = last_json(out)
    _positive("decode_frames_per_s", "virtual_rig_periods_per_s", "capture_frames_per_s")(res)
    assert res["capture_complete"], res    # every frame of the capture, none lost or rejected


def check_startup(out: str, tmp: Path) -> None:
    _positive("rwp --help s", "rwp --version s", "target_s")(last_json(out))


def check_tune(out: str, tmp: Path) -> None:
    res = last_json(out)
    assert set(res["tunes"]) == {"pd_tuned", "smc_tuned", "pid_tuned"} and res["pass"] is None
    for tune in res["tunes"].values():
        assert sum(tune["simulations"].values()) > 0 and tune["cost"] > 0 and tune["cpu_s"] > 0, tune


def check_identify_faults(out: str, tmp: Path) -> None:
    lines = [json.loads(ln) for ln in out.splitlines() if ln.startswith("{")]
    assert [ln["case"] for ln in lines] == ["friction: clean", "motor: 7-12 V together"], lines
    # the clean decay is judged good; the steps' encoder ceiling (662 rad/s) is named
    assert lines[0]["verdict"] == "good" and lines[0]["faults"] == [], lines[0]
    assert lines[1]["sensor"], lines[1]


def check_refit(out: str, tmp: Path) -> None:
    res = last_json(out)
    # the gains are reused: no tune stage runs, whatever the new fits; the captures and the report do
    tunes = {s for s in res["frozen"] if s.startswith(("tune@", "retune@"))}
    assert len(tunes) == 6, res["frozen"]      # three laws, modes paper and tuned: DVC reads them frozen
    assert not [s for s in res["would_run"] if s.startswith(("tune@", "retune@"))], res["would_run"]
    # the re-fit path: the five stages below the tuning, each of which a new capture reaches
    assert set(res["would_run"]) == {"capture", "identify", "sims", "trials", "report"}, res["would_run"]
    assert res["pass"] is None


def check_coverage_motor(out: str, tmp: Path) -> None:
    assert "overall coverage" in out and "flagged" in out and "time" in out


def check_friction_coverage(out: str, tmp: Path) -> None:
    res = last_json(out)
    assert res["refused"] == [] and res["values"] == 4 and res["wrong_fits"] == 1   # Cv, Cc, I, Cq


def check_known_truth(out: str, tmp: Path) -> None:
    cases = json_lines(out)
    assert len(cases) == 2
    friction = cases[0]
    for key in ("Cv", "Cc", "I"):     # the identify tests' own tolerance for this case
        assert abs(friction[key]["rel_err"]) <= friction["tolerance_rel"], key


def check_motor_real_like(out: str, tmp: Path) -> None:
    lines = [line for line in out.splitlines() if not line.startswith("    - ")]
    assert len(lines) == 3 and all(("K = " in line) or ("REFUSED" in line) for line in lines), out


def check_calibrate(out: str, tmp: Path) -> None:
    res = last_json(out)
    assert res["met"] and len(res["runs"]) == 1, res   # upright within a quarter count


def check_json(out: str, tmp: Path) -> None:
    assert last_json(out)


def check_firmware_timing(out: str, tmp: Path) -> None:
    res = json.loads((tmp / "firmware_timing.json").read_text())
    assert res["measurement"]["current"] and res["rate_500hz"], res.get("measurement")


@dataclass(frozen=True)
class Smoke:
    args: tuple[str, ...]
    check: Callable[[str, Path], None]     # (what it printed, its scratch folder)
    marks: tuple = field(default=())
    needs: str | None = None     # a program on PATH the run needs (else skipped)


FIRMWARE = (pytest.mark.firmware,)
SLOW = (pytest.mark.slow,)
SMOKE: dict[str, list[Smoke]] = {
    "bench_sim.py": [Smoke(("--smoke",), check_sim)],
    "bench_sim_vs_c.py": [Smoke(("--smoke",), check_sim_vs_c, needs="gcc")],
    "bench_identify.py": [Smoke(("--smoke",), check_identify)],
    "bench_estimate.py": [Smoke(("--smoke",), check_estimate)],
    "bench_rig.py": [Smoke(("--smoke",), check_rig)],
    "bench_startup.py": [Smoke(("--smoke",), check_startup)],
    # the two heaviest smoke runs (a tune of each law; a copy of the checkout and three dvc commands,
    # 7-8 s of CPU each) run in the slow tier, which CI runs too
    "bench_tune.py": [Smoke(("--smoke",), check_tune, SLOW)],
    "coverage_motor.py": [Smoke(("--smoke",), check_coverage_motor)],
    # three known-truth studies whose smoke runs still fit several synthetic recordings (5, 3 and 2.5 s
    # of CPU, numba compiled): the slow tier, which CI runs too
    "friction_coverage.py": [Smoke(("--smoke",), check_friction_coverage, SLOW)],
    "identify_known_truth.py": [Smoke(("--smoke",), check_known_truth, SLOW)],
    "identify_faults.py": [Smoke(("--smoke",), check_identify_faults, SLOW)],
    "bench_refit.py": [Smoke(("--smoke",), check_refit, SLOW, needs="git")],
    "motor_real_like.py": [Smoke(("--smoke",), check_motor_real_like)],
    "bench_calibrate.py": [Smoke(("--engines", "python", "--seeds", "1"), check_calibrate),
                           Smoke(("--engines", "firmware", "--seeds", "1"), check_calibrate, FIRMWARE)],
    # the compiled firmware in simavr (make -C firmware sim, which these scripts run themselves)
    "bench_firmware.py": [Smoke(("--seconds", "0.5", "--no-1khz", "--jobs", "1"), check_json, FIRMWARE)],
    "bench_link.py": [Smoke(("--seconds", "1"), check_json, FIRMWARE)],
    "compare_engines.py": [Smoke(("--seconds", "1", "--repeats", "1"), check_json, FIRMWARE)],
    # without the toolchain it keeps the committed file (tests/report/test_firmware.py); with
    # it, it measures: a short measurement into a scratch file
    "firmware_timing.py": [Smoke(("--out", "{tmp}/firmware_timing.json", "--seconds", "0.5", "--no-1khz",
                                  "--jobs", "1"), check_firmware_timing, FIRMWARE)],
}


@pytest.fixture(scope="module")
def firmware_built():
    r = subprocess.run(["make", "-C", str(ROOT / "firmware"), "sim"], capture_output=True, text=True)
    assert r.returncode == 0, f"make -C firmware sim failed (firmware/install-deps.sh?):\n{r.stdout}{r.stderr}"


def test_every_benchmark_has_a_smoke_run():
    assert sorted(p.name for p in BENCH.glob("*.py")) == sorted(SMOKE)


def _cases():
    for name, runs in SMOKE.items():
        for i, smoke in enumerate(runs):
            yield pytest.param(name, smoke, marks=smoke.marks, id=f"{name[:-3]}-{i}" if len(runs) > 1 else name[:-3])


@pytest.mark.parametrize(("name", "smoke"), list(_cases()))
def test_benchmark_smoke_run(name, smoke, tmp_path, monkeypatch, capsys, request):
    if smoke.needs and shutil.which(smoke.needs) is None:
        pytest.skip(f"{smoke.needs} not on PATH")
    if smoke.marks == FIRMWARE:
        request.getfixturevalue("firmware_built")
    args = [a.format(tmp=tmp_path) for a in smoke.args]
    monkeypatch.setattr(sys, "argv", [str(BENCH / name), *args])
    monkeypatch.syspath_prepend(str(BENCH))     # as `python benchmarks/<name>` puts its folder first
    code = 0
    try:
        runpy.run_path(str(BENCH / name), run_name="__main__")
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr().out
    assert code in (0, None), f"{name} {' '.join(args)} exited {code}"
    smoke.check(out, tmp_path)

