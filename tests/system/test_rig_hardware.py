"""A real rig on a serial port (``RWP_PORT=/dev/ttyACM0 pytest -m hardware``); motors stay off."""

from __future__ import annotations

import json
import os

import pytest

from pipeline.model.params import params_from_dict
from pipeline.rig import protocol as P
from pipeline.rig.capture import Request, capture
from pipeline.stages.rig_port import open_rig
from pipeline.rig.link import RigLink
from pipeline.rig.rawfile import meta_path

pytestmark = pytest.mark.hardware
PORT = os.environ.get("RWP_PORT")


@pytest.fixture
def link():
    if not PORT:
        pytest.skip("no rig: set RWP_PORT to its serial port")
    with open_rig(PORT, params_from_dict({})) as (ser, source, _):
        yield RigLink(ser), source


def test_handshake_and_commands(link):
    lk, _ = link
    hello = lk.handshake()
    assert hello.protocol == P.PROTOCOL_VERSION and hello.rate_hz > 0 and hello.v_max <= 12.0
    assert lk.command(P.HEARTBEAT) == P.ACK_OK
    assert lk.command(P.STEP, P.pack_step(1, hello.v_max + 1.0, 0, 1000)) == P.ACK_LIMIT
    assert lk.command(0x7F) == P.ACK_BAD_FRAME          # unknown type (appendix range included)


def test_short_drop_capture_without_loss(link, tmp_path):
    lk, source = link
    hello = lk.handshake()
    out = capture(lk, hello, Request("drop", 3.0), tmp_path / "hw.csv", source, progress=False,
                  say=lambda m: None)
    meta = json.loads(meta_path(out.path).read_text())
    assert out.complete and meta["frames_lost"] == 0 and meta["frames_rejected"] == 0
    assert meta["frames_received"] == 3 * hello.rate_hz
