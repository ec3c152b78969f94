"""Compiled code is cached per version of the sources, so an edit never runs stale physics."""

from __future__ import annotations

import shutil

from pipeline import _jitcache


def test_editing_a_callee_module_changes_the_cache_folder(tmp_path, monkeypatch):
    pkg = tmp_path / "pipeline"
    shutil.copytree(_jitcache._PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(_jitcache, "_PACKAGE", pkg)
    before = _jitcache.source_hash()
    plant = pkg / "model" / "plant.py"
    plant.write_text(plant.read_text() + "\n# an edit to the physics\n")
    assert _jitcache.source_hash() != before


def test_numba_uses_the_keyed_folder():
    import numba.core.config as cfg

    import pipeline

    assert cfg.CACHE_DIR == str(pipeline.JIT_CACHE_DIR)
    assert pipeline.JIT_CACHE_DIR.name == _jitcache.source_hash()


def test_the_keyed_folder_is_set_before_numba_loads_when_numba_loads_after_the_package():
    import subprocess
    import sys

    probe = ("import os, pipeline, numba.core.config as cfg\n"
             "from pipeline import _jitcache\n"
             "print(os.environ['NUMBA_CACHE_DIR'] == cfg.CACHE_DIR == str(_jitcache.cache_dir()))\n")
    env = {k: v for k, v in __import__("os").environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, env=env)
    assert out.stdout.strip() == "True", out.stderr
