"""``report.pdf`` with matplotlib alone (no LaTeX, no browser engine): tables, then figures.

One page per table (from ``tables/*.csv`` and the caption in its ``.md``) and
one per figure (its PNG at 300 dpi, so the page matches the HTML report).
Deterministic: no creation date in the file.
"""

from __future__ import annotations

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


def write_pdf(path: Path, md_text: str, figures: list[Path], tab_dir: Path) -> Path:
    """Write ``path``: a title page, every table in ``tab_dir``, every figure PNG in ``figures``."""
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    with plt.rc_context(RC), atomic_path(path, "wb") as fh, PdfPages(fh, metadata={"CreationDate": None}) as pdf:
        fig = plt.figure(figsize=A4_IN)
        title = md_text.splitlines()[0].lstrip("# ")
        fig.text(0.06, 0.94, title, fontsize=13, va="top")
        fig.text(0.06, 0.90, textwrap.fill(md_text.splitlines()[2], 100), fontsize=8, va="top")
        fig.text(0.06, 0.80, "Full text with every section: report.html / report.md. This PDF holds the "
                 "tables and the figures.", fontsize=8, va="top")
        pdf.savefig(fig)
        plt.close(fig)
        for csv in sorted(Path(tab_dir).glob("*.csv")):
            _table_page(pdf, csv)
        for png in (f for f in figures if f.suffix == ".png"):
            _figure_page(pdf, png)
    return path
