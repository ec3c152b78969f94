"""Start-up of the command line: ``rwp --help`` and ``rwp --version``, median of 5 (wall time).

Run: ``python benchmarks/bench_startup.py`` (prints JSON with the figures and the target).
Target on a 2-core machine: each at most 0.3 s wall (a bare interpreter, ``python -c pass``,
is printed beside them for scale, and the CPU time, which other jobs on the machine do not inflate). Every pipeline stage is one ``rwp`` process and pays
this start-up before its own work. ``--repeats N`` (``--smoke``: 1, no target judged: what the test
tier runs).
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import statistics
import subprocess
import sys
import time

TARGET_S = 0.3
REPEATS = 5


def median_wall(cmd: list[str], repeats: int = REPEATS) -> float:
    return median_wall_and_cpu(cmd, repeats)[0]


def median_wall_and_cpu(cmd: list[str], repeats: int = REPEATS) -> tuple[float, float]:
    """Median wall time and median CPU time (user + sys of the child) of ``cmd`` over the repeats."""
    walls, cpus = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=REPEATS)
    ap.add_argument("--smoke", action="store_true", help="one repeat, no target judged")
    args = ap.parse_args(argv)
    repeats = 1 if args.smoke else args.repeats
    rwp = shutil.which("rwp")
    base = [rwp] if rwp else [sys.executable, "-m", "pipeline"]
    out = {"command": " ".join(base), "repeats": repeats, "target_s": TARGET_S,
           "bare_interpreter_s": round(median_wall([sys.executable, "-c", "pass"], repeats), 3)}
    for flag in ("--help", "--version"):
        wall, cpu = median_wall_and_cpu(base + [flag], repeats)
        out[f"rwp {flag} s"] = round(wall, 3)
        out[f"rwp {flag} cpu_s"] = round(cpu, 3)   # what a shared machine's load does not inflate
    out["smoke"] = args.smoke
    out["meets_target"] = None if args.smoke else all(out[f"rwp {f} s"] <= TARGET_S for f in ("--help", "--version"))
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
