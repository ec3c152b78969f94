"""The paper's figure style: serif text, one column wide, PD dashed, SMC solid, PID -o-."""

from __future__ import annotations

import gc
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, Sequence

import matplotlib.pyplot as plt
import numpy as np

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
    # TrueType (Type 42) fonts in the PDFs, not Type 3: the text stays text (selectable, searchable,
    # the glyphs' own outlines and hinting at any zoom), as print workflows (IEEE's PDF checks) ask
    "pdf.fonttype": 42,
}

# what matplotlib's PDF writer keeps of each font subset it embeds beyond the glyphs: the layout
# tables place glyphs for a text shaper, and a PDF places every glyph itself (ISO 32000's TrueType
# font program needs head, hhea, loca, maxp, cvt, prep, glyf, hmtx, fpgm); subsetting them is over
# half of a subset's time (0.06 s -> 0.026 s for DejaVu Serif), some 50 subsets per report
PDF_FONT_DROPPED_TABLES = ("GSUB", "GPOS", "GDEF")


class _LeanSubset:
    """``fontTools.subset`` as matplotlib's PDF writer calls it, its options dropping
    :data:`PDF_FONT_DROPPED_TABLES`."""

    def __init__(self, subset) -> None:
        self._subset = subset

    def __getattr__(self, name: str):
        return getattr(self._subset, name)

    def Options(self, **kwargs):   # noqa: N802 (the name matplotlib calls)
        options = self._subset.Options(**kwargs)
        options.drop_tables += [t for t in PDF_FONT_DROPPED_TABLES if t not in options.drop_tables]
        return options


def _lean_pdf_fonts() -> None:
    """Make matplotlib's PDF font subsets drop :data:`PDF_FONT_DROPPED_TABLES` (where its subsetting
    goes through ``fontTools.subset`` as in matplotlib 3.5 on; otherwise left as it is). Called where
    a figure is written (the import costs 0.3 s, which a process that draws none need not pay)."""
    try:
        from matplotlib.backends import _backend_pdf_ps as pdf_ps
    except ImportError:
        return
    module = getattr(pdf_ps, "subset", None)
    if getattr(module, "__name__", None) == "fontTools.subset" and hasattr(module, "Options"):
        pdf_ps.subset = _LeanSubset(module)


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


REFERENCE = "reference"   # gid of a drawn reference (zero line, band, sliding line): an inset may cover it
TOL_PX = 1.0              # a series drawn on its axes' edge (axhline, a limit set to the data's extreme)


class FigureDataWarning(UserWarning):
    """A figure whose data leave its axes or whose inset covers its parent's data (:func:`audit`)."""


def _label(artist) -> str:
    label = str(artist.get_label() or "")
    return label if label and not label.startswith("_") else type(artist).__name__


def _axes_name(ax) -> str:
    return (ax.get_title() or ax.get_ylabel() or "axes").replace("\n", " ")


def series(ax) -> list[tuple[object, "np.ndarray", "object"]]:
    """Every visible data artist of ``ax`` as ``(artist, display points, display path or None)``.

    Lines, filled bands and error bars (collections) and bars (patches); texts, the
    grid and the legend are not data.
    """
    from matplotlib.collections import Collection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    out = []
    for art in ax.get_children():
        if not art.get_visible() or art is ax.patch or art in ax.spines.values():
            continue
        if isinstance(art, Line2D):
            xy = np.asarray(art.get_xydata(), dtype=float)
            xy = xy[np.isfinite(xy).all(axis=1)] if xy.size else xy.reshape(0, 2)
            if not xy.size:
                continue
            pts = art.get_transform().transform(xy)
            path = None if art.get_linestyle() in ("None", "none", " ", "") else \
                art.get_transform().transform_path(art.get_path())
            out.append((art, pts, path))
        elif isinstance(art, Collection):
            if type(art).__name__ == "PathCollection" and len(art.get_offsets()):  # a scatter: its offsets
                pts = art.get_offset_transform().transform(np.asarray(art.get_offsets(), dtype=float))
                out.append((art, pts[np.isfinite(pts).all(axis=1)], None))
                continue
            for path in art.get_paths():
                dp = art.get_transform().transform_path(path)
                pts = dp.vertices[np.isfinite(dp.vertices).all(axis=1)]
                if pts.size:
                    out.append((art, pts, dp))
        elif isinstance(art, Patch) and not getattr(art, "_is_legend_patch", False):
            if type(art).__name__ in ("Rectangle", "Polygon", "PathPatch") and art.axes is ax:
                dp = art.get_transform().transform_path(art.get_path())
                pts = dp.vertices[np.isfinite(dp.vertices).all(axis=1)]
                if pts.size:
                    out.append((art, pts, dp))
    return out


def _all_axes(fig) -> list:
    out, todo = [], list(fig.axes)
    while todo:
        ax = todo.pop(0)
        if ax not in out:
            out.append(ax)
            todo += list(ax.child_axes)
    return out


def audit(fig: "plt.Figure") -> list[str]:
    """What is wrong with ``fig``'s data on its axes: one line per problem, empty when none.

    Every series of every axes, insets included, must lie inside its axes' limits
    (within ``TOL_PX`` pixels: a series on the edge is inside), and neither an inset
    (a child axes, with its tick labels and title) nor a legend may cover its axes'
    data: a series, except a reference (``gid="reference"``), must not pass under it.
    """
    # a legend finds its place ("best", "upper right") only when drawn: laid out, not rasterised
    # (the pixels are the PNG's, drawn when it is written)
    fig.draw_without_rendering()
    return _problems(fig)


def _problems(fig: "plt.Figure") -> list[str]:
    problems = []
    renderer = fig.canvas.get_renderer()
    for ax in _all_axes(fig):
        ax.get_xlim(), ax.get_ylim()      # autoscaling is lazy: settle the limits before reading transforms
    for ax in _all_axes(fig):
        box = ax.bbox
        for art, pts, _ in series(ax):
            out = ((pts[:, 0] < box.x0 - TOL_PX) | (pts[:, 0] > box.x1 + TOL_PX) |
                   (pts[:, 1] < box.y0 - TOL_PX) | (pts[:, 1] > box.y1 + TOL_PX))
            if out.any():
                data = ax.transData.inverted().transform(pts[out])
                problems.append(f"{_axes_name(ax)}: {_label(art)}: {int(out.sum())} of {len(pts)} points outside "
                                f"the axes (x {ax.get_xlim()[0]:.3g} to {ax.get_xlim()[1]:.3g}, "
                                f"y {ax.get_ylim()[0]:.3g} to {ax.get_ylim()[1]:.3g}; e.g. "
                                f"({data[0, 0]:.3g}, {data[0, 1]:.3g}))")
        covers = [(f"the inset '{_axes_name(inset)}'", inset.get_tightbbox(renderer)) for inset in ax.child_axes]
        if ax.get_legend() is not None:
            covers.append(("the legend", ax.get_legend().get_window_extent(renderer)))
        for what, cover in covers:
            for art, pts, path in series(ax):
                if art.get_gid() == REFERENCE:
                    continue
                inside = ((pts[:, 0] > cover.x0) & (pts[:, 0] < cover.x1) &
                          (pts[:, 1] > cover.y0) & (pts[:, 1] < cover.y1))
                filled = path is not None and not hasattr(art, "get_xydata")
                if inside.any() or (path is not None and path.intersects_bbox(cover, filled=filled)):
                    problems.append(f"{_axes_name(ax)}: {what} covers {_label(art)}")
    return problems


def clear_inset(ax: "plt.Axes", draw: Callable[["plt.Axes"], None], size: tuple[float, float] = (0.42, 0.42),
                pad: float = 0.03, corners: Sequence[str] = ("upper right", "upper left", "lower right",
                                                              "lower left")) -> "plt.Axes":
    """An inset of ``size`` (axes fractions) in the first corner where it covers none of ``ax``'s data.

    ``draw(inset)`` fills it (its limits and tick labels decide its footprint).
    When every corner is taken, the parent's y-axis gains headroom (its top
    raised by the inset's height) and the inset goes in the upper right; the
    parent's data are never covered.
    """
    w, h = size
    top = 1 - 2.5 * pad - h          # room above for the inset's title
    anchors = {"upper right": (1 - pad - w, top), "upper left": (pad + 0.1, top),
               "lower right": (1 - pad - w, pad + 0.12), "lower left": (pad + 0.1, pad + 0.12)}
    for attempt in range(4):
        for corner in corners:
            inset = ax.inset_axes((*anchors[corner], w, h))
            draw(inset)
            if not [p for p in _problems(ax.figure) if "the inset" in p]:
                return inset
            inset.remove()
        lo, hi = ax.get_ylim()
        free = h + 3.5 * pad            # the inset, its title and a margin below
        ax.set_ylim(lo, hi + (hi - lo) * free / (1 - free))   # the top `free` of the axes left empty
        corners = ("upper right", "upper left")
    raise AssertionError("no clear place for an inset")  # unreachable: headroom frees the top


def _audit_and_write(fig: "plt.Figure", stem: Path, png_written: Callable[[list[str]], None] | None = None
                     ) -> tuple[list[Path], list[str]]:
    """:func:`audit` ``fig``, then write ``stem.png`` and ``stem.pdf`` (atomically, via temp names):
    the paths and the audit's problems. ``png_written(problems)`` is called between the two (the
    PNG is what a page embeds; the PDF is for LaTeX)."""
    from pipeline.atomic_files import atomic_path

    _lean_pdf_fonts()
    problems = audit(fig)
    out = []
    for ext in ("png", "pdf"):
        path = stem.with_suffix(f".{ext}")
        with atomic_path(path, "wb") as fh:
            fig.savefig(fh, format=ext, metadata={"CreationDate": None} if ext == "pdf" else None)
        out.append(path)
        if ext == "png" and png_written is not None:
            png_written(problems)
    return out, problems


def _import_writers() -> None:
    """Import what writing a figure imports on first use, in this process, once.

    Matplotlib's PDF backend, fontTools' subsetter and the font tables it reads, Pillow's image
    plugins: about 0.35 s of CPU that each forked child would otherwise spend again. A small
    figure in the paper's style (text, mathtext) written to memory as PNG and PDF imports exactly
    what a real one does; the fonts it opens are dropped at the fork (matplotlib clears its font
    cache in a child), the modules stay shared.
    """
    import io

    _lean_pdf_fonts()
    with paper_style():
        fig, ax = plt.subplots(figsize=(1.0, 1.0))
        ax.plot([0.0, 1.0], [0.0, 1.0], label="x")
        ax.set_xlabel(r"$\theta$ [deg], $\dot\theta$")
        ax.legend()
        for ext in ("png", "pdf"):
            fig.savefig(io.BytesIO(), format=ext, metadata={"CreationDate": None} if ext == "pdf" else None)
        plt.close(fig)


class _Aside:
    """The figures :func:`save` hands to child processes inside :func:`drawn_aside`.

    A child sends two messages: its audit's problems once the PNG is on disk, then ``None`` once
    the PDF is (or, either time, an error): :meth:`wait` can return at the first, the block's
    end waits for the second.
    """

    PNG, ALL = "png", "all"

    def __init__(self, jobs: int) -> None:
        import multiprocessing

        _import_writers()
        self.ctx = multiprocessing.get_context("fork")
        self.jobs = jobs
        self.running: list[dict] = []     # name, proc, conn, png (its PNG written)
        self.problems: dict[str, list[str]] = {}    # figure's name -> its audit's problems, in the order drawn

    def submit(self, fig: "plt.Figure", stem: Path) -> list[Path]:
        while len(self.running) >= self.jobs:
            self._reap(block=True)
        here, there = self.ctx.Pipe(duplex=False)
        proc = self.ctx.Process(target=_draw_in_child, args=(fig, stem, there), name=f"figure {stem.name}")
        # what exists now out of this process's collections until the block ends: a collection would
        # write to every object's header and copy the pages the children share with this process
        gc.freeze()
        proc.start()
        there.close()
        self.running.append({"name": stem.name, "proc": proc, "conn": here, "png": False})
        self.problems[stem.name] = []
        return [stem.with_suffix(".png"), stem.with_suffix(".pdf")]

    def _reap(self, block: bool) -> None:
        """Read what the children have sent (waiting for one message if ``block``); raise a child's error."""
        from multiprocessing.connection import wait

        if block:
            wait([item["conn"] for item in self.running])
        for item in list(self.running):
            conn = item["conn"]
            while item in self.running and conn.poll():
                try:
                    ok, what = conn.recv()
                except EOFError:            # the child died without a word (killed)
                    ok, what = False, "its drawing process ended without a result"
                if not ok:
                    self._end(item)
                    self.finish(wait_only=True)
                    raise what if isinstance(what, BaseException) else RuntimeError(f"figure {item['name']}: {what}")
                if not item["png"]:
                    item["png"] = True
                    self.problems[item["name"]] = what
                else:
                    self._end(item)

    def _end(self, item: dict) -> None:
        item["proc"].join()
        item["conn"].close()
        self.running.remove(item)

    def wait(self, what: str) -> None:
        """Wait until every figure submitted has its PNG (``PNG``) or both files (``ALL``) on disk."""
        while any(what == self.ALL or not item["png"] for item in self.running):
            self._reap(block=True)

    def finish(self, wait_only: bool = False) -> None:
        """Wait for every child; (unless ``wait_only``) warn each figure's problems, in the order drawn."""
        import warnings

        if wait_only:
            for item in list(self.running):
                self._end(item)
            return
        self.wait(self.ALL)
        for name, problems in self.problems.items():
            for problem in problems:
                warnings.warn(f"{name}: {problem}", FigureDataWarning, stacklevel=3)


def _draw_in_child(fig: "plt.Figure", stem: Path, conn) -> None:
    """In a forked child: audit and write ``fig``; send ``(True, problems)`` when the PNG is written
    and ``(True, None)`` when the PDF is, or ``(False, error)``."""
    import matplotlib.mathtext

    # a collection here would walk every object inherited from the parent (and copy the pages it
    # touches): the child is short-lived, what it allocates goes when it exits
    gc.disable()

    # the parent's parsed mathtext holds font objects whose files this process shares with it: parse
    # afresh (matplotlib empties its own font cache at a fork for the same reason)
    matplotlib.mathtext.MathTextParser._parse_cached.cache_clear()
    try:
        _audit_and_write(fig, stem, png_written=lambda problems: conn.send((True, problems)))
        conn.send((True, None))
    except Exception as exc:      # noqa: BLE001 (back to the parent, which raises it)
        try:
            conn.send((False, exc))
        except Exception:         # noqa: BLE001 (an error that does not pickle: its line)
            conn.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        conn.close()


_ASIDE: _Aside | None = None


@contextmanager
def drawn_aside(jobs: int | None = None) -> Iterator[None]:
    """Inside the block, :func:`save` draws and writes each figure in a child process forked with the
    figure built (``jobs`` at a time, default the cores this process may use) while this process goes
    on; the block ends when every figure is written, each one's audit warned about as :func:`save`
    does. Where the OS cannot fork, or with one core, figures are saved in place as outside it.
    :func:`images_written` inside the block waits for the PNGs only (the PDFs go on being written)."""
    import multiprocessing
    import os

    global _ASIDE
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    jobs = jobs or cores
    if _ASIDE is not None or jobs < 2 or "fork" not in multiprocessing.get_all_start_methods():
        yield
        return
    _ASIDE = aside = _Aside(jobs)
    try:
        yield
    except BaseException:
        aside.finish(wait_only=True)
        raise
    finally:
        _ASIDE = None
        gc.unfreeze()
    aside.finish()


def images_written() -> None:
    """Inside :func:`drawn_aside`: return once every figure saved so far has its PNG on disk (what
    a page embeds), while the children go on writing the PDFs; a child's error is raised here.
    Outside it, or saved in place, the files are already written."""
    if _ASIDE is not None:
        _ASIDE.wait(_Aside.PNG)


def save(fig: "plt.Figure", stem: Path) -> list[Path]:
    """Save ``stem.png`` and ``stem.pdf`` (atomically, via temp names) and close the figure.

    The figure is audited first (:func:`audit`): data off its axes, or under an
    inset or a legend, are warned about (``FigureDataWarning``, an error in the tests).
    Inside :func:`drawn_aside` a child process does it and the warnings come when the block ends.
    """
    import warnings

    stem = Path(stem)
    if _ASIDE is not None:
        out = _ASIDE.submit(fig, stem)
        plt.close(fig)
        return out
    out, problems = _audit_and_write(fig, stem)
    for problem in problems:
        warnings.warn(f"{stem.name}: {problem}", FigureDataWarning, stacklevel=2)
    plt.close(fig)
    return out
