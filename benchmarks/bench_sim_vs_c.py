"""The compiled simulator against a plain C version of the same loop, timed in the same run.

Run: ``python benchmarks/bench_sim_vs_c.py [--repeats 7] [--batch 256] [--no-load] [--instructions]``
(``--smoke``: 0.2-s runs, a few rows, one repeat, no load phase; what the test tier runs).
Prints JSON. Needs a C compiler (``gcc`` or ``cc``); without one it says so on stderr and exits 0.

``benchmarks/sim_loop.c`` is the loop of :func:`pipeline.sim.core.run` written out in C
operation for operation (RK4 plant with Karnopp friction, the ADC and its seeded noise, the
controller every ``N_SUB`` steps: rate estimate or fixed-gain estimator, rest in the upright
code, PD/SMC/PID, allocation, volts and PWM, the metrics accumulated as it runs). It is
compiled here with ``-O2`` into a temporary folder, against a ``layout.h`` written from the
Python modules' index constants, and called through ``ctypes`` on the same plant, controller
and run-settings rows the batch gets.

Scenarios (10 s, dt 1 ms, the controller at 500 Hz, ``params.yaml``'s SMC gains):

- ``smc_ideal``: ideal sensing (``benchmarks/bench_sim.py``'s trajectory);
- ``smc_rig``: the tuner's setting: the 3-turn pot on the 10-bit ADC with 0-0.3 counts of noise,
  upright anywhere on a code, the model-aided estimator with its dead zone and friction, rest
  in the upright code.

Agreement: every law (PD, SMC, PID) on the same rows through both loops; the figure is the
largest relative difference of any finite metric, and the NaN metrics (never settled, rod
up: none after recovery) must match. Tolerance ``AGREE_REL``: both loops perform the same
IEEE operations in the same order with the same libm, so they should agree to the last bit;
1e-9 leaves room for a libm or compiler that rounds one operation differently, far below
what a changed law, plant or metric gives (a PWM count is 12/255 V, 4 % of a typical RMS).

Timing (medians over ``--repeats``, C and numba interleaved in every repeat):

- single trajectory: ``sim_loop.c`` on one row (timed in C) against
  :func:`pipeline.sim.core.run` recording every step (what :func:`~pipeline.sim.runner.simulate`
  calls) and the whole :func:`~pipeline.sim.runner.simulate` (vectors, record, provenance);
- batch: :func:`~pipeline.sim.runner.simulate_batch`'s wall time per trajectory (its
  threads, one per core) against ``sim_loop.c``'s time per trajectory over the same rows one
  after another on one core; with the CPU time (user + sys) of the batch beside it.

Beside each wall time, its CPU time (user + sys; a batch's summed over its threads) and the
CPU ratios, which other jobs on a shared machine move least (with Linux's autogroup scheduling
a busy session elsewhere holds a core whatever this process's thread count: the batch's two
threads then share one, and only the CPU figures still describe the code). Each timing runs quiet and again
under load (a second process burning a core). Target: the batch's wall time per trajectory at
or below one C trajectory's, quiet and under load.
``--instructions`` also counts the single trajectory's instructions of both loops under
``valgrind --tool=callgrind`` (a figure other jobs on the machine cannot change; about 5 min of
CPU, most of it Python's start-up under valgrind). ``--compile`` also times what a new process
pays before its first trajectory and its first batch: from an empty numba cache (compiling) and
again from the cache it left (loading), wall and CPU, each in a fresh interpreter.
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import json
import math
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeline.control import allocation, controller  # noqa: E402
from pipeline.estimate.loop import fixed_gains  # noqa: E402
from pipeline.model import plant  # noqa: E402
from pipeline.model.params import load_params  # noqa: E402
from pipeline.sim import core  # noqa: E402
from pipeline.sim.metrics import RECOVERY_IAE_S  # noqa: E402
from pipeline.sim.runner import run_vector, simulate, simulate_batch  # noqa: E402

SOURCE = Path(__file__).resolve().parent / "sim_loop.c"
AGREE_REL = 1e-9
LAWS = ("pd", "smc", "pid")
RIG_SETTINGS = ("sim.sensing=adc", "control.estimator=kalman_model", "control.rest.enabled=true")

# layout.h: C macro prefix -> (module, the index constants sim_loop.c reads)
LAYOUT = {
    "P_": (plant, ("I_ROD", "K1", "K2", "G", "CV", "CC", "CQ", "J1", "J2", "KT1", "KV1", "RA1", "B1",
                   "KT2", "KV2", "RA2", "B2", "ADC_Q", "ADC_C0", "ADC_NCODES", "ADC_NOISE")),
    "C_": (controller, ("LAW", "GAIN0", "GAIN1", "GAIN2", "GAIN3", "INTEG_MAX", "G_HAT", "IEQ_HAT",
                        "CV_HAT", "CC_HAT", "CQ_HAT", "J1_HAT", "J2_HAT", "C1", "C2", "RAKT1", "RAKT2",
                        "KV1_HAT", "KV2_HAT", "VLAW", "VMAX", "PWM_MAX", "PWM_Q", "ALLOC", "WEIGHT",
                        "THDD_SRC", "SENSING", "RATE_SRC", "LP_A", "N_SUB", "TS", "Q_CAL", "C0_CAL",
                        "KF_F", "KF_B", "KF_K", "KF_THETA", "KF_DZ", "KF_CV", "KF_CC", "KF_CQ",
                        "REST_ON", "REST_HALF", "REST_FAR", "REST_ENTER", "REST_EXIT", "REST_RATE",
                        "REST_OFFSET", "REST_BLOCK", "REST_FLICKER")),
    "S_": (core, ("DT", "N_STEPS", "THETA0", "THD0", "BAND", "FALL", "SEED", "T_REC")),
    "M_": (core, ("IAE", "ITAE", "RMS_V1", "RMS_V2", "SETTLE", "OVERSHOOT", "FINAL_ERR", "PEAK_WHEEL",
                  "FELL", "T_FALL", "SAT_FRAC", "MAX_ABS", "RELAY_SW", "RMS_V_REC", "UPRIGHT_FRAC",
                  "IAE_2S")),
    "ALLOC_": (allocation, ("EQUAL_TORQUE", "EQUAL_ACCEL", "WEIGHTED", "WHEEL1", "WHEEL2")),
}
CS_NAMES = ("INTEG", "THM_PREV", "THD_LP", "THD_PREV", "X0", "X1", "X2", "W", "REST", "REST_N", "FLICK",
            "BLOCK")  # controller state: controller.S_<name>


def layout_header() -> str:
    """``#define`` lines for every slot ``sim_loop.c`` reads, from the Python layout constants."""
    lines = ["/* written by benchmarks/bench_sim_vs_c.py from the pipeline's index constants */"]
    for prefix, (module, names) in LAYOUT.items():
        lines += [f"#define {prefix}{name} {int(getattr(module, name))}" for name in names]
    lines += [f"#define CS_{name} {int(getattr(controller, 'S_' + name))}" for name in CS_NAMES]
    lines += [f"#define {name} {int(value)}" for name, value in (
        ("NP", plant.NP), ("NC", controller.NC), ("NS", core.NS), ("NM", core.NM), ("NCS", controller.NCS),
        ("RATE_FD", controller.RATE_FD), ("RATE_KALMAN_MODEL", controller.RATE_KALMAN_MODEL))]
    lines += [f"#define LAW_{law.upper()} {controller.LAW_CODES[law]}" for law in LAWS]
    lines.append(f"#define RECOVERY_IAE_S {RECOVERY_IAE_S!r}")
    return "\n".join(lines) + "\n"


def compiler() -> str | None:
    return next((c for c in (os.environ.get("CC"), "gcc", "cc") if c and shutil.which(c)), None)


def build(folder: Path, cc: str) -> ctypes.CDLL:
    """Compile ``sim_loop.c`` with ``-O2`` into ``folder`` and load it."""
    (folder / "layout.h").write_text(layout_header())
    lib = folder / "libsimloop.so"
    cmd = [cc, "-O2", "-shared", "-fPIC", f"-I{folder}", "-o", str(lib), str(SOURCE), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"bench_sim_vs_c: {' '.join(cmd)} failed:\n{done.stderr}")
    dll = ctypes.CDLL(str(lib))
    arr = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    dll.sim_batch.argtypes = [arr, arr, arr, ctypes.c_long, arr]
    dll.sim_batch.restype = ctypes.c_int
    dll.sim_time.argtypes = [arr, arr, arr, ctypes.c_long, arr]
    dll.sim_time.restype = ctypes.c_double
    dll.count_toggle.argtypes, dll.count_toggle.restype = [], None
    return dll


def c_batch(dll: ctypes.CDLL, P: np.ndarray, C: np.ndarray, S: np.ndarray) -> np.ndarray:
    M = np.empty((P.shape[0], core.NM))
    if dll.sim_batch(P, C, S, P.shape[0], M) != 0:
        raise SystemExit("bench_sim_vs_c: a law id sim_loop.c does not implement (it has PD, SMC, PID)")
    return M


def c_time(dll: ctypes.CDLL, P: np.ndarray, C: np.ndarray, S: np.ndarray) -> float:
    M = np.empty((P.shape[0], core.NM))
    return dll.sim_time(P, C, S, P.shape[0], M)


def rows(params, law: str, n: int, seed: int, *, rig: bool, duration: float) -> tuple:
    """``n`` runs of ``law``: initial angles 2-10 deg of either sign, seeds; on the rig setting also
    upright anywhere on its ADC code and 0-0.3 counts of noise (as the tuner draws them)."""
    rng = np.random.default_rng(seed)
    kalman = fixed_gains(params) if rig else None
    p = plant.plant_vector(params)
    P = np.repeat(p[None, :], n, axis=0)
    if rig:
        P[:, plant.ADC_C0] += rng.uniform(-0.5, 0.5, n)
        P[:, plant.ADC_NOISE] = rng.uniform(0.0, 0.3, n)
    C = np.repeat(controller.control_vector(params, law, kalman=kalman)[None, :], n, axis=0)
    theta0 = rng.uniform(2.0, 10.0, n) * rng.choice([-1.0, 1.0], n)
    seeds = rng.integers(1, 2**31, n)
    S = np.stack([run_vector(params, math.radians(t), seed=int(s), duration=duration)
                  for t, s in zip(theta0, seeds)])
    return P, C, S


def agreement(dll: ctypes.CDLL, params_of: dict, n: int, duration: float) -> dict:
    """Largest relative difference between the C and numba metrics, every law and scenario."""
    worst, nan_mismatch, runs, fell = 0.0, 0, 0, 0
    for name, params in params_of.items():
        for law in LAWS:
            P, C, S = rows(params, law, n, 11, rig=name == "smc_rig", duration=duration)
            mc, mn = c_batch(dll, P, C, S), simulate_batch(P, C, S)
            nan_c, nan_n = np.isnan(mc), np.isnan(mn)
            nan_mismatch += int((nan_c != nan_n).sum())
            both = ~(nan_c | nan_n)
            rel = np.abs(mc - mn)[both] / np.maximum(np.abs(mn[both]), 1e-300)
            rel[mc[both] == mn[both]] = 0.0
            worst = max(worst, float(rel.max(initial=0.0)))
            runs += n
            fell += int((mn[:, core.FELL] > 0).sum())
    return {"runs": runs, "laws": list(LAWS), "fell": fell, "max_rel_diff": worst,
            "nan_mismatches": nan_mismatch, "tolerance_rel": AGREE_REL,
            "agree": worst <= AGREE_REL and nan_mismatch == 0}


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def timing(dll: ctypes.CDLL, params, name: str, n_batch: int, repeats: int, duration: float) -> dict:
    """Medians over ``repeats`` of C and numba, interleaved, for one scenario."""
    rig = name == "smc_rig"
    P, C, S = rows(params, "smc", n_batch, 3, rig=rig, duration=duration)
    p1, c1, s1 = P[:1].copy(), C[:1].copy(), S[:1].copy()
    rec = np.empty((core.NR, int(s1[0, core.N_STEPS]) + 1))
    simulate_batch(P[:2], C[:2], S[:2])          # warm-up: compile or load numba's cache
    core.run(p1[0], c1[0], s1[0], rec, True)
    sim_params = params.replace(sim=dataclasses.replace(params.sim, duration=duration))
    kalman = fixed_gains(params) if rig else None
    simulate(sim_params, "smc", kalman=kalman)
    keys = ("c_single", "numba_single", "simulate", "c_batch", "numba_batch",
            "c_single_cpu", "numba_single_cpu", "c_batch_cpu", "numba_batch_cpu")
    t = {k: [] for k in keys}
    n_single = 9
    for _ in range(repeats):
        for _ in range(n_single):
            c0 = time.thread_time()
            t["c_single"].append(c_time(dll, p1, c1, s1))
            t["c_single_cpu"].append(time.thread_time() - c0)
            c0, t0 = time.thread_time(), time.perf_counter()
            core.run(p1[0], c1[0], s1[0], rec, True)
            t["numba_single"].append(time.perf_counter() - t0)
            t["numba_single_cpu"].append(time.thread_time() - c0)
        t0 = time.perf_counter()
        simulate(sim_params, "smc", kalman=kalman)
        t["simulate"].append(time.perf_counter() - t0)
        c0 = time.thread_time()
        t["c_batch"].append(c_time(dll, P, C, S) / n_batch)
        t["c_batch_cpu"].append((time.thread_time() - c0) / n_batch)
        cpu0, t0 = _cpu(), time.perf_counter()
        simulate_batch(P, C, S)
        wall = time.perf_counter() - t0
        t["numba_batch"].append(wall / n_batch)
        t["numba_batch_cpu"].append((_cpu() - cpu0) / n_batch)   # every thread's
    med = {k: statistics.median(v) for k, v in t.items()}
    ms = lambda v: round(1e3 * v, 4)  # noqa: E731
    ratio = lambda a, b: round(med[a] / med[b], 3)  # noqa: E731
    return {
        "c_single_ms": ms(med["c_single"]),
        "numba_single_ms": ms(med["numba_single"]),
        "simulate_ms": ms(med["simulate"]),
        "c_per_trajectory_ms": ms(med["c_batch"]),
        "batch_per_trajectory_ms": ms(med["numba_batch"]),
        "single_over_c": ratio("numba_single", "c_single"),
        "batch_over_c": ratio("numba_batch", "c_batch"),
        "batch_over_c_single": ratio("numba_batch", "c_single"),
        # CPU time (user + sys): what other jobs on the machine inflate least
        "cpu_ms": {k[:-4]: ms(med[k]) for k in keys if k.endswith("_cpu")},
        "cpu_single_over_c": ratio("numba_single_cpu", "c_single_cpu"),
        "cpu_batch_over_c": ratio("numba_batch_cpu", "c_batch_cpu"),
    }


def burner() -> subprocess.Popen:
    """A second process burning one core (the load)."""
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    time.sleep(0.3)
    return proc


def count_instructions(args: argparse.Namespace) -> dict | None:
    """Instructions of one single trajectory in C and in numba (callgrind, in a child process)."""
    if not shutil.which("valgrind"):
        return {"skipped": "valgrind not on PATH"}
    with tempfile.TemporaryDirectory() as tmp:
        cmd = ["valgrind", "--tool=callgrind", "--collect-atstart=no", f"--callgrind-out-file={tmp}/cg.%p",
               sys.executable, __file__, "--count-child", "--duration", str(args.duration)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            return {"skipped": f"valgrind failed: {done.stderr.strip().splitlines()[-1:]}"}
        totals = {}
        for f in Path(tmp).glob("cg.*"):
            text = f.read_text(errors="replace")
            label = re.search(r"^desc: Trigger: Client Request: (\S+)", text, re.M)
            total = re.search(r"^(?:summary|totals): (\d+)", text, re.M)
            if label and total:
                totals[label.group(1)] = int(total.group(1))
    reps = COUNT_REPEATS
    out = {k: totals[k] // reps for k in ("c_single", "numba_single") if k in totals}
    if len(out) == 2:
        out["numba_over_c"] = round(out["numba_single"] / out["c_single"], 3)
    return {"per_trajectory_instructions": out, "repeats": reps,
            "note": "smc_ideal, one core; callgrind counts instructions, not time"}


COUNT_REPEATS = 5

FIRST_CALLS = """
import math, resource, time
t0 = time.perf_counter()
import numpy as np
from pipeline.model.params import load_params
from pipeline.model.plant import plant_vector
from pipeline.control.controller import control_vector
from pipeline.sim.runner import run_vector, simulate, simulate_batch
prm = load_params({params!r})
t1 = time.perf_counter()
simulate(prm, "smc")
t2 = time.perf_counter()
rows = [np.stack([f] * 2) for f in (plant_vector(prm), control_vector(prm, "smc"), run_vector(prm, 0.1))]
simulate_batch(*rows)
t3 = time.perf_counter()
r = resource.getrusage(resource.RUSAGE_SELF)
print(t1 - t0, t2 - t1, t3 - t2, r.ru_utime + r.ru_stime)
"""


def first_calls() -> dict:
    """Import, first ``simulate`` and first ``simulate_batch`` of a fresh process: cold, then warm."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "RWP_CACHE_DIR": cache}
        for phase in ("cold", "warm"):
            done = subprocess.run([sys.executable, "-c", FIRST_CALLS.format(params=str(ROOT / "params.yaml"))],
                                  env=env, capture_output=True, text=True, check=True)
            imp, single, batch, cpu = (float(v) for v in done.stdout.split())
            out[phase] = {"import_s": round(imp, 2), "first_simulate_s": round(single, 2),
                          "first_batch_s": round(batch, 2), "process_cpu_s": round(cpu, 2)}
    out["note"] = "cold: an empty numba cache (compiles); warm: the cache the cold run left (loads)"
    return out


def count_child(args: argparse.Namespace) -> None:
    """Under callgrind: toggle collection around the C and the numba single trajectories."""
    params = load_params(ROOT / "params.yaml")
    cc = compiler()
    with tempfile.TemporaryDirectory() as tmp:
        dll = build(Path(tmp), cc)
        dll.count_dump.argtypes, dll.count_dump.restype = [ctypes.c_char_p], None
        P, C, S = rows(params, "smc", 1, 3, rig=False, duration=args.duration)
        rec = np.empty((core.NR, int(S[0, core.N_STEPS]) + 1))
        core.run(P[0], C[0], S[0], rec, True)
        c_batch(dll, P, C, S)
        M = np.empty((1, core.NM))
        dll.count_toggle()
        for _ in range(COUNT_REPEATS):
            dll.sim_batch(P, C, S, 1, M)
        dll.count_toggle()
        dll.count_dump(b"c_single")
        dll.count_toggle()
        for _ in range(COUNT_REPEATS):
            core.run(P[0], C[0], S[0], rec, True)
        dll.count_toggle()
        dll.count_dump(b"numba_single")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--batch", type=int, default=256, help="trajectories in the timed batch")
    ap.add_argument("--duration", type=float, default=10.0, help="[s] of each trajectory")
    ap.add_argument("--no-load", action="store_true", help="skip the run under load")
    ap.add_argument("--instructions", action="store_true", help="count instructions with callgrind")
    ap.add_argument("--compile", action="store_true", help="first-call cost of a fresh process, cold and warm")
    ap.add_argument("--smoke", action="store_true", help="0.2-s runs, 8 rows, one repeat, no load")
    ap.add_argument("--count-child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.smoke:
        args.repeats, args.batch, args.duration, args.no_load = 1, 8, 0.2, True
    cc = compiler()
    if cc is None:
        print("bench_sim_vs_c: skipped: no C compiler (gcc or cc) on PATH to build the C reference",
              file=sys.stderr)
        return 0
    if args.count_child:
        count_child(args)
        return 0
    base = load_params(ROOT / "params.yaml")
    params_of = {"smc_ideal": base,
                 "smc_rig": load_params(ROOT / "params.yaml", list(RIG_SETTINGS))}
    with tempfile.TemporaryDirectory() as tmp:
        dll = build(Path(tmp), cc)
        out: dict = {"compiler": f"{cc} -O2", "duration_s": args.duration, "batch": args.batch,
                     "repeats": args.repeats, "batch_threads": core.batch_threads()}
        out["agreement"] = agreement(dll, params_of, 8 if args.smoke else 32, args.duration)
        phases = [("quiet", None)] + ([] if args.no_load else [("loaded", burner)])
        for phase, start in phases:
            proc = start() if start else None
            try:
                out[phase] = {name: timing(dll, prm, name, args.batch, args.repeats, args.duration)
                              for name, prm in params_of.items()}
            finally:
                if proc is not None:
                    proc.kill()
                    proc.wait()
    if args.instructions:
        out["instructions"] = count_instructions(args)
    if args.compile:
        out["first_calls"] = first_calls()
    out["target"] = "batch_per_trajectory_ms <= c_per_trajectory_ms in every scenario, quiet and loaded"
    out["smoke"] = args.smoke
    out["pass"] = None if args.smoke else out["agreement"]["agree"] and all(
        r["batch_per_trajectory_ms"] <= r["c_per_trajectory_ms"]
        for phase, _ in phases for r in out[phase].values())
    print(json.dumps(out, indent=2))
    return 0 if out["agreement"]["agree"] else 1   # the two loops disagree: one of them is wrong


if __name__ == "__main__":
    raise SystemExit(main())
