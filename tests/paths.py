"""Where the tests find things: the repository and the shared data beside it, computed once.

Every test that reads a committed file names it from :data:`ROOT`; every test that reads the
real recordings of other labs (``../shared/data/external``, read in place, never copied into the
project) takes :data:`EXTERNAL` and skips with :data:`needs_external` when a clone lacks it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
"""The repository's root (the folder of ``pyproject.toml``), whatever the test's folder."""

EXTERNAL = ROOT.parent / "shared" / "data" / "external"
"""Real recordings from other labs, beside the repository (absent from a plain clone)."""

needs_external = pytest.mark.skipif(not EXTERNAL.is_dir(),
                                    reason="shared real recordings (../shared/data/external) absent")
"""Skip marker of a test that reads :data:`EXTERNAL`."""
