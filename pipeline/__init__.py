"""Identification, estimation, control and reporting for the two-reaction-wheel pendulum."""

from pipeline import _jitcache

__version__ = "0.1.0"

JIT_CACHE_DIR = _jitcache.configure()
