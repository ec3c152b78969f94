"""Without the AVR toolchain the pipeline keeps the committed firmware timing, and says when it is old."""

from __future__ import annotations

import importlib.util
import json
import shutil

import pytest

from pipeline.report.firmware import measured_when
from tests.paths import ROOT

spec = importlib.util.spec_from_file_location("firmware_timing", ROOT / "benchmarks" / "firmware_timing.py")
ft = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ft)


@pytest.fixture
def bare(tmp_path, monkeypatch):
    """A copy of the firmware sources and params.yaml, and a PATH without avr-gcc or simavr."""
    for rel in ("firmware/rwp", "firmware/simavr"):
        shutil.copytree(ROOT / rel, tmp_path / rel, ignore=shutil.ignore_patterns("build", "__pycache__"))
    for rel in ("firmware/Makefile", "params.yaml"):
        shutil.copy(ROOT / rel, tmp_path / rel)
    monkeypatch.setattr(ft, "ROOT", tmp_path)
    monkeypatch.setenv("PATH", str(tmp_path / "no-tools"))
    out = tmp_path / "firmware_timing.json"
    out.write_text(json.dumps({"pass": True, "measurement": {
        "measured_at": "2026-01-02T03:04:05Z", "git_commit": "abc123", "compiler": "avr-gcc 7.3.0",
        "sources_fingerprint": ft.fingerprint(tmp_path), "current": True}}, indent=2) + "\n")
    return tmp_path, out


def test_unchanged_sources_keep_the_committed_file_byte_for_byte(bare):
    _, out = bare
    before = out.read_bytes()
    assert ft.missing_tools() == list(ft.TOOLS)
    assert ft.main(["--out", str(out)]) == 0
    assert out.read_bytes() == before


def test_changed_sources_without_a_toolchain_mark_the_timing_as_an_older_build(bare):
    root, out = bare
    src = root / "firmware/rwp/src/control.cpp"
    src.write_text(src.read_text() + "\n// a change to the law\n")
    assert ft.main(["--out", str(out)]) == 0
    m = json.loads(out.read_text())["measurement"]
    assert m["current"] is False and "2026-01-02T03:04:05Z" in m["stale_reason"]
    assert any("older build" in line for line in measured_when(json.loads(out.read_text())))
    src.write_text(src.read_text().removesuffix("\n// a change to the law\n"))
    assert ft.main(["--out", str(out)]) == 0
    assert json.loads(out.read_text())["measurement"]["current"] is True


def test_a_changed_firmware_constant_in_params_changes_the_fingerprint(bare):
    root, _ = bare
    before = ft.fingerprint(root)
    p = root / "params.yaml"
    p.write_text(p.read_text().replace("rate_hz: 500", "rate_hz: 400", 1))
    assert ft.fingerprint(root) != before


def test_no_committed_measurement_and_no_toolchain_is_one_clear_error(bare):
    _, out = bare
    out.unlink()
    with pytest.raises(SystemExit, match="no committed measurement.*avr-gcc"):
        ft.main(["--out", str(out)])
