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

from pipeline.atomic_files import atomic_path
from pipeline.plotstyle import RC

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
html body { max-width: none; margin: 0; padding: 0; font-size: 9pt; line-height: 1.3;
            orphans: 1; widows: 1; }   /* a row of figures is a line: any row may start a page */
html body p, html body li { orphans: 2; widows: 2; }
html body h1 { font-size: 15pt; } html body h2 { font-size: 12pt; break-after: avoid; margin: 0.8em 0 0.3em; }
html body h3 { font-size: 10.5pt; break-after: avoid; margin: 0.6em 0 0.2em; }
html body table { font-size: 6.8pt; break-inside: auto; width: 100%; margin: 0.3rem 0; }
html body tr, html body img { break-inside: avoid; }
html body th, html body td { padding: 0.08rem 0.25rem; }
html body img { width: 8.6cm; max-width: 100%; margin: 0.2rem 0 0.1rem; }   /* one IEEE column, as printed */
html body figure { display: inline-block; width: 8.6cm; vertical-align: top; margin: 0.2rem 0.3cm 0.5rem 0;
                   break-inside: avoid; }
html body figcaption { font-size: 7.5pt; max-width: 8.6cm; }
html body div.tab { break-inside: auto; } html body div.tab.keep { break-inside: avoid; }
html body p.caption { break-after: avoid; font-size: 7.5pt; margin: 0.4rem 0 0.1rem; }
html body thead { display: table-header-group; }
html body tr:last-child { break-before: avoid; }
html body code { font-size: 0.85em; }
html body ul, html body ol { margin: 0.2em 0; padding-left: 1.4em; }
"""


def load_typesetter():
    """WeasyPrint, imported (a second of CPU: the report imports it while its figures are still
    being drawn), or the reason it cannot load (Pango's shared libraries missing: an OSError)."""
    try:
        import weasyprint
    except (ImportError, OSError) as exc:      # OSError: Pango's shared libraries are missing
        return exc
    return weasyprint


def write_pdf(path: Path, html_text: str, md_text: str, figures: list[Path], tab_dir: Path) -> str:
    """Write ``path`` from the report's HTML; returns how (``"weasyprint"`` or the fallback's reason)."""
    weasyprint = load_typesetter()
    if isinstance(weasyprint, BaseException):
        exc = weasyprint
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
        # after the page's own style, so that the print rules win the cascade
        printed = html_text.replace("</head>", f"<style>{PRINT_CSS}</style></head>", 1)
        doc = weasyprint.HTML(string=printed).render(stylesheets=[weasyprint.CSS(string=PRINT_CSS)])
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
