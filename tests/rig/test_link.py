"""The host's link: ``--port`` as a device or a pyserial URL, and reads of whole frames."""

from __future__ import annotations

import socket
import time

from pipeline.rig import protocol as P
from pipeline.rig.link import RCVBUF_BYTES, RigLink, open_serial


def _served() -> tuple[socket.socket, str]:
    server = socket.create_server(("127.0.0.1", 0))
    return server, f"socket://127.0.0.1:{server.getsockname()[1]}"


def test_a_socket_url_counts_the_bytes_waiting_and_reads_them_at_once():
    """pyserial's own socket:// port says 0 or 1 waiting, so a reader takes a byte per read."""
    server, url = _served()
    port = open_serial(url, 250000, 0.05)
    conn, _ = server.accept()
    try:
        frames = b"".join(P.encode(P.ACK, k, bytes(P.LENGTHS[P.ACK])) for k in range(3))
        conn.sendall(frames)
        deadline = time.monotonic() + 2.0
        while port.in_waiting < len(frames) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert port.in_waiting == len(frames)
        assert port.read(port.in_waiting) == frames and port.in_waiting == 0
        assert port._socket.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF) >= RCVBUF_BYTES
    finally:
        port.close()
        conn.close()
        server.close()
    assert not port.is_open


class Trickle:
    """A port double: nothing waiting until a byte is read, then the rest of the frame."""

    def __init__(self, data: bytes) -> None:
        self.data, self.reads = data, 0

    @property
    def in_waiting(self) -> int:
        return len(self.data) if self.reads else 0

    def read(self, n: int) -> bytes:
        self.reads += 1
        out, self.data = self.data[:n], self.data[n:]
        return out

    def write(self, data: bytes) -> int:
        return len(data)


def test_a_read_that_waited_for_a_byte_takes_the_rest_of_its_frame_with_it():
    frame = P.encode(P.ACK, 7, bytes(P.LENGTHS[P.ACK]))
    port = Trickle(frame)
    link = RigLink(port)
    assert link._read() == frame and port.reads == 2      # one byte (waited for), then the rest behind it
