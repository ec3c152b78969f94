"""ruff over the package, the tests, the benchmarks and CI's scripts (pyproject's [tool.ruff]:
pyflakes and the syntax-level pycodestyle errors): an unused import, an undefined name or a
variable assigned and never read fails the default tier."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.paths import ROOT


def _ruff() -> str:
    beside = Path(sys.executable).with_name("ruff")      # the dev extra's, in this environment
    found = str(beside) if beside.exists() else shutil.which("ruff")
    if not found:
        pytest.skip("ruff is not installed (pip install -e '.[dev]')")
    return found


def test_ruff_finds_nothing():
    r = subprocess.run([_ruff(), "check", "--no-cache", "pipeline", "tests", "benchmarks", ".ci"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-1000:]


def test_ruff_would_find_an_unused_import(tmp_path):
    """The check can fail: the same configuration on a module with an unused import."""
    (tmp_path / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text())
    (tmp_path / "bad.py").write_text("import os\n")
    r = subprocess.run([_ruff(), "check", "--no-cache", "bad.py"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 1 and "F401" in r.stdout, r.stdout
