"""Soak: five minutes of real-time trials through a lossy link, every frame accounted for.

The virtual rig runs in its own process (``rwp rig sim``, real time), the host in
another (``rwp trial``, ten 30 s repeats); between them the fault proxy drops 3 %
of the trial frames and corrupts 2 % more (a flipped bit, a cut frame, a byte lost
or doubled: each one lost and one rejected). Checked frame by frame: every row the
host recorded is a frame the rig sent, unaltered, once, in order, and only the
harmed frames are missing; each repeat's lost and rejected counts are exactly the
faults applied in it; and neither process's memory grows.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.rig import protocol as P
from pipeline.vrig.link_faults import CORRUPTIONS, EFFECT, FaultProxy, Schedule
from tests.conftest import sigint_as_default
from tests.paths import ROOT

REPEATS, DURATION_S, RATE_HZ = 10, 30, 500
MARGIN = 20                          # no fault within 20 frames of a trial's ends: counts are per repeat
PER_REPEAT = DURATION_S * RATE_HZ - 2 * MARGIN
COLS = ["seq", "tick", "adc", "pwm1", "pwm2", "aux", "mode", "flags"]
# A leak of one recorded row per frame (a tuple of nine ints, about 200 bytes) over the last four
# minutes (120 000 frames) would be 24 MB; 5 MB of growth catches one of 40 bytes per frame.
FLAT_MB = 5.0


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError(f"no VmRSS for {pid}")


def _first_difference(rows: pd.DataFrame, expect: pd.DataFrame, proxy: FaultProxy) -> str:
    """Where the host's rows first part from the frames the proxy let through, and what the proxy did there."""
    a, b = rows.to_numpy(), expect.to_numpy()
    n = min(len(a), len(b))
    differ = np.flatnonzero((a[:n] != b[:n]).any(axis=1))
    i = int(differ[0]) if len(differ) else n
    kept = np.flatnonzero(~pd.Index(range(len(proxy.log))).isin(proxy.gone))
    pos = int(kept[min(i, len(kept) - 1)])
    near = range(pos - 8, pos + 9)
    return (f"{len(a)} rows recorded, {len(b)} expected; first difference at row {i} (log position {pos})\n"
            f"recorded:\n{rows.iloc[max(0, i - 3):i + 4]}\nexpected:\n{expect.iloc[max(0, i - 3):i + 4]}\n"
            f"harmed there: {[g for g in proxy.gone if g in near]}; "
            f"rig skips there: {({k: v for k, v in proxy.skipped.items() if k in near})}; "
            f"largest rig skips: {sorted(proxy.skipped.values())[-5:]}")


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads memory from /proc")
def test_five_minutes_of_trials_through_a_lossy_link(tmp_path):
    n = REPEATS * PER_REPEAT
    counts = {"drop": round(0.03 * n), **{k: round(0.02 * n / len(CORRUPTIONS)) for k in CORRUPTIONS}}
    schedule = Schedule.random(5, n, counts, gap=4, margin=0)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    params = str(ROOT / "params.yaml")
    rig = subprocess.Popen([sys.executable, "-m", "pipeline", "rig", "sim", "--speed", "1", "--print-port",
                            "--transport", "pty",    # the fault proxy sits between two terminals
                            "--seed", "3", "--params", params], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, preexec_fn=sigint_as_default)   # stopped by SIGINT below
    proxy = None
    try:
        port = rig.stdout.readline().strip()
        proxy = FaultProxy(port, schedule, keep_log=True,
                           eligible=lambda t: t.mode == P.MODE_TRIAL and MARGIN <= t.tick < DURATION_S * RATE_HZ - MARGIN)
        proxy.start()
        host = subprocess.Popen([sys.executable, "-m", "pipeline", "trial", "--port", proxy.path, "--controller", "pd",
                                 "--repeats", str(REPEATS), "--duration", str(DURATION_S), "--label", "soak",
                                 "--raw-dir", str(tmp_path / "raw"), "--processed-dir", str(tmp_path / "proc"),
                                 "--no-progress", "--params", params], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        t0, rss = time.monotonic(), []
        while host.poll() is None and time.monotonic() - t0 < 900:
            rss.append((time.monotonic() - t0, _rss_mb(host.pid), _rss_mb(rig.pid)))
            time.sleep(5)
        _, err = host.communicate(timeout=60)
    finally:
        if proxy is not None:
            proxy.close()
        rig.send_signal(signal.SIGINT)
        rig.communicate(timeout=30)
    assert host.returncode == 0, err[-3000:]
    wall = rss[-1][0]
    assert wall > 300, f"{wall:.0f} s: five minutes of real time"

    # every fault applied, and every row a frame the rig sent, unaltered, once, in order
    assert sorted(a.kind for a in proxy.applied) == sorted(k for k, c in counts.items() for _ in range(c))
    sent = pd.DataFrame(proxy.log, columns=COLS)
    expect = sent.drop(index=proxy.gone).reset_index(drop=True)
    summary = json.loads((tmp_path / "proc" / "soak_pd.json").read_text())
    raws = [Path(r["raw"]) for r in summary["repeats"]]
    assert len(raws) == REPEATS and all(r["complete"] for r in summary["repeats"])
    rows = pd.concat([pd.read_csv(p) for p in raws], ignore_index=True)
    assert rows[COLS].equals(expect[COLS]), _first_difference(rows[COLS], expect[COLS], proxy)
    assert sum(proxy.skipped.values()) < 0.01 * len(sent), "the rig itself skipped over 1 % of its frames"

    # each repeat's counts are the faults applied within it (none lies within MARGIN of a repeat's ends)
    lengths = [len(pd.read_csv(p)) for p in raws]
    kept = np.flatnonzero(~sent.index.isin(proxy.gone))            # log position of each recorded row
    bounds = [int(kept[o]) for o in np.cumsum([0] + lengths[:-1])] + [len(sent)]
    harm = {pos: a.kind for pos, a in zip(proxy.gone, [a for a in proxy.applied if EFFECT[a.kind][0]])}
    for k, raw in enumerate(raws):
        meta = json.loads(raw.with_name(raw.name[:-len(".csv")] + ".meta.json").read_text())
        inside = [pos for pos in proxy.gone if bounds[k] <= pos < bounds[k + 1]]
        rejected = sum(EFFECT[harm[pos]][1] for pos in inside)
        # frames the rig itself skipped (a loaded machine: the rig drops telemetry it cannot send in
        # time, as the firmware does on a full link) are lost too, and the proxy saw their gaps
        skipped = sum(n for pos, n in proxy.skipped.items() if bounds[k] < pos < bounds[k + 1])
        assert (meta["frames_lost"], meta["frames_rejected"]) == (len(inside) + skipped, rejected), raw.name
        assert meta["frames_received"] == lengths[k]

    # memory flat in both processes: the last minute against the second (after start-up)
    def mb(col: int, t_from: float, t_to: float) -> float:
        return float(np.median([r[col] for r in rss if t_from <= r[0] < t_to]))

    for col, who in ((1, "host"), (2, "rig")):
        growth = mb(col, wall - 60, wall + 1) - mb(col, 60, 120)
        assert growth < FLAT_MB, f"{who}: {growth:.1f} MB more in the last minute than in the second"
