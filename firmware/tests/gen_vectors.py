#!/usr/bin/env python3
"""Generate control-law parity vectors for the firmware test (test_vectors.cpp).

The reference is the pipeline's own control code (``pipeline.control``:
docs/model.md sections 5-6, paper eqs. 15, 21-35, 36-37) evaluated in float64 by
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
import dataclasses
import json
import math
import random
import re
import struct
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

LAWS = {"PD": 0, "SMC": 1, "PID": 2, "LQR": 3}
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
        "Cv": g["GEN_CV"], "Cc": g["GEN_CC"], "Cq": g["GEN_CQ"], "Ra": g["GEN_RA"], "Kt": g["GEN_KT"],
        "Ts": g["GEN_TS"], "v_limit": min(g["GEN_V_MAX"], v_max), "v_full_scale": v_max,
        "integ_max": c["RIG_INTEG_MAX"],
        **{f"F{i}": g[f"GEN_KF_F{i}"] for i in range(9)}, **{f"B{i}": g[f"GEN_KF_B{i}"] for i in range(3)},
        "cv_rod": g["GEN_KF_CV_ROD"], "cc_rod": g["GEN_KF_CC_ROD"], "cq_rod": g["GEN_KF_CQ_ROD"],
        **{f"K_kalman{i}": g[f"GEN_KF_K_KALMAN{i}"] for i in range(3)},
        **{f"K_model{i}": g[f"GEN_KF_K_MODEL{i}"] for i in range(3)},
        "lp_a": g["GEN_LP_A"], "est_kind": g["GEN_EST_KIND"], "est_flags": g["GEN_EST_FLAGS"],
        "rest_enter": g["GEN_REST_ENTER"], "rest_exit": g["GEN_REST_EXIT"], "rest_max_rate": g["GEN_REST_MAX_RATE"],
        "rest_offset_counts": g["GEN_REST_OFFSET_COUNTS"], "rest_block": g["GEN_REST_BLOCK"],
        "rest_flicker": g["GEN_REST_FLICKER"],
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
    T1, T2 (N m), V1, V2 (V), pwm1, pwm2, and the scales. An input's ``Cq`` (quadratic
    drag) replaces the firmware's compiled-in one.
    """
    from pipeline.control import allocation, laws, voltage

    theta = (inp["adc"] - inp["upright_counts"]) * inp["rad_per_count"]
    thd = inp["thd_hat"]
    e, ed = theta, thd
    cq = inp.get("Cq", p["Cq"])
    fr = laws.friction_hat(thd, p["Cv"], p["Cc"], cq)        # eq. 8 plus the drag Cq thd |thd|
    gs = p["G"] * math.sin(theta)
    comp = gs - fr
    g0, g1, g2, g3 = inp["g0"], inp["g1"], inp["g2"], inp["g3"]
    integ = inp["integ"]
    law = inp["law"]
    if law == LAWS["PD"]:                                     # eq. 15
        terms = [gs, fr, g0 * e, g1 * ed]
        u = laws.pd_law(theta, thd, g0, g1, p["G"], p["Cv"], p["Cc"], cq)
    elif law == LAWS["SMC"]:                                  # eqs. 21-35
        terms = [gs, fr, p["I_eq"] * g1 * ed, p["I_eq"] * g0]
        u = laws.smc_law(theta, thd, g0, g1, g2, p["G"], p["I_eq"], p["Cv"], p["Cc"], cq)
    elif law == LAWS["LQR"]:                                  # u = -K x (docs/model.md section 12)
        terms = [g0 * e, g1 * ed]
        u = laws.lqr_law(theta, thd, g0, g1)
    else:                                                     # PID
        integ = laws.pid_integrate(integ, theta, p["Ts"], p["integ_max"])
        terms = [g0 * e, g1 * integ, g2 * ed, g3 * gs, g3 * fr]
        u = laws.pid_law(theta, thd, integ, g0, g1, g2, g3, p["G"], p["Cv"], p["Cc"], cq)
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


KINDS = {"fd": 0, "kalman": 1, "kalman_model": 2}
THDD = {"model": 0, "estimate": 1, "zero": 2}


def period_vector(params, p: dict, case: dict, rpc: float):
    """The pipeline's controller vector for ``case`` with the firmware's float32 constants.

    The law, allocation, estimator and its flags come from ``case``; every constant
    the firmware has compiled in (generated_params.h, rig_config.h) overwrites the
    slot control_vector filled from params, so both sides compute with the same numbers;
    a case's ``Cq`` and ``cq_rod`` (quadratic drag) replace the compiled-in ones.
    """
    import dataclasses
    from types import SimpleNamespace

    import numpy as np

    from pipeline.control import controller as C

    co = dataclasses.replace(params.control, estimator=case["kind"], thdd=case["thdd"],
                             allocation=case["alloc"], weight=case["weight"])
    prm = params.replace(control=co, sim=dataclasses.replace(params.sim, sensing="adc", model="lagrange"))
    kalman = None
    flags = case["flags"]
    if case["kind"] != "fd":
        # placeholders in the shape of estimate.gains.EstimatorGains: every slot they fill
        # is overwritten below with the firmware's compiled-in constants
        kalman = SimpleNamespace(F=np.zeros((3, 3)), B=np.zeros(3), K=np.zeros(3),
                                 law_uses_estimate=False, deadzone_rad=0.0, friction=(0.0, 0.0, 0.0))
    c = C.control_vector(prm, case["law"], kalman=kalman)
    c[C.GAIN0:C.GAIN3 + 1] = case["gains"]
    c[C.G_HAT], c[C.IEQ_HAT], c[C.CV_HAT], c[C.CC_HAT] = p["G"], p["I_eq"], p["Cv"], p["Cc"]
    c[C.CQ_HAT] = case.get("Cq", p["Cq"])
    c[C.J1_HAT], c[C.J2_HAT], c[C.C1], c[C.C2] = p["J1"], p["J2"], p["J1"], p["J2"]
    c[C.RAKT1] = c[C.RAKT2] = f32(p["Ra"] / p["Kt"])
    c[C.VLAW], c[C.VMAX], c[C.PWM_MAX], c[C.PWM_Q] = 0.0, p["v_full_scale"], 255.0, 1.0
    c[C.INTEG_MAX], c[C.TS], c[C.LP_A] = p["integ_max"], p["Ts"], case["lp_a"]
    c[C.RATE_SRC] = KINDS[case["kind"]]
    c[C.THDD_SRC] = THDD[case["thdd"]]
    if case["kind"] != "fd":
        c[C.KF_F:C.KF_F + 9] = [p[f"F{i}"] for i in range(9)]
        c[C.KF_B:C.KF_B + 3] = [p[f"B{i}"] for i in range(3)] if case["kind"] == "kalman_model" else 0.0
        c[C.KF_K:C.KF_K + 3] = case["K"]
        c[C.KF_THETA] = float(bool(flags & 2))
        c[C.KF_DZ] = f32(0.5 * rpc) if flags & 1 else 0.0
        fric = case["kind"] == "kalman_model" and flags & 4
        c[C.KF_CV], c[C.KF_CC] = (p["cv_rod"], p["cc_rod"]) if fric else (0.0, 0.0)
        c[C.KF_CQ] = case.get("cq_rod", p["cq_rod"]) if fric else 0.0
    c[C.REST_ON] = 1.0 if flags & 0x20 else 0.0
    c[C.REST_HALF], c[C.REST_FAR] = f32(f32(0.5 + 1e-3) * rpc), f32(f32(1.5 + 1e-3) * rpc)
    c[C.REST_OFFSET] = f32(p["rest_offset_counts"] * rpc)
    c[C.REST_ENTER], c[C.REST_EXIT], c[C.REST_RATE] = p["rest_enter"], p["rest_exit"], p["rest_max_rate"]
    c[C.REST_BLOCK], c[C.REST_FLICKER] = p["rest_block"], p["rest_flicker"]
    return c


def period_run(params, p: dict, case: dict) -> dict:
    """``controller_reset`` / ``controller_update`` over the ADC sequence of ``case``."""
    import numpy as np

    from pipeline.control.controller import NCS, controller_reset, controller_update

    up, rpc = case["upright_counts"], case["rad_per_count"]
    c = period_vector(params, p, case, rpc)
    cs = np.zeros(NCS)
    theta = [f32((a - up) * rpc) for a in case["adc"]]
    controller_reset(cs, theta[0])
    out = {k: [] for k in ("thd_hat", "u", "V1", "V2", "pwm1", "pwm2")}
    out["state"] = []
    for th in theta:
        # (integ, thm_prev, thd_lp, thd_prev, x0, x1, x2, w, rest, rest_n, flick, block)
        out["state"].append([float(v) for v in cs])
        v1, v2, pwm1, pwm2, _, _, _, thd_hat, _, u = controller_update(cs, c, th, 0.0, 0.0, 0.0, 0.0)
        for k, v in zip(out, (thd_hat, u, v1, v2, int(pwm1), int(pwm2))):
            out[k].append(float(v) if k[:3] != "pwm" else v)
    return out


def adc_sequences(params, p: dict, rng: random.Random) -> dict:
    """Realistic ADC sequences: a simulated closed-loop trial, a drop, holds and steps."""
    import dataclasses

    from pipeline.sim.runner import drop, simulate

    up, rpc = 512.0, f32(params.sensor.rad_per_count)
    n_sub = max(1, round(p["Ts"] / params.sim.dt))

    def codes(theta):
        return [int(min(1023, max(0, round(float(t) / rpc + up)))) for t in theta[::n_sub]]

    prm = params.replace(sim=dataclasses.replace(params.sim, sensing="adc", duration=3.0))
    trial = codes(simulate(prm, "pd", theta0_deg=5.0).theta_meas)
    swing = codes(drop(prm, 30.0, duration=2.0).theta_meas)
    steps, a = [], 512
    for _ in range(30):  # holds of random length, then jumps of a few codes (one period)
        steps += [a] * rng.randint(5, 60)
        a = min(540, max(484, a + rng.choice([-3, -1, 1, 2, 5])))
    # at rest in the upright code: single-period flicker to a neighbour (not a move), a block with
    # more flicker than the rest allows, a move out by one code and by two
    rest = [512] * 80
    for i in range(300):
        rest.append(513 if i % 9 == 4 else (511 if i % 23 == 11 else 512))
    rest += [512] * 40 + [513] * 8 + [512] * 60 + [514] * 3 + [512] * 60
    for i in range(260):
        rest.append(513 if i % 12 == 0 else 512)
    return {"trial": trial[:1200], "drop": swing[:600], "steps": steps[:800], "rest": rest}, up, rpc


# Quadratic drag for the cases that exercise it [N m s^2/rad^2]: about Cc at 2 rad/s, so that in
# the drop and the trial the term is many float32 roundings of u (the firmware's build has Cq = 0)
DRAG_CQ = 0.003


def period_cases(params, p: dict, rng: random.Random) -> list:
    """Each estimator kind (and the fd low-pass, and thdd = estimate) x each law x each sequence.

    Then with quadratic drag (``DRAG_CQ``, in the laws and in the model-aided prediction):
    the swinging sequences with the model-aided filter and with raw differences, each law.
    """
    seqs, up, rpc = adc_sequences(params, p, rng)
    k_kal = [p[f"K_kalman{i}"] for i in range(3)]
    k_mod = [p[f"K_model{i}"] for i in range(3)]
    lp = f32(dataclasses.replace(params.control, fd_cutoff_hz=40.0).fd_lowpass_a)  # a 40 Hz low-pass
    estimators = [("fd", 0, [0.0] * 3, 1.0, "model"), ("fd", 0, [0.0] * 3, lp, "estimate"),
                  ("kalman", 0, k_kal, 1.0, "model"), ("kalman", 3, k_kal, 1.0, "estimate"),
                  ("kalman_model", 7, k_mod, 1.0, "model"), ("kalman_model", 7, k_mod, 1.0, "estimate"),
                  ("kalman_model", 0, k_mod, 1.0, "estimate"),
                  ("kalman_model", 7 | 0x20, k_mod, 1.0, "model"), ("fd", 0x20, [0.0] * 3, 1.0, "model")]
    laws = {"pd": (15.0, 15.0, 0.0, 0.0), "smc": (10.0, 2.0, 0.1, 0.0), "pid": (30.0, 1.0, 2.0, 1.0),
            "lqr": (LQR_GAINS[0][0], LQR_GAINS[0][1], 0.0, 0.0)}
    cases = []
    for name, adc in seqs.items():
        for kind, flags, K, lp_a, thdd in estimators:
            for law, g in laws.items():
                case = {"seq": name, "law": law, "law_code": LAWS[law.upper()], "gains": [f32(x) for x in g],
                        "alloc": "equal_torque", "alloc_code": 0, "weight": 0.5, "kind": kind,
                        "kind_code": KINDS[kind], "flags": flags | (THDD[thdd] << 3), "thdd": thdd,
                        "K": [f32(k) for k in K], "lp_a": f32(lp_a), "upright_counts": up,
                        "rad_per_count": rpc, "adc": adc}
                case["out"] = period_run(params, p, case)
                cases.append(case)
    cq = f32(DRAG_CQ)
    cq_rod = f32(cq / (p["I_eq"] - p["J1"] - p["J2"]))
    drag_estimators = [e for e in estimators if e[0] == "kalman_model" and e[1] & 4] + [estimators[0]]
    for name in ("drop", "trial"):
        for kind, flags, K, lp_a, thdd in drag_estimators:
            for law, g in laws.items():
                case = {"seq": name, "law": law, "law_code": LAWS[law.upper()], "gains": [f32(x) for x in g],
                        "alloc": "equal_torque", "alloc_code": 0, "weight": 0.5, "kind": kind,
                        "kind_code": KINDS[kind], "flags": flags | (THDD[thdd] << 3), "thdd": thdd,
                        "K": [f32(k) for k in K], "lp_a": f32(lp_a), "upright_counts": up,
                        "rad_per_count": rpc, "adc": seqs[name], "Cq": cq, "cq_rod": cq_rod}
                case["out"] = period_run(params, p, case)
                cases.append(case)
    return cases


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


# LQR gains (k_theta, k_theta_dot): about params.yaml's design (docs/model.md section 12), a stiff and a soft one
LQR_GAINS = [(1.84, 0.31, 0.0, 0.0), (8.4, 0.66, 0.0, 0.0), (0.25, 0.05, 0.0, 0.0)]


def make_lqr_inputs(rng: random.Random) -> list:
    """Law inputs of the LQR state feedback: each allocation, its gains, small and large states."""
    cases = []
    rpc0 = f32(2 * math.pi * 3 / 1024)
    for alloc in ALLOCS:
        for g in LQR_GAINS:
            for _ in range(12):
                thd = rng.choice([0.0, rng.uniform(-0.05, 0.05), rng.uniform(-6, 6)])
                cases.append({
                    "adc": rng.choice([rng.randint(509, 515), rng.randint(482, 542)]),
                    "upright_counts": f32(rng.choice([512.0, 511.5])), "rad_per_count": rpc0,
                    "thd_hat": f32(thd), "integ": 0.0, "law": LAWS["LQR"], "alloc": ALLOCS[alloc],
                    "weight": f32(rng.choice([0.0, 0.3, 1.0])),
                    "g0": f32(g[0]), "g1": f32(g[1]), "g2": 0.0, "g3": 0.0,
                })
    return cases


def make_drag_inputs(rng: random.Random) -> list:
    """Law inputs with quadratic drag ``DRAG_CQ``: each law and allocation, rates up to 6 rad/s."""
    cases = []
    gains = {"PD": (15.0, 15.0, 0.0, 0.0), "SMC": (10.0, 2.0, 0.1, 0.0), "PID": (30.0, 1.0, 2.0, 1.0)}
    for law, g in gains.items():
        for alloc in ALLOCS:
            for _ in range(12):
                thd = rng.choice([0.0, rng.uniform(-0.05, 0.05), rng.uniform(-6, 6), rng.uniform(-6, 6)])
                cases.append({
                    "adc": rng.randint(482, 542), "upright_counts": f32(512.0),
                    "rad_per_count": f32(2 * math.pi * 3 / 1024), "thd_hat": f32(thd), "integ": 0.0,
                    "law": LAWS[law], "alloc": ALLOCS[alloc], "weight": f32(0.5),
                    "g0": f32(g[0]), "g1": f32(g[1]), "g2": f32(g[2]), "g3": f32(g[3]), "Cq": f32(DRAG_CQ),
                })
    return cases


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--header", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--params", default=str(Path(__file__).resolve().parents[2] / "params.yaml"),
                    help="params.yaml for the simulated sequences and the controller layout")
    ap.add_argument("--seed", type=int, default=20240501)
    args = ap.parse_args(argv)
    p = load_params(args.header, args.config)
    rng = random.Random(args.seed)
    vectors = [{"in": i, "out": control_step(i, p)} for i in make_inputs(rng)]
    # a generator of their own, so that the drag cases leave every other vector as it was
    vectors += [{"in": i, "out": control_step(i, p)} for i in make_drag_inputs(random.Random(args.seed + 1))]
    vectors += [{"in": i, "out": control_step(i, p)} for i in make_lqr_inputs(random.Random(args.seed + 2))]
    from pipeline.model.params import load_params as load_yaml_params

    est = period_cases(load_yaml_params(args.params), p, rng)
    with open(args.output, "w") as fh:
        json.dump({"generator": "firmware/tests/gen_vectors.py", "seed": args.seed, "params": p,
                   "vectors": vectors, "periods": est}, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main())
