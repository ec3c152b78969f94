"""Identification, estimation, control and reporting for the two-reaction-wheel pendulum."""

from pipeline import _jitcache

__version__ = "0.1.0"

_jitcache.install()


def __getattr__(name: str):
    if name == "JIT_CACHE_DIR":  # where numba keeps compiled code (hashing the sources on first use)
        return _jitcache.cache_dir()
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")
