"""Every sub-command against bad input: one line naming the problem, a non-zero exit, no
traceback, and nothing already on disk changed (no file written, none altered).

Each case runs the CLI in-process (``pipeline.cli.main``) in a folder holding a good raw
capture, good processed recordings and earlier outputs; the whole folder is compared
byte for byte before and after.
"""

from __future__ import annotations

import io
import json
import math
import os
import stat
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.rig.rawfile import RAW_COLUMNS

from tests.paths import ROOT
PARAMS = str(ROOT / "params.yaml")
RAW_HEADER = ",".join(RAW_COLUMNS)
GOOD_ROWS = [f"{i},{i},{600 - i // 10},0,0,0,1,{2 if i > 5 else 0},{i * 0.002:.6f}" for i in range(50)]
RAW_META = {"kind": "drop", "rate_hz": 500, "rig_id": "VRIG-01",
            "calibration": {"adc_bits": 10, "rad_per_count": 0.00614, "upright_counts": 512},
            "limits": {"v_max": 12.0, "window_max_deg": 30, "watchdog_ms": 500},
            "request": {"kind": "drop", "duration_ms": 100}}


def _raw(folder: Path, name: str, rows=None, meta=None, text=None) -> Path:
    path = folder / name
    path.write_text(text if text is not None else "\n".join([RAW_HEADER, *(GOOD_ROWS if rows is None else rows)]) + "\n")
    if meta is not False:
        sidecar = path.with_name(path.name[:-4] + ".meta.json" if path.name.endswith(".csv") else path.name + ".meta.json")
        sidecar.write_text(meta if isinstance(meta, str) else json.dumps(RAW_META if meta is None else meta))
    return path


def _meta(**changes):
    m = json.loads(json.dumps(RAW_META))
    for key, value in changes.items():
        scope = m
        *head, last = key.split(".")
        for h in head:
            scope = scope[h]
        if value is _DEL:
            del scope[last]
        else:
            scope[last] = value
    return m


_DEL = object()


def _drop(folder: Path, name: str, meta=None, theta=None) -> Path:
    t = np.arange(0, 6, 0.002)
    th = np.pi - 1.5 * np.exp(-0.4 * t) * np.cos(6 * t) if theta is None else theta(t)
    path = folder / name
    path.write_text("t_s,theta_rad\n" + "\n".join(f"{a:.4f},{b:.6f}" for a, b in zip(t, th)) + "\n")
    if meta is not None:
        path.with_name(path.stem + ".meta.json").write_text(json.dumps(meta) if not isinstance(meta, str) else meta)
    return path


def _step(folder: Path, name: str, meta=None) -> Path:
    t = np.arange(0, 2, 0.002)
    path = folder / name
    path.write_text("t_s,voltage_V,omega_rad_s\n" + "\n".join(
        f"{a:.4f},{6.0 if a > 0.2 else 0.0},{0 if a < 0.2 else 100 * (1 - math.exp(-(a - 0.2) / 0.3)):.4f}"
        for a in t) + "\n")
    if meta is not None:
        path.with_name(path.stem + ".meta.json").write_text(json.dumps(meta))
    return path


def _one_bad_cell(t):
    th = np.pi - 1.5 * np.exp(-0.4 * t) * np.cos(6 * t)
    th[100] = 1e308
    return th


# (id, setup(folder) -> argv, words the error line must contain)
CASES = [
    # ---- ingest: raw files
    ("ingest-missing-csv", lambda d: ["ingest", str(d / "nope.csv")], "nope.csv: no such raw recording"),
    ("ingest-folder", lambda d: ["ingest", str(d / "out")], "is a folder"),
    ("ingest-missing-sidecar", lambda d: ["ingest", str(_raw(d, "r.csv", meta=False))], "r.meta.json: missing"),
    ("ingest-sidecar-not-json", lambda d: ["ingest", str(_raw(d, "r.csv", meta="{oops"))], "not valid JSON"),
    ("ingest-sidecar-list", lambda d: ["ingest", str(_raw(d, "r.csv", meta="[1, 2]"))], "not a sidecar"),
    ("ingest-sidecar-binary", lambda d: ["ingest", str(_raw(d, "r.csv", meta="\x00\xff\xfe"))], "r.meta.json"),
    ("ingest-no-kind", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(kind=_DEL)))], "missing field 'kind'"),
    ("ingest-bad-kind", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(kind="swing")))], "'kind'"),
    ("ingest-rate-zero", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(rate_hz=0)))], "'rate_hz' must be positive"),
    ("ingest-rate-text", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(rate_hz="fast")))], "'rate_hz' must be a number"),
    ("ingest-rate-inf", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(rate_hz=1e999)))], "rate_hz"),
    ("ingest-cal-string", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(**{"calibration.rad_per_count": "0.006"})))],
     "calibration.rad_per_count"),
    ("ingest-cal-null", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(**{"calibration.rad_per_count": None})))],
     "calibration.rad_per_count"),
    ("ingest-cal-negative", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(**{"calibration.rad_per_count": -0.006})))],
     "must be positive"),
    ("ingest-cal-empty", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(calibration={})))],
     "missing field 'calibration.adc_bits'"),
    ("ingest-cal-not-object", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(calibration="10 bits")))],
     "'calibration' must be an object"),
    ("ingest-adc-bits-fraction", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(**{"calibration.adc_bits": 9.5})))],
     "whole number"),
    ("ingest-upright-missing", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(**{"calibration.upright_counts": _DEL})))],
     "calibration.upright_counts"),
    ("ingest-vmax-negative", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(**{"limits.v_max": -12})))], "limits.v_max"),
    ("ingest-step-motor-3", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(kind="step", request={"motor": 3})))],
     "request.motor"),
    ("ingest-last-line-cut", lambda d: ["ingest", str(_raw(d, "r.csv", text="\n".join([RAW_HEADER, *GOOD_ROWS]) + "\n50,50,6"))],
     "line 52: the last line is cut short"),
    ("ingest-flags-text", lambda d: ["ingest", str(_raw(d, "r.csv", rows=GOOD_ROWS[:3] + ["3,3,600,0,0,0,1,xx,0.006"]))],
     "line 5: flags 'xx'"),
    ("ingest-adc-empty", lambda d: ["ingest", str(_raw(d, "r.csv", rows=GOOD_ROWS[:3] + ["3,3,,0,0,0,1,0,0.006"]))],
     "line 5: adc empty"),
    ("ingest-adc-above-10-bits", lambda d: ["ingest", str(_raw(d, "r.csv", rows=GOOD_ROWS[:3] + ["3,3,4000,0,0,0,1,0,0.006"]))],
     "line 5: adc 4000 above"),
    ("ingest-pwm-300", lambda d: ["ingest", str(_raw(d, "r.csv", rows=GOOD_ROWS[:3] + ["3,3,600,300,0,0,1,0,0.006"]))],
     "line 5: pwm1"),
    ("ingest-tick-negative", lambda d: ["ingest", str(_raw(d, "r.csv", rows=["0,-1,600,0,0,0,1,0,0.0"]))], "line 2: tick"),
    ("ingest-tick-fraction", lambda d: ["ingest", str(_raw(d, "r.csv", rows=["0,1.5,600,0,0,0,1,0,0.0"]))], "line 2: tick"),
    ("ingest-time-nan", lambda d: ["ingest", str(_raw(d, "r.csv", rows=["0,0,600,0,0,0,1,0,nan"]))], "line 2: t_host_s"),
    ("ingest-binary", lambda d: ["ingest", str(_raw(d, "r.csv", text="\x00\x01\x02\xff" * 40))], "binary"),
    ("ingest-empty-file", lambda d: ["ingest", str(_raw(d, "r.csv", text=""))], "empty"),
    ("ingest-missing-column", lambda d: ["ingest", str(_raw(d, "r.csv", text="seq,tick\n1,2\n"))], "missing column 'adc'"),
    ("ingest-extra-field", lambda d: ["ingest", str(_raw(d, "r.csv", rows=GOOD_ROWS[:3] + ["3,3,600,0,0,0,1,0,0.006,9,9"]))],
     "cannot read as CSV"),
    ("ingest-no-mode-rows", lambda d: ["ingest", str(_raw(d, "r.csv", rows=["0,0,600,0,0,0,0,0,0.0"]))], "no drop-mode rows"),
    ("ingest-out-folder", lambda d: ["ingest", str(d / "raw" / "good.csv"), "--out", str(d / "out")], "is a folder"),
    ("ingest-out-under-file", lambda d: ["ingest", str(d / "raw" / "good.csv"), "--out", str(d / "out" / "friction.json" / "x.csv")],
     "is a file, not a folder"),
    ("ingest-out-two-inputs", lambda d: ["ingest", str(d / "raw" / "good.csv"), str(d / "raw" / "good.csv"), "--out",
                                         str(d / "new.csv")], "--out takes one input"),
    ("ingest-bad-over-existing", lambda d: ["ingest", str(_raw(d, "r.csv", meta=_meta(rate_hz=0))), "--out",
                                            str(d / "out" / "drop.csv")], "rate_hz"),
    # ---- capture (fails before the rig is opened, or right after the handshake)
    ("capture-out-folder", lambda d: ["capture", "drop", "--out", str(d / "out"), "--params", PARAMS], "is a folder"),
    ("capture-out-not-csv", lambda d: ["capture", "drop", "--out", str(d / "new.txt"), "--params", PARAMS], "must end in .csv"),
    ("capture-out-exists", lambda d: ["capture", "drop", "--out", str(d / "raw" / "good.csv"), "--params", PARAMS],
     "never overwritten"),
    ("capture-out-under-file", lambda d: ["capture", "drop", "--out", str(d / "out" / "friction.json" / "x.csv"),
                                          "--params", PARAMS], "is a file, not a folder"),
    ("capture-out-root-file", lambda d: ["capture", "drop", "--out-root", str(d / "out" / "friction.json"),
                                         "--params", PARAMS], "is a file, not a folder"),
    ("capture-duration-negative", lambda d: ["capture", "drop", "--duration", "-1"], "--duration"),
    ("capture-duration-text", lambda d: ["capture", "drop", "--duration", "long"], "--duration"),
    ("capture-duration-huge", lambda d: ["capture", "drop", "--duration", "1e9", "--out", str(d / "n.csv"),
                                         "--params", PARAMS], "protocol's limit"),
    ("capture-duration-nan", lambda d: ["capture", "drop", "--duration", "nan"], "--duration"),
    ("capture-no-port", lambda d: ["capture", "drop", "--port", str(d / "ttyNONE"), "--out", str(d / "n.csv"),
                                   "--params", PARAMS], "cannot open"),
    ("capture-port-is-a-file", lambda d: ["capture", "drop", "--port", str(d / "raw" / "good.csv"), "--out",
                                          str(d / "n.csv"), "--params", PARAMS], "--port"),
    ("capture-unknown-rig-key", lambda d: ["capture", "drop", "--set", "rig.drop.colour=red", "--params", PARAMS], "rig.drop"),
    ("capture-step-motor-3", lambda d: ["capture", "step", "--motor", "3"], "--motor"),
    ("capture-params-missing", lambda d: ["capture", "drop", "--params", str(d / "nope.yaml")], "nope.yaml: cannot read"),
    ("capture-params-binary", lambda d: ["capture", "drop", "--params", str(_bytes(d / "p.yaml", b"\x00\xff\xfe\x80" * 9))],
     "p.yaml: not a text file"),
    ("capture-params-list", lambda d: ["capture", "drop", "--params", str(_text(d / "p.yaml", "- 1\n- 2\n"))], "mapping"),
    ("capture-params-bad-yaml", lambda d: ["capture", "drop", "--params", str(_text(d / "p.yaml", "a: [1,\n"))],
     "not valid YAML"),
    ("capture-set-unknown", lambda d: ["capture", "drop", "--set", "nosuch.key=1", "--params", PARAMS], "nosuch"),
    ("capture-recover-missing", lambda d: ["capture", "recover", str(d / "nowhere")], "no such folder"),
    ("capture-trial-law", lambda d: ["capture", "trial", "--controller", "mpc"], "--controller"),
    # ---- rig sim
    ("rig-sim-for-negative", lambda d: ["rig", "sim", "--for", "-5"], "--for"),
    ("rig-sim-speed-negative", lambda d: ["rig", "sim", "--speed", "-1"], "--speed"),
    ("rig-sim-engine", lambda d: ["rig", "sim", "--engine", "fpga"], "--engine"),
    ("rig-sim-transport", lambda d: ["rig", "sim", "--transport", "usb"], "--transport"),
    ("rig-sim-tcp-port", lambda d: ["rig", "sim", "--tcp-port", "70000"], "--tcp-port 70000"),
    ("rig-sim-tcp-port-pty", lambda d: ["rig", "sim", "--transport", "pty", "--tcp-port", "5000"], "--tcp-port"),
    # ---- trial
    ("trial-repeats-zero", lambda d: ["trial", "--controller", "pd", "--repeats", "0", "--params", PARAMS], "--repeats"),
    ("trial-duration-zero", lambda d: ["trial", "--controller", "pd", "--duration", "0"], "--duration"),
    ("trial-gains-missing", lambda d: ["trial", "--controller", "pd", "--gains", str(d / "g.yaml"), "--params", PARAMS],
     "g.yaml: cannot read"),
    ("trial-gains-list", lambda d: ["trial", "--controller", "pd", "--gains", str(_text(d / "g.yaml", "- 1\n- 2\n")),
                                    "--params", PARAMS], "not a gains file"),
    ("trial-gains-binary", lambda d: ["trial", "--controller", "pd", "--gains", str(_bytes(d / "g.yaml", b"\x00\xff" * 9)),
                                      "--params", PARAMS], "g.yaml"),
    ("trial-gains-no-values", lambda d: ["trial", "--controller", "pd", "--gains", str(_text(d / "g.yaml", "a: 1\n")),
                                         "--params", PARAMS], "no `values`"),
    ("trial-theta0-outside", lambda d: ["trial", "--controller", "pd", "--theta0-deg", "40", "--params", PARAMS,
                                        "--raw-dir", str(d / "tr"), "--processed-dir", str(d / "tp")], "start window"),
    ("trial-out-folder", lambda d: ["trial", "--controller", "pd", "--out", str(d / "out"), "--params", PARAMS], "is a folder"),
    ("trial-raw-dir-file", lambda d: ["trial", "--controller", "pd", "--raw-dir", str(d / "out" / "friction.json"),
                                      "--params", PARAMS], "is a file, not a folder"),
    ("trial-resume-nothing", lambda d: ["trial", "--controller", "pd", "--resume", "--params", PARAMS,
                                        "--processed-dir", str(d / "tp")], "nothing to resume"),
    ("trial-friction-missing", lambda d: ["trial", "--controller", "pd", "--friction", str(d / "nf.json"),
                                          "--params", PARAMS], "nf.json"),
    # ---- fit friction / motor / synth
    ("fit-friction-missing", lambda d: ["fit", "friction", str(d / "nope.csv"), "--out", str(d / "f.json")], "no such file"),
    ("fit-friction-folder", lambda d: ["fit", "friction", str(d / "out"), "--out", str(d / "f.json")], "out"),
    ("fit-friction-text-cell", lambda d: ["fit", "friction", str(_text(d / "d.csv", "t_s,theta_rad\n0,1\n0.1,abc\n")),
                                          "--out", str(d / "f.json")], "column theta_rad"),
    ("fit-friction-few-samples", lambda d: ["fit", "friction", str(_text(d / "d.csv", "t_s,theta_rad\n0,1\n0.1,1.1\n")),
                                            "--out", str(d / "f.json")], "too few"),
    ("fit-friction-time-back", lambda d: ["fit", "friction", str(_text(d / "d.csv", "t_s,theta_rad\n" + "".join(
        f"{(i if i != 100 else 50) * 0.01},{math.cos(i / 9)}\n" for i in range(300)))), "--out", str(d / "f.json")],
     "time not increasing"),
    ("fit-friction-huge-cell", lambda d: ["fit", "friction", str(_drop(d, "d.csv", theta=_one_bad_cell)),
                                          "--out", str(d / "f.json")], "line 102: theta_rad = 1e+308 is beyond any recording"),
    ("fit-friction-cal-string", lambda d: ["fit", "friction", str(_drop(d, "d.csv", meta={"rad_per_count": "0.006"})),
                                           "--out", str(d / "f.json")], "rad_per_count must be a finite number"),
    ("fit-friction-cal-null", lambda d: ["fit", "friction", str(_drop(d, "d.csv", meta={"rad_per_count": None})),
                                         "--out", str(d / "f.json")], "rad_per_count must be a finite number"),
    ("fit-friction-cal-negative", lambda d: ["fit", "friction", str(_drop(d, "d.csv", meta={"rad_per_count": -0.006})),
                                             "--out", str(d / "f.json")], "rad_per_count must be positive"),
    ("fit-friction-nested-cal", lambda d: ["fit", "friction", str(_drop(d, "d.csv", meta={"calibration": {"adc_bits": "ten"}})),
                                           "--out", str(d / "f.json")], "calibration.adc_bits"),
    ("fit-friction-sidecar-bad-json", lambda d: ["fit", "friction", str(_drop(d, "d.csv", meta="{")),
                                                 "--out", str(d / "f.json")], "unreadable metadata sidecar"),
    ("fit-friction-out-folder", lambda d: ["fit", "friction", str(_drop(d, "d.csv")), "--out", str(d / "out")], "is a folder"),
    ("fit-friction-bad-over-existing", lambda d: ["fit", "friction", str(_drop(d, "d.csv", meta={"rad_per_count": -1})),
                                                  "--out", str(d / "out" / "friction.json")], "must be positive"),
    ("fit-motor-wheel-text", lambda d: ["fit", "motor", str(_step(d, "s.csv", meta={"wheel": "x"})), "--out", str(d / "m.json")],
     "wheel must be 1 or 2"),
    ("fit-motor-wheel-arg", lambda d: ["fit", "motor", str(_step(d, "s.csv")), "--wheel", "3", "--out", str(d / "m.json")],
     "--wheel"),
    ("fit-motor-no-omega", lambda d: ["fit", "motor", str(_text(d / "s.csv", "t_s,voltage_V\n0,0\n")), "--out", str(d / "m.json")],
     "omega_rad_s"),
    ("fit-motor-rate-negative", lambda d: ["fit", "motor", str(_step(d, "s.csv", meta={"wheel": 2, "sample_rate_hz": -500})),
                                           "--out", str(d / "m.json")], "sample_rate_hz must be positive"),
    ("synth-out-dir-file", lambda d: ["synth", "--out-dir", str(d / "out" / "friction.json"), "--params", PARAMS],
     "is a file, not a folder"),
    # ---- estimate
    ("estimate-rate-zero", lambda d: ["estimate", str(_drop(d, "d.csv")), "--rate-hz", "0"], "--rate-hz"),
    ("estimate-window-negative", lambda d: ["estimate", "tune", str(_drop(d, "d.csv")), "--window-s", "-1"], "--window-s"),
    ("estimate-missing", lambda d: ["estimate", str(d / "nope.csv"), "--out", str(d / "e.csv"), "--params", PARAMS],
     "no such file"),
    ("estimate-sidecar-fit-rejects", lambda d: ["estimate", str(_drop(d, "d.csv", meta={"rad_per_count": -0.006})),
                                                "--out", str(d / "e.csv"), "--params", PARAMS], "rad_per_count must be positive"),
    ("estimate-out-folder", lambda d: ["estimate", str(_drop(d, "d.csv")), "--out", str(d / "out"), "--params", PARAMS],
     "is a folder"),
    ("estimate-header-under-file", lambda d: ["estimate", "gains", "--header", str(d / "out" / "friction.json" / "g.h"),
                                              "--params", PARAMS], "is a file, not a folder"),
    # ---- tune
    ("tune-draws-negative", lambda d: ["tune", "--controller", "pd", "--draws", "-1"], "--draws"),
    ("tune-budget-zero", lambda d: ["tune", "--controller", "pd", "--budget", "0"], "--budget"),
    ("tune-friction-not-json", lambda d: ["tune", "--controller", "pd", "--friction", str(_text(d / "f.json", "{")),
                                          "--params", PARAMS, "--budget", "1", "--draws", "2"], "f.json"),
    ("tune-out-folder", lambda d: ["tune", "--controller", "pd", "--out", str(d / "out"), "--params", PARAMS], "is a folder"),
    # ---- simulate
    ("simulate-duration-negative", lambda d: ["simulate", "--controller", "pd", "--duration", "-1"], "sim.duration"),
    ("simulate-rate-zero", lambda d: ["simulate", "--controller", "pd", "--rate-hz", "0"], "control.rate_hz"),
    ("simulate-out-dir-file", lambda d: ["simulate", "--controller", "pd", "--out-dir", str(d / "out" / "friction.json"),
                                         "--params", PARAMS], "is a file, not a folder"),
    ("simulate-friction-missing", lambda d: ["simulate", "--controller", "pd", "--friction", str(d / "nf.json"),
                                             "--params", PARAMS], "nf.json"),
    ("simulate-as-trial-one", lambda d: ["simulate", "--controller", "pd", "--as-trial", "1", "--out-dir", str(d / "s"),
                                         "--params", PARAMS], "--as-trial 1"),
    ("simulate-controller", lambda d: ["simulate", "--controller", "mpc"], "--controller"),
    # ---- report
    ("report-out-file", lambda d: ["report", "--out", str(d / "out" / "friction.json"), "--params", PARAMS],
     "is a file, not a folder"),
    # ---- no such command
    ("unknown-command", lambda d: ["calibrate-everything"], "unknown command 'calibrate-everything' (choose from"),
    ("misspelt-command", lambda d: ["simulat", "--controller", "smc"], "unknown command 'simulat' (did you mean simulate?)"),
    ("misspelt-sub-command", lambda d: ["capture", "drp"], "unknown command 'drp' (did you mean drop?)"),
    ("misspelt-choice", lambda d: ["simulate", "--controller", "smcc"], "invalid choice 'smcc' (did you mean smc?)"),
    ("misspelt-action", lambda d: ["estimate", "tnue", "x.csv"], "estimate tnue: no such action (did you mean tune?)"),
    ("unknown-action", lambda d: ["estimate", "frobnicate"], "no such action (choose from tune, gains"),
    # ---- init
    ("init-wheel1-lighter", lambda d: ["init", "--yes", "--out", str(d / "p.yaml"), "--m1", "0.1", "--m2", "0.2"],
     "--m1 0.1 kg must exceed --m2 0.2 kg"),
    ("init-wheel-past-pivot", lambda d: ["init", "--yes", "--out", str(d / "p.yaml"), "--r2", "0.3", "--l", "0.5"],
     "--r2 0.3 m must be under half the rod"),
    ("init-pot-turns-zero", lambda d: ["init", "--yes", "--out", str(d / "p.yaml"), "--pot-turns", "0"], "--pot-turns"),
    ("init-out-exists", lambda d: ["init", "--yes", "--out", str(d / "out" / "friction.json")], "exists; --force"),
    ("init-from-missing", lambda d: ["init", "--yes", "--out", str(d / "p.yaml"), "--from", str(d / "nope.yaml")],
     "nope.yaml: no such file"),
    ("init-from-bad", lambda d: ["init", "--yes", "--out", str(d / "p.yaml"), "--from", str(d / "out" / "friction.json")],
     "friction.json"),
]


def _text(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else b"<dir>") for p in sorted(root.rglob("*"))}


@pytest.fixture
def folder(tmp_path, monkeypatch):
    root = tmp_path / "work"
    (root / "raw").mkdir(parents=True)
    (root / "out").mkdir()
    _raw(root / "raw", "good.csv")
    (root / "out" / "friction.json").write_text('{"Cv": 1e-4, "note": "an earlier result"}\n')
    (root / "out" / "drop.csv").write_text("t,theta\n0,1\n")
    (root / "out" / "drop.meta.json").write_text("{}\n")
    (root / "params.yaml").symlink_to(ROOT / "params.yaml")   # the default --params
    monkeypatch.setenv("RWP_LOCK_DIR", str(tmp_path / "locks"))
    monkeypatch.chdir(root)          # default destinations (data/raw, data/processed) land here
    return root


def test_battery_counts_every_sub_command():
    commands = {case[0].split("-")[0] for case in CASES}
    assert commands >= {"ingest", "capture", "rig", "trial", "fit", "estimate", "tune", "simulate", "report", "synth",
                        "init"}
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("name,setup,words", CASES, ids=[c[0] for c in CASES])
def test_bad_input_ends_in_one_line_and_changes_nothing(folder, name, setup, words):
    argv = setup(folder)
    before = _snapshot(folder)
    err, out = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out):
        try:
            rc = main(argv)
        except SystemExit as exc:      # argparse's own errors
            rc = exc.code
    text = err.getvalue()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert rc not in (0, None), f"exit 0 for {argv}: {text}{out.getvalue()}"
    assert "Traceback" not in text
    assert len(lines) == 1, text
    assert words in lines[0], lines[0]
    assert _snapshot(folder) == before, "a failed command changed or wrote files"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_unwritable_destination_is_refused_before_work(folder):
    locked = folder / "locked"
    locked.mkdir()
    locked.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        err = io.StringIO()
        with redirect_stderr(err):
            rc = main(["ingest", str(folder / "raw" / "good.csv"), "--out", str(locked / "x.csv")])
        assert rc == 2 and "permission denied" in err.getvalue()
    finally:
        locked.chmod(stat.S_IRWXU)
