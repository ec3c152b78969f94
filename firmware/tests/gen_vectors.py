#!/usr/bin/env python3
"""Generate control-law parity vectors for the firmware test (test_vectors.cpp).

The reference is the pipeline's own control code (``pipeline.control``:
model.md sections 5-6, paper eqs. 15, 21-35, 36-37) evaluated in float64 by
:func:`control_step`, so the C laws are checked against exactly what the
simulator and the virtual rig run. Run it with the project's Python (the
virtual environment of the README); the repository root is put on the path.

Constants are read from the headers the firmware is built with
(generated_params.h, rig_config.h), so the comparison is against exactly the
numbers on the rig. Inputs are float32-representable so both sides start
from identical values.

    python3 firmware/tests/gen_vectors.py --header firmware/rwp/generated_params.h \
        --config firmware/rwp/rig_config.h -o build/test/vectors.json
"""

import argparse
import json
import math
import random
import re
import struct
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

LAWS = {"PD": 0, "SMC": 1, "PID": 2}
ALLOCS = {"equal_torque": 0, "equal_accel": 1, "weighted": 2, "wheel1": 3, "wheel2": 4}


def f32(x: float) -> float:
    """Nearest float32, as a Python float."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def read_defines(path: str) -> dict:
    """Numeric ``#define NAME value[f|u|UL]`` lines of a header."""
    out = {}
    pat = re.compile(r"^\s*#define\s+(\w+)\s+([-+0-9.eE]+)[fFuUlL]*\s*(/\*.*)?$")
    with open(path) as fh:
        for line in fh:
            m = pat.match(line)
            if m:
                out[m.group(1)] = float(m.group(2))
    return out


def load_params(header: str, config: str) -> dict:
    g, c = read_defines(header), read_defines(config)
    v_max = c["RIG_V_MAX"]
    return {k: f32(v) for k, v in {
        "G": g["GEN_G"], "I_eq": g["GEN_I_EQ"], "J1": g["GEN_J1"], "J2": g["GEN_J2"],
        "Cv": g["GEN_CV"], "Cc": g["GEN_CC"], "Ra": g["GEN_RA"], "Kt": g["GEN_KT"],
        "Ts": g["GEN_TS"], "v_limit": min(g["GEN_V_MAX"], v_max), "v_full_scale": v_max,
        "integ_max": c["RIG_INTEG_MAX"],
        "Kg0": g["GEN_KG0"], "Kg1": g["GEN_KG1"], "Kg2": g["GEN_KG2"],
    }.items()}


def sgn(x: float) -> float:
    return (x > 0) - (x < 0)


def round_half_away(x: float) -> int:
    return int(math.floor(abs(x) + 0.5)) * (1 if x >= 0 else -1)


def control_step(inp: dict, p: dict) -> dict:
    """One control period (theta_d = 0, e = theta, ed = thd_hat), by the pipeline's own code.

    The law, allocation, voltage law and PWM come from ``pipeline.control``
    (what the simulator and the virtual rig run); only the tolerance scales
    (sums of the magnitudes that float32 rounding acts on) are computed here.
    Returns u (N m), integ (rad s), thdd_hat (rad/s^2), add_d, bdd_d (rad/s^2),
    T1, T2 (N m), V1, V2 (V), pwm1, pwm2, and the scales.
    """
    from pipeline.control import allocation, laws, voltage

    theta = (inp["adc"] - inp["upright_counts"]) * inp["rad_per_count"]
    thd = inp["thd_hat"]
    e, ed = theta, thd
    fr = laws.friction_hat(thd, p["Cv"], p["Cc"])            # eq. 8
    gs = p["G"] * math.sin(theta)
    comp = gs - fr
    g0, g1, g2, g3 = inp["g0"], inp["g1"], inp["g2"], inp["g3"]
    integ = inp["integ"]
    law = inp["law"]
    if law == LAWS["PD"]:                                     # eq. 15
        terms = [gs, fr, g0 * e, g1 * ed]
        u = laws.pd_law(theta, thd, g0, g1, p["G"], p["Cv"], p["Cc"])
    elif law == LAWS["SMC"]:                                  # eqs. 21-35
        terms = [gs, fr, p["I_eq"] * g1 * ed, p["I_eq"] * g0]
        u = laws.smc_law(theta, thd, g0, g1, g2, p["G"], p["I_eq"], p["Cv"], p["Cc"])
    else:                                                     # PID
        integ = laws.pid_integrate(integ, theta, p["Ts"], p["integ_max"])
        terms = [g0 * e, g1 * integ, g2 * ed, g3 * gs, g3 * fr]
        u = laws.pid_law(theta, thd, integ, g0, g1, g2, g3, p["G"], p["Cv"], p["Cc"])
    thdd = (comp - u) / p["I_eq"]
    a = inp["alloc"]
    add, bdd, d1, d2 = allocation.allocate(u, p["J1"], p["J2"], a, inp["weight"])
    T1 = d1 * p["J1"] * (thdd + add)                          # eq. 2
    T2 = d2 * p["J2"] * (thdd + bdd)                          # eq. 3
    vl = p["v_limit"]

    def volts(T):                                             # eqs. 36-37, clamp
        v = voltage.torque_to_volts(T, p["Ra"] / p["Kt"], 0.0, 0.0, False)
        return max(-vl, min(vl, v))

    def pwm(V):
        return int(voltage.volts_to_pwm(V, p["v_full_scale"], 255, True)[0])

    V1, V2 = volts(T1), volts(T2)
    u_scale = max(abs(u), sum(abs(t) for t in terms))
    thdd_scale = (abs(gs) + abs(fr) + u_scale) / p["I_eq"]
    k = p["Ra"] / p["Kt"]
    return {
        "theta": theta, "u": u, "integ": integ, "thdd_hat": thdd, "add_d": add, "bdd_d": bdd,
        "T1": T1, "T2": T2, "V1": V1, "V2": V2, "pwm1": pwm(V1), "pwm2": pwm(V2),
        "u_scale": u_scale,
        "V1_scale": 0.0 if a == ALLOCS["wheel2"] else k * p["J1"] * (thdd_scale + abs(add)),
        "V2_scale": 0.0 if a == ALLOCS["wheel1"] else k * p["J2"] * (thdd_scale + abs(bdd)),
    }


def estimator_run(adcs, upright, rpc, p) -> list:
    """Fixed-gain CA estimator (estimator.h) over ADC samples; thd_hat list."""
    Ts, K = p["Ts"], (p["Kg0"], p["Kg1"], p["Kg2"])
    z0 = (adcs[0] - upright) * rpc
    x = [z0, 0.0, 0.0]
    out = []
    for adc in adcs:
        z = (adc - upright) * rpc
        th = x[0] + Ts * x[1] + 0.5 * Ts * Ts * x[2]
        thd = x[1] + Ts * x[2]
        thdd = x[2]
        r = z - th
        x = [th + K[0] * r, thd + K[1] * r, thdd + K[2] * r]
        out.append(x[1])
    return out


def make_inputs(rng: random.Random) -> list:
    rpc0 = f32(2 * math.pi * 3 / 1024)
    cases = []
    gains = {
        "PD": [(15.0, 15.0, 0.0, 0.0), (30.0, 2.0, 0.0, 0.0), (1.0, 0.1, 0.0, 0.0)],
        "SMC": [(10.0, 2.0, 0.05, 0.0), (10.0, 2.0, 1.0, 0.0), (3.0, 5.0, 0.01, 0.0)],
        "PID": [(30.0, 1.0, 2.0, 0.0), (30.0, 1.0, 2.0, 1.0), (15.0, 50.0, 15.0, 1.0)],
    }
    for law, gl in gains.items():
        for alloc in ALLOCS:
            for g in gl:
                for _ in range(12):
                    r = rng.random()  # mostly small states, so most outputs are unsaturated
                    thd = 0.0 if r < 0.15 else rng.uniform(-0.05, 0.05) if r < 0.75 else rng.uniform(-6, 6)
                    r = rng.random()
                    adc = (rng.randint(509, 515) if r < 0.6 else rng.randint(482, 542) if r < 0.85
                           else rng.randint(0, 1023))
                    cases.append({
                        "adc": adc,
                        "upright_counts": f32(rng.choice([512.0, 511.5, 498.25])),
                        "rad_per_count": f32(rng.choice([rpc0, 0.0061359]) ),
                        "thd_hat": f32(thd),
                        "integ": f32(rng.choice([0.0, rng.uniform(-1.0, 1.0), 0.99999])),
                        "law": LAWS[law], "alloc": ALLOCS[alloc],
                        "weight": f32(rng.choice([0.0, 0.3, 0.5, 1.0])),
                        "g0": f32(g[0]), "g1": f32(g[1]), "g2": f32(g[2]), "g3": f32(g[3]),
                    })
    return cases


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--header", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--seed", type=int, default=20240501)
    args = ap.parse_args(argv)
    p = load_params(args.header, args.config)
    rng = random.Random(args.seed)
    vectors = [{"in": i, "out": control_step(i, p)} for i in make_inputs(rng)]
    est = []
    for k in range(4):
        upright, rpc = 512.0, f32(2 * math.pi * 3 / 1024)
        n = 1500
        adcs = [int(round(512 + 20 * math.sin(2 * math.pi * (0.5 + k) * j * p["Ts"]) + rng.choice([-1, 0, 0, 1])))
                for j in range(n)]
        est.append({"adc": adcs, "upright_counts": upright, "rad_per_count": rpc,
                    "thd_hat": estimator_run(adcs, upright, rpc, p)})
    with open(args.output, "w") as fh:
        json.dump({"generator": "firmware/tests/gen_vectors.py", "seed": args.seed, "params": p,
                   "vectors": vectors, "estimator": est}, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main())
