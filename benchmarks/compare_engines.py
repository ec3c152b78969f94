"""Trial metrics of the two virtual-rig engines on the same plant, holds and gains.

Run: ``python benchmarks/compare_engines.py [--seconds S] [--repeats N] [--noise COUNTS]
[--elf PATH]`` (needs ``make -C firmware sim``); prints JSON: per estimator and law, for
the Python virtual rig and for the compiled firmware in simavr, each repeat's IAE
[deg s], max |theta| [deg], RMS of theta over the second half [deg] of the *true* angle
during the trial and the event that ended it, their mean and spread, and ``agree``: no
repeat fell on either engine and the mean IAEs differ by at most 3 x sqrt(s_fw^2 + s_py^2)
(the criterion of tests/vrig/test_simavr_firmware.py). The virtual rig is run with its truth
equal to the nominal plant (no ``virtual_rig.truth``), so both see the same physics;
repeat k uses seed k on both engines, so both are held at the same angle (3 deg plus the
operator's 0.5-deg jitter) and, with ``--noise``, see the same ADC noise statistics.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline import yamlio  # noqa: E402
from pipeline.control.controller import gains_of  # noqa: E402
from pipeline.model.params import params_from_dict  # noqa: E402
from pipeline.rig import protocol as P  # noqa: E402
from pipeline.vrig.simavr_firmware import DEFAULT_ELF, FirmwareRig  # noqa: E402
from pipeline.vrig.scripted_host import ScriptedHost, ended, event  # noqa: E402
from pipeline.vrig.bench import Operator, PythonEngine, spec_of  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LAWS = {"pd": 0, "smc": 1, "pid": 2}
HOLD_DEG = 3.0
JITTER_DEG = 0.5
END_NAMES = {P.EV_END: "END", P.EV_ANGLE_LIMIT: "ANGLE_LIMIT", P.EV_WATCHDOG: "WATCHDOG"}


def metrics(theta_rad: np.ndarray, dt: float, end: int | None) -> dict:
    th = np.degrees(np.asarray(theta_rad))
    late = th[len(th) // 2:]
    return {"iae_deg_s": round(float(np.sum(np.abs(th)) * dt), 3),
            "max_abs_deg": round(float(np.max(np.abs(th))), 3),
            "rms_late_deg": round(float(np.sqrt(np.mean(late ** 2))), 3),
            "end": END_NAMES.get(end, str(end))}


def trial_payload(params, law: str, seconds: float) -> bytes:
    """TRIAL v2 with the estimator of ``params`` (``control.estimator``)."""
    from pipeline.rig.capture import trial_estimator

    est = trial_estimator(params)
    return P.pack_trial(law, "equal_torque", 0.5, gains_of(params, law), int(seconds * 1000), 10.0,
                        est["estimator"], est["est_flags"], est["est_gains"], est["lp_a"])


def firmware_trial(data: dict, law: str, seconds: float, elf: Path, seed: int) -> dict:
    params = params_from_dict(data)
    rig = FirmwareRig(params, Operator(trial_hold_deg=HOLD_DEG, jitter_deg=JITTER_DEG), seed=seed,
                      record=True, elf=elf)
    try:
        host = ScriptedHost(rig, 50)
        host.run(300, event(P.EV_RESET))
        host.command(P.TRIAL, trial_payload(params, law, seconds))
        host.run(2000, event(P.EV_TRIAL_STARTED))
        last = host.run(int(seconds * 1000) + 500, ended)
        tr = np.array(rig.trace)
    finally:
        rig.close()
    return metrics(tr[tr[:, 7] == P.MODE_TRIAL, 1], 1e-3, None if last is None else last.payload[0])


def python_trial(data: dict, law: str, seconds: float, seed: int) -> dict:
    params = params_from_dict(data)
    rig = PythonEngine(spec_of(params_from_dict(data), seed=seed))
    dec, seq, end = P.Decoder(), 0, None

    def frame(msg_type: int, payload: bytes = b"") -> bytes:
        nonlocal seq
        seq += 1
        return P.encode(msg_type, seq - 1, payload)

    pending = (frame(P.SIM_OPERATOR, P.pack_sim_operator(HOLD_DEG, JITTER_DEG, 1000))
               + frame(P.TRIAL, trial_payload(params, law, seconds)))
    theta = []
    rate = params.control.rate_hz
    for k in range(int((seconds + 2.0) * rate)):
        if k and k % 25 == 0:
            pending += frame(P.HEARTBEAT)
        rig.period(pending)
        pending = b""
        if rig.fw.mode == P.MODE_TRIAL:
            theta.append(rig.x[0])
        for f in dec.feed(b"".join(b for b, _ in rig.outbox)):
            if ended(f) and end is None:
                end = f.payload[0]
        rig.outbox.clear()
    return metrics(np.array(theta), 1.0 / rate, end)


def summary(runs: list[dict]) -> dict:
    iae = [r["iae_deg_s"] for r in runs]
    return {"iae_mean": round(float(np.mean(iae)), 3), "iae_std": round(float(np.std(iae, ddof=1)), 3)
            if len(iae) > 1 else 0.0, "all_end": all(r["end"] == "END" for r in runs), "repeats": runs}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--repeats", type=int, default=3, help="seeds 1..N on both engines")
    ap.add_argument("--noise", type=float, default=0.0, help="ADC noise of the plant [counts, 1 sigma]")
    ap.add_argument("--elf", type=Path, default=DEFAULT_ELF)
    args = ap.parse_args()
    data = yamlio.load((ROOT / "params.yaml").read_text())
    data.pop("virtual_rig", None)             # truth = the nominal plant, for both engines
    data["sensor"] = {**data["sensor"], "noise_counts": args.noise}
    out = {"hold_deg": HOLD_DEG, "jitter_deg": JITTER_DEG, "noise_counts": args.noise, "trial_s": args.seconds,
           "repeats": args.repeats, "elf": str(args.elf), "estimators": {}}
    seeds = range(1, args.repeats + 1)
    for est in ("fd", "kalman_model"):  # the paper's raw differences; the tuned model-aided filter
        d = {**data, "control": {**data["control"], "estimator": est}}
        out["estimators"][est] = {}
        for law in LAWS:
            fw = summary([firmware_trial(d, law, args.seconds, args.elf, s) for s in seeds])
            py = summary([python_trial(d, law, args.seconds, s) for s in seeds])
            spread = math.hypot(fw["iae_std"], py["iae_std"])
            agree = fw["all_end"] and py["all_end"] and abs(fw["iae_mean"] - py["iae_mean"]) <= 3 * spread
            out["estimators"][est][law] = {"firmware": fw, "python": py, "agree": bool(agree)}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
