"""A self-contained HTML page from the report's Markdown: images embedded, no network.

The Markdown holds text read from files (escaped where it is inserted,
:mod:`pipeline.report.escape`); the page guards once more. Raw HTML in the
Markdown is shown as text, never passed through; an image is embedded only from
the report's own ``figures/`` folder (anything else, a path outside it or one
missing, becomes its alt text and a warning); a link goes only to an anchor of the
page.
"""

from __future__ import annotations

import base64
import html
import os
import re
import sys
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


FIGURES = "figures"          # the only folder (under the page's) an image is embedded from
IMAGE_TYPES = {".png": "image/png", ".svg": "image/svg+xml"}
_IMG_TAG = re.compile(r'<img alt="([^"]*)" src="([^"]*)"([^>]*>)')
_HREF = re.compile(r'<a href="([^"]*)"')


def to_html(md_text: str) -> str:
    """The Markdown as HTML, raw HTML in it shown as text (Python-Markdown would pass it through)."""
    md = markdown.Markdown(extensions=["tables", "fenced_code", "toc"])
    md.preprocessors.deregister("html_block")
    md.inlinePatterns.deregister("html")
    return md.convert(md_text)


def figure_file(src: str, base_dir: Path) -> Path | None:
    """The file of an image ``src`` if it is one of the report's figures (inside ``base_dir/figures``)."""
    if not src or "://" in src or src.startswith(("/", "\\")) or ":" in src.split("/")[0]:
        return None
    root = os.path.realpath(base_dir / FIGURES)
    path = os.path.realpath(base_dir / src)
    if os.path.commonpath([root, path]) != root or Path(path).suffix not in IMAGE_TYPES:
        return None
    return Path(path) if os.path.isfile(path) else None


def render(md_text: str, base_dir: Path, title: str) -> str:
    """HTML for ``md_text``; the report's figures (``base_dir/figures/...``) become data URIs."""
    body = to_html(md_text)

    def embed(m: re.Match) -> str:
        alt, src = m.group(1), html.unescape(m.group(2))
        path = figure_file(src, base_dir)
        if path is None:
            print(f"rwp: warning: report image {src!r}: not one of the report's figures; shown as its "
                  f"name, not embedded", file=sys.stderr)
            return f'<span class="note">[image not embedded: {html.escape(src)}]</span>'
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f'<img alt="{alt}" src="data:{IMAGE_TYPES[path.suffix]};base64,{data}"{m.group(3)}'

    body = _IMG_TAG.sub(embed, body)
    body = _HREF.sub(lambda m: m.group(0) if m.group(1).startswith("#") else "<a", body)   # anchors only
    body = keep_together(body)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>\n{body}\n</body></html>\n")
