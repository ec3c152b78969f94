"""Start-up of the command line: ``rwp --help`` and ``rwp --version``, median of 5 (wall time).

Run: ``python benchmarks/bench_startup.py`` (prints JSON with the figures and the target).
Target on a 2-core machine: each at most 0.3 s (a bare interpreter, ``python -c pass``,
is printed beside them for scale). Every pipeline stage is one ``rwp`` process and pays
this start-up before its own work.
"""

from __future__ import annotations

import json
import shutil
import statistics
import subprocess
import sys
import time

TARGET_S = 0.3
REPEATS = 5


def median_wall(cmd: list[str]) -> float:
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    rwp = shutil.which("rwp")
    base = [rwp] if rwp else [sys.executable, "-m", "pipeline"]
    out = {"command": " ".join(base), "repeats": REPEATS, "target_s": TARGET_S,
           "bare_interpreter_s": round(median_wall([sys.executable, "-c", "pass"]), 3)}
    for flag in ("--help", "--version"):
        out[f"rwp {flag} s"] = round(median_wall(base + [flag]), 3)
    out["meets_target"] = all(out[f"rwp {f} s"] <= TARGET_S for f in ("--help", "--version"))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
