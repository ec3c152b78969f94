"""Trial metrics of the two virtual-rig engines on the same plant, hold and gains.

Run: ``python benchmarks/compare_engines.py [--seconds S] [--elf PATH]`` (needs
``make -C firmware sim``); prints JSON: per law, IAE [deg s], max |theta| [deg] and the
RMS of theta over the second half [deg] of the *true* angle during the trial,
for the Python virtual rig and for the compiled firmware in simavr. The
virtual rig is run with its truth equal to the nominal plant (no
``virtual_rig.truth``), so both see the same physics.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.control.controller import gains_of  # noqa: E402
from pipeline.model.params import params_from_dict  # noqa: E402
from pipeline.rig import protocol as P  # noqa: E402
from pipeline.rig.firmware_engine import DEFAULT_ELF, FirmwareRig  # noqa: E402
from pipeline.rig.virtual import Operator  # noqa: E402
from pipeline.rig.firmware_host import ScriptedHost, ended, event  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LAWS = {"pd": 0, "smc": 1, "pid": 2}
HOLD_DEG = 3.0


def metrics(theta_rad: np.ndarray, dt: float) -> dict[str, float]:
    th = np.degrees(np.asarray(theta_rad))
    late = th[len(th) // 2:]
    return {"iae_deg_s": round(float(np.sum(np.abs(th)) * dt), 3),
            "max_abs_deg": round(float(np.max(np.abs(th))), 3),
            "rms_late_deg": round(float(np.sqrt(np.mean(late ** 2))), 3)}


def trial_payload(params, law: str, seconds: float) -> bytes:
    """TRIAL v2 with the estimator of ``params`` (``control.estimator``)."""
    from pipeline.rig.capture import trial_estimator

    est = trial_estimator(params)
    return P.pack_trial(law, "equal_torque", 0.5, gains_of(params, law), int(seconds * 1000), 10.0,
                        est["estimator"], est["est_flags"], est["est_gains"], est["lp_a"])


def firmware_trial(data: dict, law: str, seconds: float, elf: Path) -> dict[str, float]:
    params = params_from_dict(data)
    rig = FirmwareRig(params, Operator(trial_hold_deg=HOLD_DEG, jitter_deg=0.0), seed=1, record=True, elf=elf)
    try:
        host = ScriptedHost(rig, 50)
        host.run(300, event(P.EV_RESET))
        host.command(P.TRIAL, trial_payload(params, law, seconds))
        host.run(2000, event(P.EV_TRIAL_STARTED))
        host.run(int(seconds * 1000) + 500, ended)
        tr = np.array(rig.trace)
    finally:
        rig.close()
    return metrics(tr[tr[:, 7] == P.MODE_TRIAL, 1], 1e-3)


def python_trial(data: dict, law: str, seconds: float) -> dict[str, float]:
    from pipeline.rig import protocol as P
    from pipeline.rig.virtual import VirtualRig, spec_from_dict

    params = params_from_dict(data)
    rig = VirtualRig(spec_from_dict(data, seed=1))
    seq = 0

    def frame(msg_type: int, payload: bytes = b"") -> bytes:
        nonlocal seq
        seq += 1
        return P.encode(msg_type, seq - 1, payload)

    pending = (frame(P.SIM_OPERATOR, P.pack_sim_operator(HOLD_DEG, 0.0, 1000))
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
        rig.outbox.clear()
    return metrics(np.array(theta), 1.0 / rate)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--elf", type=Path, default=DEFAULT_ELF)
    args = ap.parse_args()
    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    data.pop("virtual_rig", None)             # truth = the nominal plant, for both engines
    out = {"hold_deg": HOLD_DEG, "trial_s": args.seconds, "elf": str(args.elf), "estimators": {}}
    for est in ("fd", "kalman_model"):  # the paper's raw differences; the tuned model-aided filter
        d = {**data, "control": {**data["control"], "estimator": est}}
        out["estimators"][est] = {law: {"firmware": firmware_trial(d, law, args.seconds, args.elf),
                                        "python": python_trial(d, law, args.seconds)} for law in LAWS}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
