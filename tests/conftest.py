"""Shared fixtures: the paper's parameters, loaded the way the CLI loads them."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pipeline.model.params import Params, load_params

from tests.paths import ROOT


def _one_compile_per_function() -> None:
    """In an xdist worker: a numba function the other worker is compiling is waited for, then loaded.

    The workers share numba's cache folder, but from an empty cache both start by compiling the
    same simulator kernels at once, each paying the whole compilation (compiling was about a third of the
    default tier's CPU from an empty cache). A file lock per cached function, taken inside numba's own
    compiler lock (so a process never waits on a file lock while holding what the other needs),
    makes the second worker wait and then find the first one's result in the cache
    (``Dispatcher.compile`` looks in the cache first). Locks follow the call graph downwards, so
    two workers cannot each hold what the other waits for. Only the order of work changes: the
    compiled code is the same.
    """
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return
    import hashlib
    import tempfile

    import numba.core.config
    from filelock import FileLock, Timeout
    from numba.core.caching import NullCache
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.dispatcher import Dispatcher

    key = hashlib.sha256(str(numba.core.config.CACHE_DIR).encode()).hexdigest()[:16]
    locks = Path(tempfile.gettempdir()) / f"rwp-numba-compile-locks-{key}"
    locks.mkdir(exist_ok=True)
    compile_unlocked = Dispatcher.compile

    def compile_locked(self, sig):
        if isinstance(self._cache, NullCache):     # not cached: nothing the other worker could share
            return compile_unlocked(self, sig)
        with global_compiler_lock:
            lock = FileLock(locks / f"{self.py_func.__module__}.{self.py_func.__qualname__}.lock", timeout=900)
            try:
                lock.acquire()
            except Timeout:      # a stuck worker: compile here rather than wait on it
                return compile_unlocked(self, sig)
            try:
                return compile_unlocked(self, sig)
            finally:
                lock.release()

    Dispatcher.compile = compile_locked


_one_compile_per_function()


def pytest_collection(session) -> None:
    """In an xdist worker: rewrite its share of the test modules' asserts before collecting, for all.

    Collecting imports every test module in every worker, and pytest rewrites each module's asserts
    (their failure messages) as it imports it: about 4 s of CPU per worker for the whole suite, the
    largest part of collection, done again by each worker in a fresh clone (and always where
    ``PYTHONDONTWRITEBYTECODE`` is set, as pytest then keeps no rewritten module). Here each worker
    starts at its own point of the list of test files under the command's paths and rewrites each
    one no worker has yet, into pytest's own cache (``__pycache__/*.pyc`` tagged with pytest's
    version, written atomically); its collection then reads what any worker wrote. Only where the
    work is done changes: the code run is pytest's rewritten module. Anything unexpected in pytest's
    internals leaves the collection as it was.
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if not worker.startswith("gw") or count < 2 or session.config.getoption("assertmode") != "rewrite":
        return
    try:
        from _pytest.assertion import rewrite
        from _pytest.assertion.rewrite import assertstate_key

        state = session.config.stash[assertstate_key]
        files = sorted({f for arg in session.config.args
                        for base in [Path(arg.split("::")[0]).resolve()]
                        for f in ([base] if base.is_file() else base.rglob("test_*.py"))
                        if f.name.startswith("test_") and f.suffix == ".py"})
        start = int(worker[2:]) * len(files) // count
        for fn in files[start:] + files[:start]:
            pyc = rewrite.get_cache_dir(fn) / (fn.name[:-3] + rewrite.PYC_TAIL)
            if rewrite._read_pyc(fn, pyc, state.trace) is not None:
                continue                          # another worker's already
            source_hash, co = rewrite._rewrite_test(fn, session.config)
            if rewrite.try_makedirs(pyc.parent):
                rewrite._write_pyc(state, co, source_hash, pyc)
    except Exception:      # a pytest whose internals differ: each worker rewrites as it collects
        return


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def params() -> Params:
    """The committed params.yaml (the paper's rig)."""
    return load_params(ROOT / "params.yaml")


def params_data() -> dict:
    """The committed params.yaml as its raw mapping (a fresh copy each call: a test may edit it)."""
    from pipeline import yamlio

    data: dict = yamlio.load((ROOT / "params.yaml").read_text())
    return data


def with_overrides(*overrides: str) -> Params:
    return load_params(ROOT / "params.yaml", list(overrides))


def sigint_as_default() -> None:
    """``preexec_fn`` for a child that a test interrupts: SIGINT back to its default action.

    A shell runs a background job (``cmd &``) with SIGINT ignored, and an ignored
    signal is inherited: a Python child would then never see Ctrl-C.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def sigint_raises():
    """In-process: SIGINT raises KeyboardInterrupt, as in a terminal (whatever the runner inherited)."""
    import signal

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


KILL_AT_NTH_REPLACE = """
import os, sys
import pipeline.atomic_files as io
_real, _n, _k = os.replace, [0], int(sys.argv[-1])
def _replace(a, b):
    _n[0] += 1
    if _n[0] == _k:
        os.kill(os.getpid(), 9)
    _real(a, b)
io.os.replace = _replace
"""
"""The prelude of a child script (``python -c PRELUDE + BODY ... N``) that kill -9s itself at its N-th
rename (``os.replace``, what every atomic write ends with): a kill between any two files."""


@pytest.fixture
def drawn_figures(monkeypatch):
    """``plotstyle.save`` audits each figure as it does (a problem is a ``FigureDataWarning``, an error in
    the tests) and keeps it instead of rendering PNG and PDF: ``[(stem, figure)]``, for the tests of what a
    figure shows (rendering is ``plotstyle.save``'s own, tested with the report's figures)."""
    import warnings

    import matplotlib.pyplot as plt

    from pipeline import plotstyle

    drawn: list = []

    def save(fig, stem):
        for problem in plotstyle.audit(fig):
            warnings.warn(f"{Path(stem).name}: {problem}", plotstyle.FigureDataWarning, stacklevel=2)
        drawn.append((Path(stem), fig))
        plt.close(fig)
        return [Path(stem).with_suffix(".png"), Path(stem).with_suffix(".pdf")]

    monkeypatch.setattr(plotstyle, "save", save)
    return drawn
