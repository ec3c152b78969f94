"""Strings read from files go into the report as text: escaped for Markdown, never markup.

A sidecar's ``firmware``, a fit's warning, a path: whatever a file holds is shown as
the characters it holds. :func:`md_text` escapes what Markdown or HTML would read as
markup (links, images, emphasis, table pipes, tags, entities); :func:`md_code` puts a
string in a code span that no backtick inside it can close. The HTML page adds its own
guards (:mod:`pipeline.report.html`: no raw HTML, images only from the figures folder).
"""

from __future__ import annotations

import re
from typing import Any

_BACKSLASHED = re.compile(r"([\\`*\[\]!|{}#])")
_LONE_UNDERSCORE = re.compile(r"(?<![A-Za-z0-9])_|_(?![A-Za-z0-9])")   # intraword _ is no emphasis


def md_text(value: Any) -> str:
    """``value`` as Markdown that renders as exactly its text, on one line."""
    s = " ".join(str(value).splitlines())
    s = s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    s = _BACKSLASHED.sub(r"\\\1", s)
    return _LONE_UNDERSCORE.sub(r"\\_", s)


def md_code(value: Any) -> str:
    """``value`` as one Markdown code span (its content is never markup), on one line."""
    s = " ".join(str(value).splitlines())
    longest = max((len(m) for m in re.findall(r"`+", s)), default=0)
    fence = "`" * (longest + 1)
    pad = " " if s.startswith("`") or s.endswith("`") or not s.strip() else ""
    return f"{fence}{pad}{s}{pad}{fence}"
