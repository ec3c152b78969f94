"""The compiled firmware's timing on a simulated ATmega328P (simavr, 16 MHz).

Run: ``python benchmarks/bench_firmware.py [--seconds S] [--no-1khz]`` (needs
``make -C firmware sim``; prints JSON). Figures, per control law (trial mode,
estimator included, equal-torque allocation, the params.yaml gains):

- cycles of the control period's work, counted by the harness between the
  sketch's GPIOR0 markers, every interrupt that ran meanwhile included:
  ``analogRead``, ``rig_tick`` (estimator, law, allocation, PWM, telemetry
  frame queued) and the whole (+ PWM/relay writes); mean and worst;
- as a fraction of the period at 500 Hz (32 000 cycles) and 1 kHz (16 000);
- telemetry throughput (bytes/s the rig sent) against the link's 25 000
  bytes/s (250 000 baud 8N1, exact: UBRR = 7 with U2X; at 115 200 the Uno's UBRR = 16 with U2X gave 117 647
  baud, 11 765 bytes/s), and telemetry frames lost (SEQ gaps);
- the serial RX buffer: bytes the UART received that the sketch never read,
  at the host's heartbeat rate (one per 50 ms) and faster.

With ``--no-1khz`` skipped: the same firmware rebuilt with
``control.rate_hz: 1000`` in a scratch copy, to see whether it keeps 1 kHz.
Target: the worst period's work below the period at the default
500 Hz; the RX buffer never overflows at the host's rate.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline import yamlio  # noqa: E402
from pipeline.control.controller import gains_of  # noqa: E402
from pipeline.model.params import params_from_dict  # noqa: E402
from pipeline.rig import protocol as P  # noqa: E402
from pipeline.vrig.simavr_firmware import DEFAULT_ELF, DEFAULT_HARNESS, FirmwareRig  # noqa: E402
from pipeline.vrig.bench import Operator  # noqa: E402
from pipeline.vrig.scripted_host import ScriptedHost, ended, event  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
F_CPU = 16_000_000
LINK_BYTES_S = 25_000   # 250 000 baud 8N1 (PROTOCOL.md)
LAWS = {"pd": 0, "smc": 1, "pid": 2}


def build_variant(rate_hz: int, workdir: Path) -> Path:
    """The firmware rebuilt at ``rate_hz`` in a copy of firmware/ (header from params.yaml)."""
    data = yamlio.load((ROOT / "params.yaml").read_text())
    data["control"]["rate_hz"] = rate_hz
    (workdir / "params.yaml").write_text(yaml.safe_dump(data))
    fw = workdir / "firmware"
    shutil.copytree(ROOT / "firmware", fw, ignore=shutil.ignore_patterns("build"))
    subprocess.run([sys.executable, str(ROOT / "pipeline/rig/firmware_header.py"), str(workdir / "params.yaml"),
                    str(fw / "rwp/generated_params.h")], check=True, capture_output=True)
    subprocess.run(["make", "-C", str(fw), "build/rwp.elf", "PARAMS=/nonexistent"], check=True,
                   capture_output=True)
    return fw / "build" / "rwp.elf"


def booted(rig: FirmwareRig, heartbeat_ms: int | None) -> ScriptedHost:
    host = ScriptedHost(rig, heartbeat_ms)
    if host.run(300, event(P.EV_RESET)) is None:
        raise RuntimeError("the firmware did not boot")
    return host


# the paper's raw differences, the tuned model-aided filter, and that with the rest inside the
# upright code (control.rest: the tuned configuration)
ESTIMATORS = ("fd", "kalman_model", "kalman_model+rest")


def trial(elf: Path, law: str, seconds: float, heartbeat_ms: int, rate_hz: int,
          estimator: str = "kalman_model") -> dict:
    """One trial of ``law`` with ``estimator``; cycles per period, link bytes, telemetry lost, RX overflow."""
    import dataclasses

    from pipeline.rig.capture import trial_estimator

    data = yamlio.load((ROOT / "params.yaml").read_text())
    params = params_from_dict(data)
    kind, _, rest = estimator.partition("+")
    params = params.replace(control=dataclasses.replace(
        params.control, estimator=kind, rate_hz=rate_hz,
        rest=dataclasses.replace(params.control.rest, enabled=rest == "rest")))
    est = trial_estimator(params)
    rig = FirmwareRig(params, Operator(trial_hold_deg=3.0, jitter_deg=0.0), seed=1, elf=elf,
                      harness=DEFAULT_HARNESS)
    try:
        host = booted(rig, 50)
        payload = P.pack_trial(law, "equal_torque", 0.5, gains_of(params, law), int(seconds * 1000), 10.0,
                               est["estimator"], est["est_flags"], est["est_gains"], est["lp_a"])
        if host.command(P.TRIAL, payload) != P.ACK_OK:
            raise RuntimeError("TRIAL refused")
        if host.run(2000, event(P.EV_TRIAL_STARTED)) is None:
            raise RuntimeError("trial never started")
        host.heartbeat_ms = heartbeat_ms
        n0, ms0, bytes0 = len(host.frames), rig.ms, host.bytes_in
        f = host.run(int(seconds * 3000) + 500, ended)        # a late loop takes longer
        end = f.payload[0] if f is not None else None
        span_s = (rig.ms - ms0) * 1e-3
        link_bytes = host.bytes_in - bytes0
        frames = [fr for _, fr in host.frames[n0:]]
        seqs = np.array([fr.seq for fr in frames])
        lost = int(((np.diff(seqs) - 1) % 256).sum())
        n_tel = sum(fr.msg_type == P.TELEMETRY for fr in frames)
        host.heartbeat_ms = None
        host.run(100)                              # let the last received bytes be read
        delivered, consumed = rig.rx
        marks = np.array(rig.timing.by_key.get((P.MODE_TRIAL, LAWS[law]), []), dtype=float)
        every = np.array([m for v in rig.timing.by_key.values() for m in v], dtype=float)
    finally:
        rig.close()
    period = F_CPU / rate_hz
    out = {"end_event": end, "periods_timed": len(marks),
           "telemetry_bytes_s": round(n_tel * (P.OVERHEAD + 12) / span_s, 1),
           "link_bytes_s": round(link_bytes / span_s, 1),
           "link_fraction": round(link_bytes / span_s / LINK_BYTES_S, 3),
           "frames_lost": lost, "rx_bytes_unread": int(delivered - consumed)}
    if len(marks) > 2:
        # sampling instants: analogRead starts one period apart, give or take the loop's latency
        gaps = np.diff(marks[:, 3]) % 2**32
        gaps = gaps[gaps < 1.5 * period]                # a skipped period is counted apart
        out["control_rate_hz"] = round(len(marks) / span_s, 1)
        out["sampling_jitter_us_max"] = round(float(np.max(np.abs(gaps - period))) / 16, 1)
        out["sampling_jitter_us_rms"] = round(float(np.sqrt(np.mean((gaps - period) ** 2))) / 16, 2)
        for i, name in enumerate(("analogread", "rig_tick", "period_work")):
            out[f"{name}_cycles_mean"] = round(float(marks[:, i].mean()), 1)
            out[f"{name}_cycles_worst"] = int(marks[:, i].max())
        # any period of the run (idle, armed, the switch to trial): a bound whatever the mode
        out["period_work_cycles_worst_any_mode"] = int(every[:, 2].max())
        out["worst_fraction_of_period"] = round(out["period_work_cycles_worst"] / period, 3)
        out["worst_fraction_at_500hz"] = round(out["period_work_cycles_worst"] / (F_CPU / 500), 3)
        out["worst_fraction_at_1khz"] = round(out["period_work_cycles_worst"] / (F_CPU / 1000), 3)
        out["mean_fraction_at_500hz"] = round(out["period_work_cycles_mean"] / (F_CPU / 500), 3)
        out["mean_fraction_at_1khz"] = round(out["period_work_cycles_mean"] / (F_CPU / 1000), 3)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated trial length [s]")
    ap.add_argument("--no-1khz", action="store_true", help="skip the 1 kHz rebuild")
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON here (atomically)")
    ap.add_argument("--jobs", type=int, default=2, help="simavr runs at a time (default 2, the cores)")
    args = ap.parse_args()
    subprocess.run(["make", "-C", str(ROOT / "firmware"), "sim"], check=True, capture_output=True)
    from pipeline.atomic_files import sha256

    result: dict = {"mcu": "ATmega328P @ 16 MHz (simavr 1.6)", "elf": str(DEFAULT_ELF.relative_to(ROOT)),
                    "elf_sha256": sha256(DEFAULT_ELF), "source": "compiled firmware in simavr, Python plant",
                    "trial_s": args.seconds, "allocation": "equal_torque", "link_limit_bytes_s": LINK_BYTES_S,
                    "rate_500hz": {}}
    # The trials are independent simavr runs: two at a time on the 2-core machine; the 1 kHz
    # variant is built (in its own folder) while the 500 Hz runs go.
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(max_workers=args.jobs) as pool:
        jobs = {("rate_500hz", est, law): pool.submit(trial, DEFAULT_ELF, law, args.seconds, 50, 500, est)
                for est in ESTIMATORS for law in LAWS}
        jobs.update({("rx", hb): pool.submit(trial, DEFAULT_ELF, "smc", 2.0, hb, 500) for hb in (5, 2, 1)})
        elf_1k = None if args.no_1khz else build_variant(1000, Path(tmp))
        if elf_1k is not None:
            jobs.update({("rate_1khz", law): pool.submit(trial, elf_1k, law, min(args.seconds, 3.0), 50, 1000)
                         for law in LAWS})
        done = {key: job.result() for key, job in jobs.items()}
    for est in ESTIMATORS:
        result["rate_500hz"][est] = {law: done[("rate_500hz", est, law)] for law in LAWS}
    result["rx_stress_500hz_smc"] = {
        f"heartbeat_every_{hb}_ms": {k: v for k, v in done[("rx", hb)].items()
                                     if k in ("rx_bytes_unread", "frames_lost", "link_bytes_s", "end_event", "control_rate_hz",
                                              "period_work_cycles_worst")}
        for hb in (5, 2, 1)}
    if elf_1k is not None:
        result["rate_1khz"] = {law: done[("rate_1khz", law)] for law in LAWS}
    runs = [r for by_law in result["rate_500hz"].values() for r in by_law.values()]
    worst = max(r["period_work_cycles_worst"] for r in runs)
    result["target"] = "worst period work < 1.0 of the 500 Hz period; rx_bytes_unread == 0 at the host's rate"
    result["pass"] = bool(worst < F_CPU / 500 and all(r["rx_bytes_unread"] == 0
                                                       for r in runs))
    print(json.dumps(result, indent=2))
    if args.out is not None:
        from pipeline.atomic_files import write_json

        write_json(args.out, result)


if __name__ == "__main__":
    main()
