"""Rig link and virtual rig speed: frame budget, decoder, virtual rig, end-to-end capture.

Run: ``python benchmarks/bench_rig.py`` (prints JSON with the figures and the targets).
Targets on a 2-core machine: the host decodes TELEMETRY at least 10x faster than the rig
sends it at 500 Hz (5 000 frames/s); the virtual rig (firmware logic, plant, sensor) runs at
least 10x real time without I/O; a capture from the virtual rig at ``--speed max`` over a real
pseudo-terminal sustains at least 5x real time (2 500 frames/s) with zero loss.
``--smoke``: 3 000 frames decoded, 2 000 rig periods, a 3-s capture, no target judged (what the
test tier runs).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.model.params import params_from_dict  # noqa: E402
from pipeline import yamlio  # noqa: E402
from pipeline.rig import protocol as P  # noqa: E402
from pipeline.rig.capture import Request, capture  # noqa: E402
from pipeline.stages.rig_port import open_rig  # noqa: E402
from pipeline.rig.link import RigLink  # noqa: E402
from pipeline.vrig.bench import PythonEngine, spec_of  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BAUD_BYTES_S = 250000 / 10  # 8N1: 10 bits per byte (PROTOCOL.md's link rate)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="short runs, no target judged")
    args = ap.parse_args(argv)
    n_frames, n_periods, capture_s = (3000, 2000, 3.0) if args.smoke else (30000, 20000, 60.0)
    data = yamlio.load((ROOT / "params.yaml").read_text())
    rate = int(data["control"]["rate_hz"])
    frame = P.TELEMETRY_FRAME_BYTES

    rng = np.random.default_rng(0)
    stream = b"".join(P.encode(P.TELEMETRY, i, rng.bytes(P.LENGTHS[P.TELEMETRY])) for i in range(n_frames))
    t0 = time.perf_counter()
    dec = P.Decoder(P.RIG_TO_HOST)
    n = sum(1 for i in range(0, len(stream), 4096) for _ in dec.feed(stream[i:i + 4096]))
    decode_fps = n / (time.perf_counter() - t0)

    rig = PythonEngine(spec_of(params_from_dict(data)))
    rig.period(P.encode(P.DROP, 0, P.pack_drop(60000)))
    t0 = time.perf_counter()
    for k in range(1, n_periods):
        rig.period(P.encode(P.HEARTBEAT, k & 0xFF) if k % 25 == 0 else b"")
        rig.outbox.clear()
    rig_pps = (n_periods - 1) / (time.perf_counter() - t0)

    with tempfile.TemporaryDirectory() as tmp, open_rig("sim", params_from_dict(data), speed=0) as (ser, source, _):
        link = RigLink(ser)
        hello = link.handshake()
        t0 = time.perf_counter()
        out = capture(link, hello, Request("drop", capture_s), Path(tmp) / "b.csv", source, progress=False,
                      say=lambda m: None)
        capture_fps = out.received / (time.perf_counter() - t0)

    res = {
        "telemetry_frame_bytes": frame,
        "rate_hz": rate,
        "link_bytes_per_s": rate * frame,
        "link_fraction_250000_8N1": round(rate * frame / BAUD_BYTES_S, 4),
        "decode_frames_per_s": round(decode_fps),
        "decode_target_frames_per_s": 10 * rate,
        "virtual_rig_periods_per_s": round(rig_pps),
        "virtual_rig_target_periods_per_s": 10 * rate,
        "capture_s": capture_s,
        "capture_frames_per_s": round(capture_fps),
        "capture_target_frames_per_s": 5 * rate,
        "capture_lost": out.lost,
        "capture_rejected": out.rejected,
        "capture_received": out.received,
        "smoke": args.smoke,
    }
    complete = out.lost == 0 and out.rejected == 0 and out.received == round(capture_s * rate)
    res["capture_complete"] = complete
    res["pass"] = None if args.smoke else (decode_fps >= 10 * rate and rig_pps >= 10 * rate
                                           and capture_fps >= 5 * rate and complete)
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
