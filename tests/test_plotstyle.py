"""``pipeline.plotstyle.drawn_aside``: figures drawn and written by forked children while the
caller goes on, the same files and the same audit as :func:`pipeline.plotstyle.save` in place.
(The audit itself and the paper's figures: ``tests/report/test_figures.py``.)"""

from __future__ import annotations

import contextlib
import os
import warnings

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pipeline import plotstyle  # noqa: E402

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="drawn_aside forks; elsewhere save draws in place")


def _figure(i: int, off_axes: bool = False):
    """A small figure with text and mathtext (the fonts a child must open afresh); ``off_axes``:
    a series beyond the y-limits, which the audit reports."""
    with plotstyle.paper_style():
        fig, ax = plt.subplots(figsize=(plotstyle.COLUMN_WIDTH_IN, plotstyle.HEIGHT_IN))
        t = np.linspace(0.0, 1.0, 200)
        ax.plot(t, np.sin(2 * np.pi * (i + 1) * t), label=rf"$\theta_{i}$ [rad]")
        ax.set_xlabel(r"$t$ [s]")
        plotstyle.legend_above(ax, ncol=1)
        if off_axes:
            ax.set_ylim(-0.5, 0.5)
    return fig


def _save_all(out, n: int, off: int | None = None) -> list:
    return [p for i in range(n) for p in plotstyle.save(_figure(i, i == off), out / f"fig{i}")]


def test_figures_drawn_aside_are_the_same_files_as_drawn_in_place(tmp_path):
    (tmp_path / "here").mkdir()
    (tmp_path / "aside").mkdir()
    here = _save_all(tmp_path / "here", 5)
    with plotstyle.drawn_aside(jobs=2):
        aside = _save_all(tmp_path / "aside", 5)
        # the paths come back at once, the PNGs (what a page embeds) whole once images_written returns,
        # every file when the block ends
        plotstyle.images_written()
        assert [p.read_bytes() for p in aside if p.suffix == ".png"] == \
            [p.read_bytes() for p in here if p.suffix == ".png"]
    assert [p.name for p in aside] == [p.name for p in here]
    for a, b in zip(here, aside):
        assert a.read_bytes() == b.read_bytes(), a.name
    assert not [p for p in (tmp_path / "aside").iterdir() if p.suffix == ".tmp"]


def _figure_warnings(out, aside: bool) -> tuple[list[str], list[str]]:
    """The FigureDataWarnings of saving three figures, the second with data off its axes: (while
    saving, all)."""
    out.mkdir()
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with plotstyle.drawn_aside(jobs=2) if aside else contextlib.nullcontext():
            _save_all(out, 3, off=1)
            during = list(seen)
    def words(ws):
        return [str(w.message) for w in ws if issubclass(w.category, plotstyle.FigureDataWarning)]
    return words(during), words(seen)


def test_an_audit_problem_drawn_aside_is_warned_as_in_place_when_the_block_ends(tmp_path):
    during_here, here = _figure_warnings(tmp_path / "here", aside=False)
    during_aside, aside = _figure_warnings(tmp_path / "aside", aside=True)
    assert here and all(w.startswith("fig1: ") for w in here) and "outside the axes" in here[0], here
    assert during_here == here and during_aside == []
    assert aside == here


def test_a_figure_that_cannot_be_written_fails_the_block_with_its_error(tmp_path):
    (tmp_path / "blocked").write_text("a file where the folder should be")
    with pytest.raises(Exception) as err:
        with plotstyle.drawn_aside(jobs=2):
            plotstyle.save(_figure(0), tmp_path / "fine")
            plotstyle.save(_figure(1), tmp_path / "blocked" / "fig")
    assert "blocked" in str(err.value)
    assert (tmp_path / "fine.png").is_file()       # the other child finished before the error was raised


def test_with_one_job_figures_are_saved_in_place(tmp_path):
    with plotstyle.drawn_aside(jobs=1):
        paths = plotstyle.save(_figure(0), tmp_path / "fig0")
        assert all(p.is_file() for p in paths)     # written before save returned



def test_a_figure_pdf_embeds_truetype_subsets_without_layout_tables_and_keeps_its_text(tmp_path):
    import io

    import pypdf
    from fontTools.ttLib import TTFont

    with plotstyle.paper_style():        # as the report's figures are saved (pdf.fonttype 42)
        pdf = [p for p in plotstyle.save(_figure(3), tmp_path / "fig") if p.suffix == ".pdf"][0]
    page = pypdf.PdfReader(pdf).pages[0]
    fonts = [f.get_object()["/DescendantFonts"][0].get_object()["/FontDescriptor"]["/FontFile2"].get_data()
             for f in page["/Resources"]["/Font"].values()]
    assert fonts, "no TrueType (Type 42) font embedded"
    for data in fonts:
        tables = set(TTFont(io.BytesIO(data)).keys())
        assert {"glyf", "loca", "hmtx", "head"} <= tables and not tables & set(plotstyle.PDF_FONT_DROPPED_TABLES)
    assert "[s]" in page.extract_text()      # the axis label is text, not outlines
