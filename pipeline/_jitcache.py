"""Where numba keeps compiled code: a folder keyed by the package's compiled sources.

numba invalidates a cached function only when *its own* file changes, not when
a function it calls (in another module) does: after an edit to
``pipeline/model`` the closed loop in ``pipeline/sim/core.py`` would silently
run the old physics. Keying the cache folder on a hash of every source file
that holds compiled code makes any such edit a fresh cache.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_COMPILED = ("model", "control", "sim", "estimate", "identify", "rig", "tune")


def source_hash() -> str:
    h = hashlib.sha256()
    for sub in _COMPILED:
        for path in sorted((_PACKAGE / sub).glob("*.py")):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def configure() -> Path:
    """Point numba's cache at ``$RWP_CACHE_DIR`` (default ``~/.cache/rwp``) ``/numba/<hash>``."""
    root = Path(os.environ.get("RWP_CACHE_DIR")
                or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rwp")
    cache = root / "numba" / source_hash()
    os.environ["NUMBA_CACHE_DIR"] = str(cache)
    try:
        import numba.core.config as cfg

        cfg.CACHE_DIR = str(cache)
    except ImportError:  # pragma: no cover - numba is a dependency
        pass
    return cache
