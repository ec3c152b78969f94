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
