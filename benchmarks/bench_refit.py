"""The re-fit path: a rebuilt rig's new drop and step captures through ``dvc repro`` to the report,
the tuned gains reused (target 60 s of wall on a 2-core machine).

The README's story "After rebuilding a rig", with the gains kept: the current fits saved as the
previous fit and named in ``report.previous_fit``; the virtual rig's hidden friction changed to a
rebuilt bearing's (Cv 0.0042 -> 0.0060 N m s/rad, Cc 0.0085 -> 0.0120 N m); the six tune stages
frozen (``frozen: true`` in ``dvc.yaml``'s ``tune`` and ``retune``: the gains are reused,
whatever the new fits) and ``firmware_timing`` too (no friction reaches the firmware's cycle counts). Then ``dvc repro``
runs every other stage that the new captures reach: the captures, the fits, the estimator, every
simulation and trial set, the report. Each stage's wall time is read from DVC's own
``Running stage`` lines as they arrive, and its CPU time (user + sys of DVC and the stage's
processes, which DVC has waited for by then: ``/proc/PID/stat``, where there is one) at the same
moments, so a stage's figures include DVC's own step after it (hashing its outputs, rewriting
``dvc.lock``); CPU is the figure to compare on a loaded machine, where wall time follows the load.
The total CPU time is that of all the child processes. numba's
cache is keyed by the source files' paths, so the copy's first re-fit compiles every kernel; the
figure is a second re-fit (another rebuild) on the warm cache, the first reported beside it.

It runs in a copy of this checkout (every file but ``.git``, ``.venv`` and DVC's temporary
folders; DVC's cache copied with it) that must be up to date (``dvc status`` clean: run ``dvc repro`` first), with
its own DVC cache, so this checkout and its cache are left alone.

Run: ``python benchmarks/bench_refit.py [--keep DIR]``. Prints JSON: each stage's wall time
(slowest first) and CPU time, the total wall and CPU, DVC's own CPU (its process alone: reading
the pipeline, hashing, rewriting ``dvc.lock`` after each stage), the target, pass.
``--smoke``: the copy (up to date or not, DVC's cache left behind), the edits and the freeze, then
the stages the new captures reach in ``dvc dag`` without passing a frozen one (the tune stages
must be frozen and not among them), no timing judged (what the test tier runs).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeline.yamlio import set_values  # noqa: E402

TARGET_S = 60.0
LAWS = ("pd", "smc", "pid")
# frozen: the tune stages (DVC freezes a matrix stage only through dvc.yaml's `frozen: true`, so the
# copy's dvc.yaml gets it, as the README says to do) and firmware_timing (`dvc freeze`)
FROZEN_GROUPS = ("tune", "retune")
FROZEN = (*(f"tune@{law}-paper" for law in LAWS), *(f"retune@{law}-tuned" for law in LAWS), "firmware_timing")
# a rebuilt bearing's friction [N m s/rad], [N m] (tests/system/test_rebuilt_rig.py's)
REBUILT = {"virtual_rig.truth.friction.Cv": 0.0060, "virtual_rig.truth.friction.Cc": 0.0120}
AGAIN = {"virtual_rig.truth.friction.Cv": 0.0052, "virtual_rig.truth.friction.Cc": 0.0100}   # a second rebuild
PREVIOUS = {"report.previous_fit.friction": "data/previous_fit/friction.json",
            "report.previous_fit.motor": "data/previous_fit/motor.json"}
NOT_COPIED = {".git", ".venv", "__pycache__", ".pytest_cache", ".ipynb_checkpoints"}
NOT_COPIED_IN_DVC = {"tmp", "site"}     # .dvc's state and locks (its cache is copied: DVC checks outputs against it)
STAGE = re.compile(r"^Running stage '([^']+)'")


def _dvc(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dvc", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, check=False)


def _checked(res: subprocess.CompletedProcess, what: str) -> str:
    if res.returncode != 0:
        sys.exit(f"bench_refit: {what} failed (exit {res.returncode}): {(res.stderr or res.stdout).strip()[-400:]}")
    return res.stdout


def prepare(work: Path, env: dict[str, str], *, up_to_date: bool = True) -> None:
    """``work``: a copy of this checkout, the rig rebuilt, the gains frozen; with ``up_to_date``
    it must be up to date (the copy takes DVC's cache along, which DVC checks outputs against)."""
    def skip(folder: str, names: list[str]) -> set[str]:
        own = (NOT_COPIED_IN_DVC | ({"cache"} if not up_to_date else set())) if Path(folder) == ROOT / ".dvc" else set()
        return {n for n in names if n in NOT_COPIED or n in own}

    shutil.copytree(ROOT, work, ignore=skip, symlinks=True)
    subprocess.run(["git", "init", "-q"], cwd=work, check=True)
    for args in (["config", "--local", "cache.dir", str(work / ".dvc" / "cache")],
                 ["config", "--local", "core.site_cache_dir", str(work / ".dvc" / "site")]) if up_to_date else ():
        _checked(_dvc(args, work, env), "dvc config")
    if up_to_date and "up to date" not in _checked(_dvc(["status"], work, env), "dvc status"):
        sys.exit(f"bench_refit: {ROOT} is not up to date (dvc status lists changes): run `dvc repro` first")
    prev = work / "data" / "previous_fit"
    prev.mkdir(parents=True, exist_ok=True)
    for name in ("friction.json", "motor.json"):
        shutil.copy2(work / "data" / "processed" / name, prev / name)
    params = work / "params.yaml"
    params.write_text(set_values(params.read_text(), {**PREVIOUS, **REBUILT}))
    stages = work / "dvc.yaml"
    text = stages.read_text()
    for group in FROZEN_GROUPS:
        text, n = re.subn(rf"^(  {group}:\n)", r"\1    frozen: true\n", text, count=1, flags=re.M)
        if n != 1:
            sys.exit(f"bench_refit: dvc.yaml has no stage group {group!r}")
    stages.write_text(text)
    _checked(_dvc(["freeze", "firmware_timing"], work, env), "dvc freeze")


def frozen_stages(work: Path) -> list[str]:
    """The stages DVC itself reads as frozen in ``work``."""
    from dvc.repo import Repo

    with Repo(str(work)) as repo:
        return sorted(st.name for st in repo.index.stages if st.frozen)


def would_run(work: Path, env: dict[str, str]) -> list[str]:
    """The stages new captures reach in ``work``'s graph (``dvc dag``) without passing a frozen one:
    what ``dvc repro`` reruns after a re-capture, read from the graph alone (outputs need not exist)."""
    dot = _checked(_dvc(["dag", "--dot"], work, env), "dvc dag")
    edges = re.findall(r'^"([^"]+)" -> "([^"]+)";', dot, flags=re.M)
    frozen = set(frozen_stages(work))
    reached, todo = set(), ["capture"]
    while todo:
        stage = todo.pop()
        if stage in reached or stage in frozen:
            continue
        reached.add(stage)
        todo += [b for a, b in edges if a == stage]
    return sorted(reached)


def _cpu_so_far(pid: int, *, own: bool = False) -> float | None:
    """CPU seconds (user + sys) of process ``pid`` and of its children it has waited for (``own``:
    of ``pid`` alone); None without ``/proc``."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    # fields[0] is the state (field 3 of proc(5)): utime, stime, cutime, cstime are fields 14-17
    return sum(int(f) for f in fields[11:13 if own else 15]) / os.sysconf("SC_CLK_TCK")


def timed_repro(work: Path, env: dict[str, str]) -> dict:
    """``dvc repro`` in ``work``, each stage's wall and CPU time from the moment DVC names it to the next."""
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "dvc", "repro"], cwd=work, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, bufsize=1)
    assert proc.stdout is not None
    stages: dict[str, float] = {}
    cpus: dict[str, float | None] = {}
    current, since, cpu_since, tail = None, t0, _cpu_so_far(proc.pid), []
    for line in proc.stdout:
        tail = (tail + [line.rstrip()])[-30:]
        m = STAGE.match(line)
        if m:
            now, cpu_now = time.perf_counter(), _cpu_so_far(proc.pid)
            if current:
                stages[current] = now - since
                cpus[current] = None if cpu_now is None or cpu_since is None else cpu_now - cpu_since
            current, since, cpu_since = m.group(1), now, cpu_now
    cpu_end = _cpu_so_far(proc.pid)     # before the wait reaps DVC (then its /proc entry is gone)
    dvc_own = _cpu_so_far(proc.pid, own=True)
    code = proc.wait()
    end = time.perf_counter()
    if current:
        stages[current] = end - since
        cpus[current] = None if cpu_end is None or cpu_since is None else cpu_end - cpu_since
    if code != 0:
        sys.exit("bench_refit: dvc repro failed:\n" + "\n".join(tail))
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    return {"stages_s": {k: round(v, 1) for k, v in sorted(stages.items(), key=lambda kv: -kv[1])},
            "stages_cpu_s": {k: None if cpus[k] is None else round(cpus[k], 1)
                             for k in sorted(stages, key=lambda k: -stages[k])},
            "stages_run": len(stages), "wall_s": round(end - t0, 1), "cpu_s": round(cpu, 1),
            "dvc_own_cpu_s": None if dvc_own is None else round(dvc_own, 1)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", type=Path, metavar="DIR", help="make the copy in DIR (new) and keep it")
    ap.add_argument("--smoke", action="store_true", help="prepare, then dvc repro --dry: which stages would run")
    args = ap.parse_args(argv)
    bin_dir = str(Path(sys.executable).parent)        # rwp, beside this interpreter
    env = {**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", ""), "DVC_NO_ANALYTICS": "1"}
    tmp = None if args.keep else tempfile.TemporaryDirectory(prefix="bench_refit-")
    work = args.keep if args.keep else Path(tmp.name) / "rig"
    try:
        prepare(work, env, up_to_date=not args.smoke)
        if args.smoke:
            out = {"would_run": would_run(work, env), "frozen": frozen_stages(work), "smoke": True, "pass": None}
        else:
            # numba's cache is keyed by the source files' paths, so the copy starts cold: a first
            # re-fit compiles (as a fresh checkout's first run would), the second is the figure (a
            # user re-fitting in their own checkout has the cache warm)
            cold = timed_repro(work, env)
            params = work / "params.yaml"
            params.write_text(set_values(params.read_text(), AGAIN))
            out = {**timed_repro(work, env), "first_refit_cold_cache": {k: cold[k] for k in ("wall_s", "cpu_s")},
                   "frozen": list(FROZEN), "target_s": TARGET_S}
            out["pass"] = out["wall_s"] <= TARGET_S
        out["cores"] = os.cpu_count()
        print(json.dumps(out, indent=2))
    finally:
        if tmp is not None:
            tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
