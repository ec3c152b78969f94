"""Where numba keeps compiled code (a folder keyed by the package's compiled sources), and how
the simulator's inner-loop functions are compiled (:func:`kernel`).

numba invalidates a cached function only when *its own* file changes, not when
a function it calls (in another module) does: after an edit to
``pipeline/model`` the closed loop in ``pipeline/sim/core.py`` would silently
run the old physics. Keying the cache folder on a hash of every source file
that holds compiled code makes any such edit a fresh cache.

Hashing the sources costs time, and a command that compiles nothing (``rwp
--help``, ``rwp report``) should not pay it: :func:`install` only arranges for
the folder to be set at the moment ``numba`` is first imported.

The closed loop calls small compiled functions (the plant's RK4 step, the sensor, one control
period) tens of thousands of times per trajectory. Compiled with numba's defaults, each call
that passes an array increments and decrements the array's reference count (atomic
instructions: with a batch's threads on rows of one array, on one shared counter) and each
division tests for zero to raise ``ZeroDivisionError``; that made a trajectory about 2.2 times
the instructions of the same loop in C (``benchmarks/bench_sim_vs_c.py``). :func:`kernel`
compiles them without either: the results are the same to the last bit on every input that
did not raise before.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
from pathlib import Path
from typing import Any, Callable, TypeVar, cast

_Kernel = TypeVar("_Kernel", bound=Callable[..., Any])

_PACKAGE = Path(__file__).resolve().parent
_COMPILED = ("model", "control", "sim", "estimate", "identify", "rig", "vrig", "tune")


def source_hash() -> str:
    h = hashlib.sha256()
    for sub in _COMPILED:
        for path in sorted((_PACKAGE / sub).glob("*.py")):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


@functools.cache
def cache_dir() -> Path:
    """``$RWP_CACHE_DIR`` (default ``~/.cache/rwp``) ``/numba/<hash of the compiled sources>``."""
    root = Path(os.environ.get("RWP_CACHE_DIR")
                or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rwp")
    return root / "numba" / source_hash()


def configure() -> Path:
    """Point numba's cache at :func:`cache_dir` (numba reads ``NUMBA_CACHE_DIR`` when it loads)."""
    cache = cache_dir()
    os.environ["NUMBA_CACHE_DIR"] = str(cache)
    if "numba.core.config" in sys.modules:
        sys.modules["numba.core.config"].CACHE_DIR = str(cache)
    return cache


class _BeforeNumba:
    """A meta-path finder that finds nothing: it sets the cache folder as ``numba`` is first imported."""

    @classmethod
    def find_spec(cls, name, path=None, target=None):
        if name == "numba":
            if cls in sys.meta_path:
                sys.meta_path.remove(cls)
            os.environ["NUMBA_CACHE_DIR"] = str(cache_dir())
        return None


def kernel(fn: _Kernel) -> _Kernel:
    """``numba.njit`` for an inner-loop function: cached, no reference counting, IEEE division.

    ``_nrt=False`` compiles ``fn`` without numba's runtime: array arguments are borrowed (no
    reference counting; the caller holds them), and ``fn`` may not allocate (numba refuses to
    compile it if it does, so this cannot fail silently). ``error_model="numpy"``: ``x / 0``
    gives ``inf`` or ``nan`` instead of raising, so a division is one instruction.
    Numba's own import is deferred to the first use (:func:`install`'s folder is set by then).
    """
    from numba import njit

    # the dispatcher calls as ``fn`` does; ``_nrt`` is a private option numba's own types do not list
    return cast(_Kernel, njit(cache=True, error_model="numpy", _nrt=False)(fn))  # type: ignore[call-overload]


def install() -> None:
    """Set the cache folder now if numba is loaded, else just before it loads."""
    if "numba" in sys.modules:
        configure()
    elif _BeforeNumba not in sys.meta_path:
        sys.meta_path.insert(0, _BeforeNumba)
