"""``report.pdf`` is the report's text, tables and figures typeset from its HTML."""

from __future__ import annotations

import base64
import io

import pytest

from pipeline.report.html import render
from pipeline.report.pdf import write_pdf

pypdf = pytest.importorskip("pypdf")


@pytest.fixture(scope="module", autouse=True)
def _weasyprint_loads():
    """Skip where WeasyPrint cannot load. Tried when a test of this module first runs, not at
    collection: its import costs each test process most of a CPU second, and only the process that
    runs these tests needs it."""
    try:
        import weasyprint  # noqa: F401
    except (ImportError, OSError) as exc:   # OSError: Pango's libraries missing (.ci/run installs them)
        pytest.skip(f"WeasyPrint cannot load: {exc}")

# a 2x2 grey PNG, so the page carries an embedded figure as the report's do
PNG = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAIAAAACCAAAAABX3VL4AAAADklEQVR4nGNoaGhgYAAABIQBAd7nSUYAAAAASUVORK5CYII=")

MD = """# Two-reaction-wheel pendulum

## The rig and its provenance

The drop test was captured from the virtual rig VRIG-01.

| law | IAE [deg s] |
|---|---|
| SMC | 3.1181 |

![fig](fig.png)

*Paper Fig. 2: the drop test.*
"""


def test_the_pdf_carries_the_running_text_and_tables_and_is_repeatable(tmp_path):
    (tmp_path / "fig.png").write_bytes(PNG)
    html = render(MD, tmp_path, "report")
    first, second = tmp_path / "a.pdf", tmp_path / "b.pdf"
    assert write_pdf(first, html, MD, [], tmp_path) == "weasyprint"
    write_pdf(second, html, MD, [], tmp_path)
    assert first.read_bytes() == second.read_bytes(), "no creation date, a fixed identifier"
    reader = pypdf.PdfReader(io.BytesIO(first.read_bytes()))
    text = " ".join(" ".join(p.extract_text().split()) for p in reader.pages)
    for phrase in ("The rig and its provenance", "captured from the virtual rig VRIG-01", "3.1181",
                   "Paper Fig. 2: the drop test."):
        assert phrase in text, phrase
    assert any("/XObject" in p["/Resources"] for p in reader.pages), "the figure is not embedded"


def test_without_pango_the_pdf_falls_back_to_tables_and_figures_and_says_so(tmp_path, monkeypatch):
    """WeasyPrint raises OSError at import when Pango's libraries are missing."""
    import builtins

    real_import = builtins.__import__

    def no_pango(name, *args, **kwargs):
        if name == "weasyprint":
            raise OSError("cannot load library 'libpango-1.0-0'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pango)
    (tmp_path / "fig.png").write_bytes(PNG)
    tab = tmp_path / "tables"
    tab.mkdir()
    (tab / "t.csv").write_text("law,IAE [deg s]\nSMC,3.1181\n")
    how = write_pdf(tmp_path / "r.pdf", render(MD, tmp_path, "report"), MD, [tmp_path / "fig.png"], tab)
    assert how.startswith("matplotlib fallback") and "libpango" in how
    text = " ".join(p.extract_text() for p in pypdf.PdfReader(tmp_path / "r.pdf").pages)
    assert "3.1181" in text and "WeasyPrint could not load" in " ".join(text.split())


PAGES_MAX = 12     # a journal paper's length, appendix included


@pytest.mark.slow
def test_the_whole_report_typesets_to_at_most_twelve_pages(tmp_path):
    """The report on the pipeline's outputs, as the report stage runs it (dvc.yaml), with its PDF."""
    import yaml

    from tests import inprocess
    from tests.paths import ROOT

    stage = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]["report"]
    missing = [d for d in stage["deps"] if d.startswith("data/") and not (ROOT / d).exists()]
    if missing:
        pytest.skip(f"pipeline outputs missing ({missing[0]}, ...): run `dvc repro` first")
    args = stage["cmd"].split()[1:]
    args[args.index("--out") + 1] = str(tmp_path / "rep")
    r = inprocess.rwp(*args, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    pages = len(pypdf.PdfReader(tmp_path / "rep" / "report.pdf").pages)
    assert pages <= PAGES_MAX, f"report.pdf has {pages} pages"
