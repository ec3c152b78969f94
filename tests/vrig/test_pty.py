"""The bench's pseudo-terminal (pipeline/vrig/pty.py): bytes both ways, the host's backlog, a hang-up."""

from __future__ import annotations

import os
import sys
import threading
import time

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")


@pytest.fixture
def pty():
    from pipeline.vrig.pty import PtyTransport

    t = PtyTransport()
    yield t
    t.close()


def test_what_the_bench_writes_the_host_reads_byte_for_byte_and_the_backlog_counts_it(pty):
    host = os.open(pty.url, os.O_RDWR | os.O_NOCTTY)
    try:
        frame = bytes(range(256))                  # every byte value: the line is raw (no echo, no CR/LF rewrite)
        assert pty.write_all(frame, threading.Event())
        deadline = time.monotonic() + 2.0           # the kernel hands the bytes to the slave side asynchronously
        while pty.unread() < len(frame) and time.monotonic() < deadline:
            time.sleep(0.001)
        assert pty.unread() == len(frame)
        got = b""
        while len(got) < len(frame):
            got += os.read(host, 4096)
        assert got == frame and pty.unread() == 0
        os.write(host, b"\x7e\x01\x02")
        assert pty.wait(1.0) == b"\x7e\x01\x02"
        assert pty.wait(0.0) == b""                # nothing more: no wait, no bytes
    finally:
        os.close(host)


def test_a_stopped_bench_writes_nothing_and_a_hang_up_is_seen_at_once(pty):
    stop = threading.Event()
    stop.set()
    assert pty.write_all(b"abc", stop) is False and pty.unread() == 0
    pty.set_line_speed(115200)
    pty.hang_up()
    pty.hang_up()                                  # twice is harmless
    assert pty.read() == b""
