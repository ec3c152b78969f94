"""The paper's figure style: serif text, one column wide, PD dashed, SMC solid, PID -o-."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import matplotlib.pyplot as plt

COLUMN_WIDTH_IN = 3.5  # one IEEE column
HEIGHT_IN = 2.4

# Paper captions: "- - - nonlinear PD, --- sliding mode, -o- PID".
LINE_STYLE = {
    "pd": dict(linestyle="--", color="black", linewidth=1.0),
    "smc": dict(linestyle="-", color="black", linewidth=1.0),
    "pid": dict(linestyle="-", color="0.45", linewidth=0.8, marker="o", markersize=2.8,
                markerfacecolor="none", markeredgewidth=0.6),
}
LABEL = {"pd": "Nonlinear PD", "smc": "Sliding modes", "pid": "PID"}
# Paper captions for Figs. 2, 7, 8: "--- numerical, — experimental, -.- desired sliding function".
NUMERICAL = dict(linestyle="--", color="black", linewidth=1.0)
EXPERIMENTAL = dict(linestyle="-", color="black", linewidth=1.0)
SLIDING_LINE = dict(linestyle="-.", color="0.35", linewidth=0.9)

RC = {
    "font.family": "serif",
    "font.serif": ["DejaVu Serif", "Times New Roman", "Times"],
    "mathtext.fontset": "dejavuserif",
    "font.size": 8,
    "axes.labelsize": 8,
    "axes.titlesize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "axes.linewidth": 0.6,
    "grid.linewidth": 0.4,
    "grid.color": "0.85",
    "axes.grid": True,
    "legend.frameon": False,
    "figure.dpi": 100,
    "savefig.dpi": 300,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
    "pdf.fonttype": 42,
}


@contextmanager
def paper_style() -> Iterator[None]:
    with plt.rc_context(RC):
        yield


def markevery_for(n: int, marks: int = 25) -> int:
    """Spacing of PID's circles so that about ``marks`` show whatever the sample count."""
    return max(1, n // marks)


def pid_style(n: int) -> dict:
    return {**LINE_STYLE["pid"], "markevery": markevery_for(n)}


def label_source(ax: "plt.Axes", source: str, width_chars: int = 85) -> None:
    """Where the data came from: small grey text under the axes, wrapped to the column width."""
    import textwrap

    if not source:
        return  # the caption names the source
    ax.annotate(textwrap.fill(source, width_chars), xy=(0.0, 0.0), xycoords="axes fraction",
                xytext=(0, -28), textcoords="offset points", ha="left", va="top", fontsize=5,
                color="0.3", annotation_clip=False)


def legend_above(ax: "plt.Axes", ncol: int = 3) -> None:
    """The legend in one row above the axes, clear of the data."""
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=ncol, handlelength=2.4,
              columnspacing=1.2, borderaxespad=0.2)


def save(fig: "plt.Figure", stem: Path) -> list[Path]:
    """Save ``stem.png`` and ``stem.pdf`` (atomically, via temp names) and close the figure."""
    from pipeline.atomic_files import atomic_path

    stem = Path(stem)
    out = []
    for ext in ("png", "pdf"):
        path = stem.with_suffix(f".{ext}")
        with atomic_path(path, "wb") as fh:
            fig.savefig(fh, format=ext, metadata={"CreationDate": None} if ext == "pdf" else None)
        out.append(path)
    plt.close(fig)
    return out
