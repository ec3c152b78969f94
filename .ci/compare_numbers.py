#!/usr/bin/env python3
"""Compare every number of the pipeline's numeric outputs with the committed ones, within a table
of tolerances (.ci/number_tolerances.yaml), instead of their bytes.

    python .ci/compare_numbers.py [--table .ci/number_tolerances.yaml] [--ref HEAD] [--list-files] [FILE ...]

Each file (default: the table's ``files`` globs) is read from the working tree and from git at
``--ref``; JSON and YAML are walked to their numbers (a mapping's keys joined by ``.``, a list's
items as ``[i]``), CSV tables cell by cell (``[row].column``). A number passes when
``|new - old| <= abs + rel |old|`` for the first rule whose ``match`` (a shell-style pattern
over ``FILE:path``) fits it, or when the two differ by one unit of the last digit the project
writes of it (``pipeline.precision.written_places``: a value within noise of a rounding boundary lands
on either side of it, the table-maker's dilemma; for a statistic written at four digits that is
its precision, for an eight-digit value it lies inside ``rel`` anyway); a rule with ``equally_good: true`` also passes a new value inside
the committed file's ``equally_good`` range of that key (``rwp tune``'s set of values whose cost
is within its Monte Carlo standard error of the best); ``skip: true`` leaves a number out (a wall
time). A number that one side has and the other lacks fails. Prints one line per failure and
a summary; exit 0 when everything passes, 1 when something does not, 2 on a bad table or file.
Run from the repository's root, with the package installed (it imports ``pipeline.precision``).
"""

from __future__ import annotations

import argparse
import csv
import fnmatch
import glob
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import yaml

DEFAULT_TABLE = Path(__file__).with_name("number_tolerances.yaml")


def numbers(obj, path: str = ""):
    """``(path, number)`` for every number (not a bool) in JSON/YAML data."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from numbers(v, f"{path}.{k}" if path else str(k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from numbers(v, f"{path}[{i}]")
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield path, float(obj)


def csv_numbers(text: str):
    """``([row].column, number)`` for every cell of a CSV table that reads as a number."""
    for i, row in enumerate(csv.DictReader(io.StringIO(text))):
        for col, cell in row.items():
            try:
                yield f"[{i}].{col}", float(cell)
            except (TypeError, ValueError):
                continue


def parse(name: str, text: str):
    """The numbers of a file's text, its data (None for a CSV) and each float's written place."""
    from pipeline.precision import RESULT_DIGITS, written_places
    from pipeline.yamlio import load

    if name.endswith(".csv"):
        cells = dict(csv_numbers(text))
        return cells, None, {p: math.floor(math.log10(abs(v))) - (RESULT_DIGITS - 1)
                             for p, v in cells.items() if v and math.isfinite(v)}
    data = json.loads(text) if name.endswith(".json") else load(text)
    return dict(numbers(data)), data, written_places(data)


def committed(ref: str, name: str) -> str | None:
    out = subprocess.run(["git", "show", f"{ref}:{name}"], capture_output=True, text=True)
    return out.stdout if out.returncode == 0 else None


def rule_for(rules: list[dict], name: str, path: str) -> dict:
    where = f"{name}:{path}"
    for rule in rules:
        if fnmatch.fnmatchcase(where, rule["match"]):
            return rule
    raise SystemExit(f"compare_numbers: no rule matches {where} (the table needs a final '*')")


def equally_good(data, path: str) -> list[float] | None:
    """The committed ``equally_good`` range of the key a tuned value is stored under (``values``
    and ``overrides`` hold ``control.smc.eta: 7.9``; the range is under the same dotted key)."""
    ranges = (data or {}).get("equally_good") if isinstance(data, dict) else None
    if not isinstance(ranges, dict):
        return None
    for key, bounds in ranges.items():
        if path.endswith("." + key) or path == key:
            return bounds
    return None


def compare(name: str, new_text: str, old_text: str, rules: list[dict]) -> tuple[int, list[str]]:
    new, _, _ = parse(name, new_text)
    old, old_data, places = parse(name, old_text)
    failures, n = [], 0
    for path in sorted(new.keys() | old.keys()):
        rule = rule_for(rules, name, path)
        if rule.get("skip"):
            continue
        n += 1
        if path not in old or path not in new:
            failures.append(f"{name}: {path} is {'new' if path not in old else 'gone'} "
                            f"({new.get(path, old.get(path))!r})")
            continue
        a, b = new[path], old[path]
        if a == b or (math.isnan(a) and math.isnan(b)):
            continue
        tol = float(rule.get("abs", 0.0)) + float(rule.get("rel", 0.0)) * abs(b)
        unit = 10.0 ** places[path] if path in places else 0.0
        if abs(a - b) <= max(tol, 1.000001 * unit):
            continue
        bounds = equally_good(old_data, path) if rule.get("equally_good") else None
        if bounds is not None and min(bounds) <= a <= max(bounds):
            continue
        rel = abs(a - b) / abs(b) if b else math.inf
        why = f"rel {rel:.2g} > {rule.get('rel', 0)}" + (f" + abs {rule['abs']}" if rule.get("abs") else "")
        if bounds is not None:
            why += f", outside the committed equally-good range [{min(bounds):.6g}, {max(bounds):.6g}]"
        failures.append(f"{name}: {path} = {a!r}, committed {b!r} ({why}; rule {rule['match']!r})")
    return n, failures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", help="files to compare (default: the table's `files`)")
    ap.add_argument("--table", type=Path, default=DEFAULT_TABLE, help="the tolerance table (YAML)")
    ap.add_argument("--ref", default="HEAD", help="the commit holding the committed files (default HEAD)")
    ap.add_argument("--list-files", action="store_true",
                    help="print the files the table covers, one a line, and compare nothing")
    args = ap.parse_args(argv)
    try:
        table = yaml.safe_load(args.table.read_text())
        rules = table["rules"]
        assert isinstance(rules, list) and all("match" in r for r in rules)
    except (OSError, yaml.YAMLError, KeyError, TypeError, AssertionError) as exc:
        print(f"compare_numbers: {args.table}: not a tolerance table ({exc})", file=sys.stderr)
        return 2
    names = args.files or sorted({p for pattern in table.get("files", []) for p in glob.glob(pattern)})
    if args.list_files:
        print("\n".join(names))
        return 0
    total, failures, compared = 0, [], 0
    for name in names:
        old_text = committed(args.ref, name)
        if old_text is None:
            print(f"compare_numbers: {name}: not in {args.ref} (a new output: nothing to compare)")
            continue
        try:
            new_text = Path(name).read_text()
            n, bad = compare(name, new_text, old_text, rules)
        except (OSError, ValueError, yaml.YAMLError) as exc:
            print(f"compare_numbers: {name}: cannot read ({exc})", file=sys.stderr)
            return 2
        compared += 1
        total += n
        failures += bad
    for line in failures:
        print(line)
    print(f"compare_numbers: {total} numbers in {compared} files against {args.ref}: "
          f"{total - len(failures)} within tolerance, {len(failures)} not")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
