"""``report.pdf``: the whole report, typeset from its HTML by WeasyPrint.

Running text, tables and figures, as in ``report.html``, laid out for A4 with
the print stylesheet below (figures and table rows never split across pages).
WeasyPrint is a pip package that needs Pango (Debian's ``libpango-1.0-0``,
``libpangoft2-1.0-0``; ``.ci/run`` installs them). Where it cannot load, the
report falls back to a PDF drawn by matplotlib alone with the tables and the
figures but no running text, and says so. Both are deterministic: no creation
date, a fixed file identifier.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pandas as pd

from pipeline.io import atomic_path
from pipeline.report.style import RC

A4_IN = (8.27, 11.69)


def _table_page(pdf, csv: Path) -> None:
    import matplotlib.pyplot as plt

    df = pd.read_csv(csv)
    md = csv.with_suffix(".md")
    caption = md.read_text().splitlines()[0].strip("*") if md.exists() else csv.stem
    fig = plt.figure(figsize=A4_IN)
    fig.text(0.06, 0.95, textwrap.fill(caption, 110), va="top", fontsize=8)
    from pipeline.report.tables import _merge_std

    names, cells = _merge_std(df)  # the Markdown's cells: 4 decimals, 'mean ± std'
    ax = fig.add_axes((0.04, 0.05, 0.92, 0.82))
    ax.axis("off")
    tab = ax.table(cellText=cells, colLabels=[textwrap.fill(str(c), 22) for c in names], loc="upper center")
    tab.auto_set_font_size(False)
    tab.set_fontsize(6.5)
    tab.auto_set_column_width(list(range(len(names))))
    numeric = [pd.api.types.is_numeric_dtype(df[c]) for c in names]
    for (r, c), cell in tab.get_celld().items():
        cell.set_linewidth(0.3)
        cell.set_height(0.022 if r else 0.04)
        cell.get_text().set_horizontalalignment("right" if numeric[c] and r else "left")
        cell.PAD = 0.04
    pdf.savefig(fig)
    plt.close(fig)


def _figure_page(pdf, png: Path) -> None:
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    img = mpimg.imread(png)
    fig = plt.figure(figsize=A4_IN)
    h, w = img.shape[:2]
    width = 0.8
    height = width * (h / w) * (A4_IN[0] / A4_IN[1])
    ax = fig.add_axes((0.1, 0.92 - height, width, height))
    ax.imshow(img)
    ax.axis("off")
    fig.text(0.1, 0.95, f"{png.stem} (figures/{png.name}; vector version figures/{png.stem}.pdf)", fontsize=8)
    pdf.savefig(fig)
    plt.close(fig)


PRINT_CSS = """
@page { size: A4; margin: 16mm 15mm 18mm 15mm;
        @bottom-center { content: counter(page) " / " counter(pages); font-size: 8pt; color: #555; } }
body { max-width: none; margin: 0; padding: 0; font-size: 9.5pt; line-height: 1.35; }
h1 { font-size: 16pt; } h2 { font-size: 13pt; break-after: avoid; } h3 { font-size: 11pt; break-after: avoid; }
table { font-size: 7.5pt; break-inside: auto; width: 100%; } tr, img { break-inside: avoid; }
th, td { padding: 0.12rem 0.35rem; }
img { width: 8.9cm; max-width: 100%; margin: 0.3rem 0 0.2rem; }   /* one IEEE column, as printed */
figure { display: inline-block; width: 8.9cm; vertical-align: top; margin-right: 0.4cm; }
figure { break-inside: avoid; margin-top: 0.3rem; margin-bottom: 0.6rem; }
figcaption { font-size: 8pt; }
div.tab { break-inside: auto; } div.tab.keep { break-inside: avoid; }
p.caption { break-after: avoid; font-size: 8pt; }
thead { display: table-header-group; }
tr:last-child, tr:nth-last-child(2) { break-before: avoid; }
code { font-size: 0.85em; }
"""


def write_pdf(path: Path, html_text: str, md_text: str, figures: list[Path], tab_dir: Path) -> str:
    """Write ``path`` from the report's HTML; returns how (``"weasyprint"`` or the fallback's reason)."""
    try:
        import weasyprint
    except (ImportError, OSError) as exc:      # OSError: Pango's shared libraries are missing
        reason = f"matplotlib fallback, no running text (WeasyPrint unavailable: {str(exc).splitlines()[0]})"
        _write_pdf_matplotlib(path, md_text, figures, tab_dir)
        return reason
    import hashlib

    ident = hashlib.sha256(html_text.encode()).hexdigest()[:32].encode()
    # fontTools stamps each embedded font subset's `head.modified` with the time, unless
    # SOURCE_DATE_EPOCH (the reproducible-builds convention) fixes it
    saved = os.environ.get("SOURCE_DATE_EPOCH")
    os.environ["SOURCE_DATE_EPOCH"] = "0"
    try:
        doc = weasyprint.HTML(string=html_text).render(stylesheets=[weasyprint.CSS(string=PRINT_CSS)])
        with atomic_path(path, "wb") as fh:
            doc.write_pdf(fh, pdf_identifier=ident)
    finally:
        if saved is None:
            del os.environ["SOURCE_DATE_EPOCH"]
        else:
            os.environ["SOURCE_DATE_EPOCH"] = saved
    return "weasyprint"


def _write_pdf_matplotlib(path: Path, md_text: str, figures: list[Path], tab_dir: Path) -> Path:
    """Write ``path``: a title page, every table in ``tab_dir``, every figure PNG in ``figures``."""
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    with plt.rc_context(RC), atomic_path(path, "wb") as fh, PdfPages(fh, metadata={"CreationDate": None}) as pdf:
        fig = plt.figure(figsize=A4_IN)
        title = md_text.splitlines()[0].lstrip("# ")
        fig.text(0.06, 0.94, title, fontsize=13, va="top")
        fig.text(0.06, 0.90, textwrap.fill(md_text.splitlines()[2], 100), fontsize=8, va="top")
        fig.text(0.06, 0.80, "WeasyPrint could not load, so this PDF holds only the tables and the figures; "
                 "the full text is in report.html / report.md.", fontsize=8, va="top")
        pdf.savefig(fig)
        plt.close(fig)
        for csv in sorted(Path(tab_dir).glob("*.csv")):
            _table_page(pdf, csv)
        for png in (f for f in figures if f.suffix == ".png"):
            _figure_page(pdf, png)
    return path
