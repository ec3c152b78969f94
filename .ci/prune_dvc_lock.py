#!/usr/bin/env python3
"""Drop from ``dvc.lock`` the entries of stages that ``dvc.yaml`` no longer has.

    python .ci/prune_dvc_lock.py [--check]

DVC keeps a stage's lock entry after the stage is renamed or removed, and every stage it runs
reads and rewrites the whole lock (a round-trip YAML parse): after the stages were grouped the
lock held 50 such entries, 12 500 of its 16 800 lines, about 2.5 s of DVC's own time per stage on
a 2-core machine. The live stages are the ones DVC reads from ``dvc.yaml`` (a matrix stage by each
of its names, ``tune@pd-paper``); the kept entries are left as they are, byte for byte.
``--check``: change nothing, exit 1 naming the stale entries when there are any. Run from the
repository's root. Exit 0 done (or nothing stale), 1 stale entries under ``--check``, 2 no
``dvc.lock`` or no DVC repository here.
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path


def live_stages(root: Path) -> set[str]:
    """The stage names DVC reads from ``root``'s ``dvc.yaml``."""
    from dvc.repo import Repo

    with Repo(str(root)) as repo:
        return {stage.addressing.split(":")[-1] for stage in repo.index.stages}


def prune(lock_text: str, live: set[str]) -> tuple[str, list[str]]:
    """``lock_text`` without the stages not in ``live``, and their names (in the lock's order)."""
    from ruamel.yaml import YAML

    yaml = YAML()
    yaml.width = 4096              # DVC's own lines are never folded
    data = yaml.load(lock_text)
    stale = [name for name in data.get("stages", {}) if name not in live]
    if not stale:
        return lock_text, []
    for name in stale:
        del data["stages"][name]
    out = io.StringIO()
    yaml.dump(data, out)
    return out.getvalue(), stale


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if an entry is stale")
    args = ap.parse_args(argv)
    root = Path.cwd()
    lock = root / "dvc.lock"
    if not lock.is_file() or not (root / ".dvc").is_dir():
        print(f"prune_dvc_lock: {root}: no dvc.lock or no .dvc/ (run it from the repository's root)", file=sys.stderr)
        return 2
    text, stale = prune(lock.read_text(), live_stages(root))
    if not stale:
        print("prune_dvc_lock: no stale entries")
        return 0
    if args.check:
        print(f"prune_dvc_lock: {len(stale)} stale entries in dvc.lock: {', '.join(stale)}", file=sys.stderr)
        return 1
    lock.write_text(text)
    print(f"prune_dvc_lock: dropped {len(stale)} stale entries ({', '.join(stale)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
