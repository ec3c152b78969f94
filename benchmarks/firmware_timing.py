"""The pipeline's firmware timing: measured where the AVR toolchain is, kept where it is not.

Run (the DVC stage ``firmware_timing``):
``python benchmarks/firmware_timing.py --out data/processed/firmware_timing.json``.

With ``avr-gcc`` and ``simavr`` on ``PATH`` it builds the firmware and its simavr
harness (``make -C firmware sim``), runs ``benchmarks/bench_firmware.py`` and
writes its result with a ``measurement`` record: when (UTC), from which commit,
with which compiler, and a fingerprint of what was built (every file of
``firmware/rwp`` and ``firmware/simavr``, the Makefile, and the constants header
as ``params.yaml`` makes it).

Without them (a bare machine: Python and pip only) it keeps the committed
measurement (the output is git-tracked and ``persist``-ed): byte for byte when the
fingerprint still matches, so a fresh clone's ``dvc repro`` completes and changes
nothing; with ``measurement.current: false`` and a one-line ``stale_reason``
when the firmware's sources or constants changed since, which the report
prints, so an older build's timing is never shown as the current one.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import hashlib
import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeline import yamlio  # noqa: E402
from pipeline.atomic_files import dumps_json, write_text  # noqa: E402
from pipeline.rig.firmware_header import render_header  # noqa: E402

TOOLS = ("avr-gcc", "avr-objcopy", "simavr")
SOURCES = ("firmware/rwp", "firmware/simavr", "firmware/Makefile")
GENERATED = "firmware/rwp/generated_params.h"   # fingerprinted as params.yaml makes it, not as on disk


def fingerprint(root: Path | None = None) -> str:
    """sha256 of the firmware's sources and of the constants header ``params.yaml`` gives."""
    root = root or ROOT
    h = hashlib.sha256()
    files = []
    for rel in SOURCES:
        p = root / rel
        files += sorted(q for q in p.rglob("*") if q.is_file()) if p.is_dir() else [p]
    for path in files:
        rel = path.relative_to(root).as_posix()
        if rel == GENERATED or "__pycache__" in rel:
            continue
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    params = yamlio.load((root / "params.yaml").read_text())
    h.update(GENERATED.encode() + b"\0" + render_header(params).encode())
    return h.hexdigest()


def missing_tools() -> list[str]:
    return [t for t in TOOLS if shutil.which(t) is None]


def _git_commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", *SOURCES], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (no git)"
    return head + (" (firmware sources modified)" if dirty else "")


def measure(out: Path, bench_args: list[str]) -> dict:
    subprocess.run(["make", "-j2", "-C", str(ROOT / "firmware"), "sim"], check=True)
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_firmware

    tmp = out.with_name(f".{out.name}.measuring")
    argv = sys.argv
    sys.argv = ["bench_firmware.py", "--out", str(tmp), *bench_args]
    try:
        with contextlib.redirect_stdout(io.StringIO()):      # the JSON goes to the file
            bench_firmware.main()
        result = json.loads(tmp.read_text())
    finally:
        sys.argv = argv
        tmp.unlink(missing_ok=True)
    cc = subprocess.run(["avr-gcc", "--version"], capture_output=True, text=True).stdout.splitlines()
    result["measurement"] = {
        "measured_at": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "git_commit": _git_commit(), "compiler": cc[0] if cc else "avr-gcc",
        "sources_fingerprint": fingerprint(), "current": True}
    return result


def kept(out: Path, missing: list[str]) -> tuple[dict, str]:
    """The committed measurement, marked current or not against today's sources."""
    try:
        result = json.loads(out.read_text())
    except (OSError, json.JSONDecodeError):
        raise SystemExit(f"firmware_timing: {out}: no committed measurement to keep, and "
                         f"{', '.join(missing)} not found (firmware/install-deps.sh installs them)") from None
    m = dict(result.get("measurement") or {})
    now = fingerprint()
    when = m.get("measured_at", "an unrecorded date")
    m.pop("stale_reason", None)
    m.pop("sources_fingerprint_now", None)
    if m.get("sources_fingerprint") == now:
        m["current"] = True
        note = f"kept the measurement of {when} (firmware sources unchanged since)"
    else:
        m.update(current=False, sources_fingerprint_now=now,
                 stale_reason=(f"timing from an older build (measured {when}, commit "
                               f"{m.get('git_commit', 'unknown')}): the firmware's sources or constants "
                               f"changed since, and this machine has no {', '.join(missing)} to measure "
                               "again (firmware/install-deps.sh)"))
        note = "KEPT AN OLDER BUILD'S TIMING: " + m["stale_reason"]
    result["measurement"] = m
    return result, note


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    args, bench_args = ap.parse_known_args(argv)
    missing = missing_tools()
    if not missing:
        write_text(args.out, dumps_json(measure(args.out, bench_args)))
        print(f"firmware_timing: measured, {args.out}", file=sys.stderr)
        return 0
    result, note = kept(args.out, missing)
    text = dumps_json(result)
    if text != args.out.read_text():
        write_text(args.out, text)
    print(f"firmware_timing: {', '.join(missing)} not found; {note}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
