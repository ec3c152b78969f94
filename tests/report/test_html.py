"""Text from files is text in the report: escaped Markdown, no raw HTML, images only from figures/."""

from __future__ import annotations

import base64
import html
import json
import re
from pathlib import Path

import pytest

from pipeline.report.escape import md_code, md_text
from pipeline.report.html import render, to_html
from tests.paths import ROOT
from tests.inprocess import rwp

HOSTILE = ["<script>alert(1)</script>", "![a](/etc/passwd)", "[click](javascript:alert(1))", "a | b",
           "*not emphasis* _nor this_", "`tick` ``two``", "&amp; &lt;", "#heading?", "line\nbreak", "\\[x]"]


def _text_of(fragment_html: str) -> str:
    """The visible text of an HTML fragment (tags dropped, entities resolved)."""
    return html.unescape(re.sub(r"<[^>]+>", "", fragment_html)).strip()


@pytest.mark.parametrize("value", HOSTILE)
def test_an_escaped_string_renders_as_exactly_its_text(value):
    one_line = " ".join(value.splitlines())
    assert _text_of(to_html(f"x {md_text(value)} y")) == f"x {one_line} y"
    assert _text_of(to_html(f"x {md_code(value)} y")) == f"x {one_line} y"
    cell = to_html(f"| h |\n|---|\n| {md_text(value)} |\n")
    assert cell.count("<td>") == 1 and _text_of(cell.split("<td>")[1]) == one_line


def test_raw_html_and_foreign_images_never_reach_the_page(tmp_path, capsys):
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "ok.png").write_bytes(b"\x89PNG own figure")
    (tmp_path / "secret.txt").write_text("TOPSECRET")
    md = ("<script>alert(1)</script>\n\n<img src=x onerror=alert(1)>\n\n![own](figures/ok.png)\n\n"
          f"![abs]({tmp_path / 'secret.txt'})\n\n![up](figures/../secret.txt)\n\n![gone](figures/missing.png)\n\n"
          "[x](javascript:alert(1)) [y](#sources)\n")
    page = render(md, tmp_path, "t")
    assert "<script>" not in page and "<img src=x" not in page and "onerror=alert" not in page.replace(
        "onerror=alert(1)&gt;", "")
    assert base64.b64encode(b"TOPSECRET").decode() not in page
    imgs = re.findall(r'<img alt="([^"]*)" src="([^"]*)"', page)
    assert imgs == [("own", "data:image/png;base64," + base64.b64encode(b"\x89PNG own figure").decode())]
    assert 'href="javascript:' not in page and 'href="#sources"' in page
    warned = capsys.readouterr().err
    assert warned.count("not one of the report's figures") == 3 and "Traceback" not in warned


@pytest.fixture(scope="module")
def small_inputs(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("hostile")
    params = str(ROOT / "params.yaml")
    assert rwp("simulate", "--controller", "pd", "--duration", "0.5", "--out-dir", base / "sim",
               "--params", params).returncode == 0
    assert rwp("model", "evidence", "--out-dir", base / "model", "--params", params).returncode == 0
    return base


def test_a_hostile_sidecar_is_shown_as_text_in_the_report(small_inputs, tmp_path):
    (tmp_path / "secret.txt").write_text("TOPSECRET-local-file\n")
    sidecar = tmp_path / "hostile.meta.json"
    sidecar.write_text(json.dumps({
        "kind": "drop", "source": {"kind": "hardware"}, "rig_id": "<img src=x onerror=alert(1)>",
        "firmware": f"<script>alert(1)</script> ![a]({tmp_path / 'secret.txt'}) ![b](missing.png)",
        "protocol": "3 | injected cell", "rate_hz": 500, "started_utc": "[x](javascript:alert(1))"}))
    out = tmp_path / "reports"
    res = rwp("report", "--sim-dir", small_inputs / "sim", "--no-pdf", "--firmware-timing", tmp_path / "none.json",
              "--model-evidence", small_inputs / "model", "--estimate-figure", tmp_path / "none",
              "--raw-meta", sidecar, "--out", out, "--params", ROOT / "params.yaml")
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    page = (out / "report.html").read_text()
    assert "<script>alert" not in page and "<img src=x" not in page and 'href="javascript:' not in page
    assert base64.b64encode(b"TOPSECRET-local-file\n").decode() not in page
    assert all(s.startswith("data:image/png;base64,") for s in re.findall(r'<img alt="[^"]*" src="([^"]+)"', page))
    # the sidecar's strings are there, as text, in their row of the sources table
    row = next(r for r in page.split("<tr>") if "hostile recording" in r)
    assert len(re.findall(r"<td[ >]", row)) == 3, "a | in a field must not add a cell"
    shown = _text_of(row)
    for text in ("<img src=x onerror=alert(1)>", "<script>alert(1)</script>", "![b](missing.png)",
                 "3 | injected cell", "[x](javascript:alert(1))"):
        assert text in shown
    assert "<script>alert(1)</script>" not in (out / "report.md").read_text()
