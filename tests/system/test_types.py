"""mypy over the physics, the control laws and the fits (pyproject's [tool.mypy]: strict on
``pipeline/model``, ``pipeline/control`` and ``pipeline/identify``; the modules they import are
read for their types but not held to strict): an untyped function, an ``Any`` returned as a
float or a wrong argument type there fails the default tier.

mypy keeps its cache in a folder of the system's temporary directory keyed by this checkout's
path: the first run (a fresh clone, CI) analyses everything it follows (about 690 modules: IPython
and rich, which matplotlib and pydantic import, are skipped), about 7 s of CPU on the 2-core
machine; a later one only what changed, under a second when nothing did.
"""

from __future__ import annotations

import hashlib
import importlib.util
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from tests.paths import ROOT


def _mypy() -> list[str]:
    if importlib.util.find_spec("mypy") is None:
        pytest.skip("mypy is not installed (pip install -e '.[dev]')")
    return [sys.executable, "-m", "mypy"]


def _cache_dir(root: Path) -> Path:
    return Path(tempfile.gettempdir()) / f"rwp-mypy-{hashlib.sha256(str(root).encode()).hexdigest()[:12]}"


# the type checker belongs to the default tier (a change that breaks the types fails the README's test
# command); it costs about 7 s of CPU in a fresh clone, whose mypy cache is empty
def test_mypy_finds_nothing():
    r = subprocess.run([*_mypy(), "--cache-dir", str(_cache_dir(ROOT))], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-1000:]


def test_mypy_would_find_an_untyped_function(tmp_path):
    """The check can fail: the same configuration on a package whose model module has an untyped
    function; the same function in a module outside the three strict packages passes."""
    (tmp_path / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text())
    for package in ("pipeline", "pipeline/model", "pipeline/control", "pipeline/identify"):
        (tmp_path / package).mkdir(exist_ok=True)
        (tmp_path / package / "__init__.py").write_text("")
    (tmp_path / "pipeline" / "loose.py").write_text("def half(x):\n    return x / 2\n")
    (tmp_path / "pipeline" / "model" / "bad.py").write_text(
        "from pipeline.loose import half\n\n\ndef twice(x):\n    return 2 * x\n\n\nhalf(1.0)\n")
    r = subprocess.run([*_mypy(), "--cache-dir", str(tmp_path / ".mypy_cache")], cwd=tmp_path,
                       capture_output=True, text=True)
    assert r.returncode == 1, r.stdout + r.stderr
    errors = [line for line in r.stdout.splitlines() if ": error:" in line]
    # twice() is untyped in a strict package; half() is untyped too, but outside them (its call from
    # strict code is an error of bad.py's, no-untyped-call: strict code calls typed functions only)
    assert any(e.startswith("pipeline/model/bad.py:4:") and "[no-untyped-def]" in e for e in errors), r.stdout
    assert not any(e.startswith("pipeline/loose.py") for e in errors), r.stdout
