"""The virtual bench on either transport: a loopback socket (any OS) or a pseudo-terminal (POSIX).

The same seeded captures must come out byte for byte the same both ways (the pipeline's
committed outputs depend on it); the socket serves one host at a time and keeps a slow
host's rig within a serial line's few kB; and the host side with the socket needs nothing
a Windows Python lacks (``os.openpty``, ``termios``, ``tty``, ``fcntl``): a subprocess
with those taken away stands in for Windows, which this machine cannot run.
"""

from __future__ import annotations

import hashlib
import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.model.params import params_from_dict
from pipeline.errors import UserError
from pipeline.rig import protocol as P
from pipeline.rig.capture import Request, capture, open_port
from pipeline.rig.ingest import ingest
from pipeline.rig.link import RigLink
from pipeline.stages.rig_port import open_rig
from pipeline.vrig.serve import start_bench
from pipeline.vrig.transport import SocketTransport, open_transport
from tests import inprocess

from tests.conftest import params_data
from tests.paths import ROOT
PARAMS = params_data()


def _processed(tmp_path: Path, transport: str, req: Request, live=None) -> tuple[bytes, dict]:
    """One seeded capture on ``transport``, ingested: the processed CSV's bytes and the raw sidecar."""
    name = f"{req.kind}_{transport}_{len(list(tmp_path.iterdir()))}"
    with open_rig("sim", params_from_dict(PARAMS), speed=0, seed=1, transport=transport) as (ser, source, server):
        link = RigLink(ser)
        out = capture(link, link.handshake(), req, tmp_path / f"{name}.csv", source, progress=False,
                      say=lambda m: None, live=live)
        assert server.error is None
    assert out.complete and out.lost == 0 and out.rejected == 0
    processed = ingest(out.path, tmp_path / "p" / f"{name}.csv")
    return processed.read_bytes(), json.loads(out.path.with_suffix(".meta.json").read_text())


@pytest.mark.parametrize("req", [Request("drop", 3.0), Request("step", 3.0, motor=1, volts=-5.0, pre_s=0.5),
                                 Request("trial", 3.0, law="smc", gains=(10.0, 2.0, 0.1), hold_deg=4.0)],
                         ids=["drop", "step", "trial"])
def test_socket_and_pty_give_the_same_recording_byte_for_byte(tmp_path, req):
    """What the pipeline commits is the processed recording: it depends on the seed and the rig's
    ticks, never on how the bytes travelled (the raw file's SEQ and host times may differ:
    heartbeats' ACKs take sequence numbers as the host's wall clock sends them)."""
    on_pty, meta_pty = _processed(tmp_path, "pty", req)
    on_socket, meta_socket = _processed(tmp_path, "socket", req)
    assert hashlib.sha256(on_socket).hexdigest() == hashlib.sha256(on_pty).hexdigest()
    assert meta_socket["source"] == meta_pty["source"]          # the transport is no provenance of the data
    assert meta_socket["frames_received"] == meta_pty["frames_received"]
    assert meta_pty["frames_received"] >= 1500                  # 3 s at 500 Hz (a trial adds its armed wait)


class SlowHost:
    """A host slower than the rig: each telemetry frame costs it 1 ms (the rig needs about 0.1 ms)."""

    waiting = False

    def __init__(self, server) -> None:
        self.server, self.ahead = server, []

    def on_telemetry(self, t) -> None:
        time.sleep(0.001)
        self.ahead.append(self.server.rig.k - t.tick)    # the rig's clock less the frame's [periods]

    def on_event(self, code: int) -> None:
        pass

    def stop(self) -> None:
        pass


@pytest.mark.slow   # 4000 frames at 1 ms each: 4 s of a sleeping host
def test_a_slow_host_on_the_socket_gets_the_same_recording_and_the_rig_waits_for_it(tmp_path):
    """At speed max the rig runs at most the socket's buffers ahead of a host that lags, not the
    whole mode: the host's heartbeats keep its watchdog fed (no WATCHDOG, every frame kept) and
    the recording is the one a fast host gets."""
    from pipeline.rig.link import RCVBUF_BYTES, READ_BYTES
    from pipeline.vrig.bench import MAX_AHEAD_BYTES
    from pipeline.vrig.transport import SNDBUF_BYTES

    req = Request("drop", 8.0)
    fast, _ = _processed(tmp_path, "socket", req)
    with open_rig("sim", params_from_dict(PARAMS), speed=0, seed=1, transport="socket") as (ser, source, server):
        link = RigLink(ser)
        hello = link.handshake()
        slow = SlowHost(server)
        out = capture(link, hello, req, tmp_path / "slow.csv", source, progress=False, say=lambda m: None, live=slow)
    assert out.complete and out.end_reason == "END" and out.lost == 0 and out.received == 4000
    lead = max(slow.ahead) - min(slow.ahead)          # how far ahead of the host the rig ran [frames]
    # bytes in flight: the rig's send buffer and the host's receive buffer (the system may double
    # each), what waits on the rig's side (MAX_AHEAD_BYTES, then one frame), and the one read the
    # host has taken off the socket and is still handling (READ_BYTES); 19-byte frames
    frame = P.TELEMETRY_FRAME_BYTES
    bound = (2 * (SNDBUF_BYTES + RCVBUF_BYTES) + MAX_AHEAD_BYTES + READ_BYTES + frame) / frame
    assert bound < 4000 - 1 and lead < bound, (lead, bound)   # a runaway rig would be ~3600 ahead
    assert ingest(out.path, tmp_path / "p" / "slow.csv").read_bytes() == fast


def test_the_socket_serves_one_host_at_a_time_and_the_next_after_it(tmp_path):
    """Even while the rig waits for its host (which reads nothing here: the idle telemetry fills
    the line and the rig stops), a second host is turned away within ACCEPT_S."""
    from pipeline.vrig.transport import ACCEPT_S

    with start_bench(params_from_dict(PARAMS), speed=0, seed=1, transport="socket") as server:
        assert server.path.startswith("socket://127.0.0.1:")
        with open_port(server.path, name="sim") as first:
            link = RigLink(first)
            assert link.handshake().rig_id == "VRIG-01"
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline:       # until the rig's clock stops: the line is full
                k = server.rig.k
                time.sleep(0.3)
                if server.rig.k == k:
                    break
            assert server.rig.k == k, "the rig never waited for its host"
            second = socket.create_connection(("127.0.0.1", int(server.path.rsplit(":", 1)[1])))
            second.settimeout(10 * ACCEPT_S)         # ten times the look's period: a loaded machine
            assert second.recv(64) == b""            # turned away: the port is taken
            second.close()
            assert link.command(P.HEARTBEAT) == P.ACK_OK    # the first host is still served
        with open_port(server.path, name="sim") as again:  # the first has gone: the next connects
            assert RigLink(again).handshake().rig_id == "VRIG-01"
        assert server.transport.refused == 1 and server.error is None


def test_a_capture_from_a_served_virtual_rig_says_it_is_virtual(tmp_path):
    """Through the URL of `rwp rig sim` the host cannot tell the port from a rig's: the handshake's
    VRIG id can, and the sidecar says virtual rig."""
    with start_bench(params_from_dict(PARAMS), speed=0, seed=1, transport="socket") as server:
        run = inprocess.rwp("capture", "drop", "--port", server.path, "--duration", "2", "--yes", "--no-progress",
                            "--out", tmp_path / "d.csv", "--out-root", tmp_path / "raw", "--params",
                            ROOT / "params.yaml", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    source = json.loads((tmp_path / "d.meta.json").read_text())["source"]
    assert source["kind"] == "virtual_rig" and source["port"] == server.path


def test_a_closed_socket_port_is_one_line():
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()                                     # a port nobody listens on
    with pytest.raises(UserError, match=rf"--port socket://127.0.0.1:{port}: cannot open"):
        with open_port(f"socket://127.0.0.1:{port}"):
            pass


def test_pty_transport_without_pseudo_terminals_says_to_use_the_socket(monkeypatch):
    monkeypatch.setitem(sys.modules, "pipeline.vrig.pty", None)     # as on Windows: no termios, no openpty
    with pytest.raises(UserError, match="--transport pty: this system has no pseudo-terminals.*--transport socket"):
        open_transport("pty")
    line = SocketTransport()
    assert line.url.startswith("socket://127.0.0.1:") and line.unread() == 0
    line.close()


NO_PTY_PROBE = r"""
import os, sys, types
import fcntl
import pipeline.rig.locks, filelock  # the lock files (filelock picks its own platform module)
import serial, serial.urlhandler.protocol_socket   # pyserial's own platform module (serialwin32 on Windows)
for name in ("termios", "tty", "pty"):
    sys.modules[name] = None         # importing them now fails, as on Windows
# fcntl keeps only the partial files' lock (pipeline.atomic_files.try_lock: msvcrt.locking on Windows)
sys.modules["fcntl"] = types.SimpleNamespace(flock=fcntl.flock, LOCK_EX=fcntl.LOCK_EX, LOCK_NB=fcntl.LOCK_NB,
                                             LOCK_UN=fcntl.LOCK_UN)
del os.openpty, os.ttyname
from pathlib import Path
from pipeline.cli import main
code = main(["capture", "drop", "--port", "sim", "--duration", "1", "--yes", "--no-progress",
             "--out", sys.argv[1], "--params", sys.argv[2]])
loaded = sorted(m for m in ("pipeline.vrig.pty", "pipeline.vrig.link_faults") if m in sys.modules)
print(code, loaded)
"""


def test_the_host_side_and_the_socket_need_no_pty_fcntl_or_termios(tmp_path):
    """Windows stand-in: ``rwp capture --port sim`` (command, bench, socket, link, capture) with
    the POSIX-only modules removed (``fcntl`` down to the file lock that stands for Windows'
    ``msvcrt.locking``) records a complete drop test."""
    out = tmp_path / "drop.csv"
    run = subprocess.run([sys.executable, "-c", NO_PTY_PROBE, str(out), str(ROOT / "params.yaml")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120, env=_env())
    assert run.returncode == 0, run.stderr
    assert run.stdout.split("\n")[-2] == "0 []", run.stdout + run.stderr
    meta = json.loads(out.with_suffix(".meta.json").read_text())
    assert meta["complete"] is True and meta["frames_received"] == 500 and meta["source"]["kind"] == "virtual_rig"


def _env() -> dict[str, str]:
    import os

    return {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
