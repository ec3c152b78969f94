"""A self-contained HTML page from the report's Markdown: images embedded, no network."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import markdown

CSS = """
body { font-family: Georgia, 'DejaVu Serif', serif; max-width: 60rem; margin: 2rem auto;
       padding: 0 1rem; line-height: 1.45; color: #111; }
h1, h2, h3 { font-weight: normal; }
h1 { font-size: 1.7rem; border-bottom: 1px solid #999; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.92rem; }
th, td { padding: 0.25rem 0.6rem; border-top: 1px solid #bbb; border-bottom: 1px solid #bbb; }
th { border-top: 2px solid #333; border-bottom: 1px solid #333; text-align: left; }
td { text-align: right; } td:first-child { text-align: left; }
img { max-width: 100%; width: 32rem; display: block; margin: 0.6rem 0 1.2rem; }
code { font-size: 0.9em; background: #f4f4f4; padding: 0 0.2em; }
.note { color: #555; font-size: 0.9rem; }
figure { margin: 0.6rem 0 1.2rem; } figure img { margin: 0 0 0.3rem; }
figcaption { font-style: italic; font-size: 0.9rem; max-width: 40rem; }
p.caption { margin-bottom: 0.2rem; }
"""

_IMG = re.compile(r'<img alt="([^"]*)" src="([^"]+)"')


# a caption is one paragraph: the groups may not run past a </p>
_FIG = re.compile(r'<p>(<img [^>]*>)</p>\s*<p><em>((?:(?!</p>).)*?)</em></p>', re.S)
_TAB = re.compile(r'<p><strong>((?:(?!</p>).)*?)</strong></p>\s*(<table>.*?</table>)', re.S)
SMALL_TABLE_ROWS = 30   # a table up to this many rows is kept on one page with its caption


def keep_together(body: str) -> str:
    """Figures with their captions as <figure>; small tables with their captions in one unbreakable block."""
    body = _FIG.sub(lambda m: f'<figure>{m.group(1)}<figcaption>{m.group(2)}</figcaption></figure>', body)

    def table(m: re.Match) -> str:
        rows = m.group(2).count("<tr>")
        cls = "tab keep" if rows <= SMALL_TABLE_ROWS else "tab"
        return f'<div class="{cls}"><p class="caption"><strong>{m.group(1)}</strong></p>{m.group(2)}</div>'

    return _TAB.sub(table, body)


def render(md_text: str, base_dir: Path, title: str) -> str:
    """HTML for ``md_text``; image paths relative to ``base_dir`` become data URIs."""
    body = markdown.markdown(md_text, extensions=["tables", "fenced_code", "toc"])

    def embed(m: re.Match) -> str:
        alt, src = m.group(1), m.group(2)
        if src.startswith("data:"):
            return m.group(0)
        path = base_dir / src
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        mime = "image/png" if path.suffix == ".png" else "image/svg+xml"
        return f'<img alt="{alt}" src="data:{mime};base64,{data}"'

    body = _IMG.sub(embed, body)
    body = keep_together(body)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{title}</title><style>{CSS}</style></head><body>\n{body}\n</body></html>\n")
