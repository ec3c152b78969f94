"""Link headroom on the compiled firmware, in real time, with the host's heartbeats.

Run: ``python benchmarks/bench_link.py [--seconds S]`` (needs ``make -C firmware sim``).
Serves ``firmware/build/rwp.elf`` in simavr on a pseudo-terminal from a separate process
(``rwp rig sim --engine firmware --speed 1``: the UART's byte time follows the firmware's own
UBRR, so the simulated line runs at the firmware's baud rate), then records a drop, a step
and a trial through it as ``rwp capture`` does (heartbeats, ACKs and all) and prints JSON:
per kind the telemetry frames received, lost (sequence gaps) and rejected, and the rig-to-host
bytes per second of rig time against the line's capacity (``baud / 10`` bytes/s, 8N1).
Target: 0 frames lost in every kind; utilisation well under 1 (room for answers and events).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeline.model.params import params_from_dict  # noqa: E402
from pipeline.control.controller import gains_of  # noqa: E402
from pipeline.rig.capture import BAUD, Request, capture, trial_estimator  # noqa: E402
from pipeline.stages.rig_port import open_rig  # noqa: E402
from pipeline.rig.link import RigLink  # noqa: E402


class Counting:
    """A serial port that counts the bytes read from it."""

    def __init__(self, ser):
        self.ser, self.bytes_in = ser, 0

    def read(self, n):
        data = self.ser.read(n)
        self.bytes_in += len(data)
        return data

    def __getattr__(self, name):
        return getattr(self.ser, name)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0, help="length of each capture [s]")
    args = ap.parse_args()
    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    params = params_from_dict(data)
    sim = subprocess.Popen([sys.executable, "-m", "pipeline", "rig", "sim", "--engine", "firmware", "--speed", "1",
                            "--print-port"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    port = sim.stdout.readline().strip()
    if not port:
        sys.exit("no firmware rig (make -C firmware sim)")
    reqs = [Request("drop", args.seconds), Request("step", args.seconds, pre_s=0.5),
            Request("trial", args.seconds, law="pd", gains=gains_of(params, "pd"), hold_deg=3.0,
                    **trial_estimator(params))]
    out = {"baud": BAUD, "capacity_bytes_s": BAUD / 10, "seconds": args.seconds, "kinds": {}}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for req in reqs:
                with open_rig(port, params_from_dict(data)) as (ser, source, _):
                    counting = Counting(ser)
                    link = RigLink(counting)
                    hello = link.handshake()
                    t0, b0 = time.monotonic(), counting.bytes_in
                    o = capture(link, hello, req, Path(tmp) / f"{req.kind}.csv", source, progress=False,
                                say=lambda m: None)
                    # per second of the rig's clock (every telemetry period sent, received or lost):
                    # the wall clock also holds the simulator's slips on a busy machine
                    rig_s = (o.received + o.lost) / hello.rate_hz
                    rate = (counting.bytes_in - b0) / rig_s
                    wall = time.monotonic() - t0
                out["kinds"][req.kind] = {"received": o.received, "lost": o.lost, "rejected": o.rejected,
                                          "complete": o.complete, "end": o.end_reason,
                                          "rig_to_host_bytes_s": round(rate), "utilisation": round(rate / (BAUD / 10), 3),
                                          "wall_s": round(wall, 2), "rig_s": round(rig_s, 2)}
    finally:
        sim.terminate()
        sim.wait()
    out["target"] = "0 lost in every kind"
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
