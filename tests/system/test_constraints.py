"""constraints.txt (pip-compile's lock of pyproject.toml) pins every dependency the package and its
dev extra name, once, within the range pyproject.toml allows: the Quick start installs with
``-c constraints.txt``, and a dependency missing from it would install at whatever version the
day's index has (how python-control went unpinned when ``rwp export`` arrived)."""

from __future__ import annotations

import re
import tomllib

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from tests.paths import ROOT


def _pins() -> dict[str, str]:
    pins: dict[str, str] = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-]+)==(\S+)", line)
        if m:
            name = canonicalize_name(m.group(1))
            assert name not in pins, f"constraints.txt pins {name} twice"
            pins[name] = m.group(2)
    return pins


def test_every_dependency_is_pinned_once_within_its_range():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [Requirement(r) for r in project["dependencies"] + project["optional-dependencies"]["dev"]]
    names = [canonicalize_name(r.name) for r in reqs]
    assert len(names) == len(set(names)), f"pyproject.toml names a dependency twice: {sorted(names)}"
    pins = _pins()
    for r in reqs:
        name = canonicalize_name(r.name)
        assert name in pins, f"{name} is not in constraints.txt: run pip-compile (README, Development)"
        assert r.specifier.contains(pins[name], prereleases=True), (name, pins[name], str(r.specifier))


def test_test_only_libraries_are_not_imported_by_the_package():
    """filterpy is the reference the compiled filter is tested against (the dev extra), not a
    dependency: an import of it in ``pipeline/`` would fail on a plain ``pip install -e .``."""
    import ast

    dev_only = {"filterpy", "pytest", "hypothesis", "nbclient", "nbformat", "pypdf", "grimp"}
    found = []
    for path in sorted((ROOT / "pipeline").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            found += [f"{path.relative_to(ROOT)}:{node.lineno} {n}" for n in names if n.split(".")[0] in dev_only]
    assert not found, found
