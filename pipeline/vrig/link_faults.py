"""Fault injection on the link: a byte proxy between the rig's terminal and a new one.

:class:`FaultProxy` opens the rig's pseudo-terminal, serves a second one to
the host, and forwards bytes both ways. Rig-to-host traffic is cut into
frames (the rig's stream is clean, so this is exact) and, on a seeded
schedule over the mode's TELEMETRY frames, one fault is applied per chosen
frame:

======================  ================================================  =================
fault                   what                                              host counts
======================  ================================================  =================
``drop``                the frame is not forwarded                        lost 1
``dup``                 the frame is forwarded twice                      rejected 1
``flip``                one bit flipped after the sync pair               lost 1, rejected 1
``truncate``            the frame's last 1..len-3 bytes are cut           lost 1, rejected 1
``drop_byte``           one byte after the sync pair removed              lost 1, rejected 1
``dup_byte``            one byte after the sync pair sent twice           lost 1, rejected 1
``garbage``             a burst of 1..40 random bytes before the frame    none
``fake_header``         garbage holding a fake ``A5 5A LEN`` header       rejected 1
``disconnect``          the host's terminal is closed                     capture incomplete
======================  ================================================  =================

The counts hold exactly when the bytes the receiver re-hunts through after
a failure hold no other ``SYNC0`` (0xA5): garbage never contains one, and a
corrupted frame that would contain one defers the fault to the next frame.
A corrupted frame is held back until the frame after it has come, and sent
only if a receiver given both (after the frame before) rejects it once and
accepts the next: otherwise the frame goes intact and the fault is deferred.
Without that check about one corruption in 4 000 is no loss at all (a cut or
lost last byte that was 0xA5 is made whole again by the next frame's
``SYNC0``; a doubled CRC byte equal to its neighbour) and one in 65 536 passes
its CRC with the next frame's bytes, and the counts would not hold.
A deferred fault goes first to the next eligible frame and a fault scheduled
there waits behind it: every scheduled fault is applied, some a frame or two late.
Every applied fault is logged in ``applied`` (kind, frame seq and tick), so
a test derives the expected counts from what was done. Host-to-rig bytes,
ACK and EVENT frames pass untouched.
"""

from __future__ import annotations

import fcntl
import os
import select
import struct
import termios
import threading
import tty
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from pipeline.rig import protocol as P
from pipeline.vrig.bench import MAX_AHEAD_BYTES

CORRUPTIONS = ("flip", "truncate", "drop_byte", "dup_byte")
FAULTS = ("drop", "dup", "flip", "truncate", "drop_byte", "dup_byte", "garbage", "fake_header", "disconnect")
EFFECT = {"drop": (1, 0), "dup": (0, 1), "flip": (1, 1), "truncate": (1, 1), "drop_byte": (1, 1),
          "dup_byte": (1, 1),
          "garbage": (0, 0), "fake_header": (0, 1), "disconnect": (0, 0)}  # (lost, rejected)


@dataclass
class Schedule:
    """Which mode-TELEMETRY frame (0-based index) gets which fault."""

    at: dict[int, str]
    seed: int = 0

    @classmethod
    def random(cls, seed: int, n_frames: int, counts: dict[str, int], gap: int = 4,
               margin: int = 20) -> "Schedule":
        """``counts[kind]`` faults spread over frames ``margin .. n_frames - margin``, ``gap`` apart."""
        rng = np.random.default_rng(seed)
        kinds = [k for k, n in counts.items() for _ in range(n)]
        slots = np.arange(margin, n_frames - margin, gap)
        if len(kinds) > len(slots):
            raise ValueError(f"{len(kinds)} faults do not fit in {n_frames} frames {gap} apart")
        chosen = np.sort(rng.choice(slots, size=len(kinds), replace=False))
        rng.shuffle(kinds)
        return cls(dict(zip(chosen.tolist(), kinds)), seed)


@dataclass
class Applied:
    kind: str
    index: int
    seq: int
    tick: int


@dataclass
class _Held:
    """A corrupted frame waiting for the frame after it (see the module's notes)."""

    frame: bytes            # as the rig sent it
    out: bytes              # as it would be forwarded
    applied: Applied
    log_at: int             # its position in ``log`` (-1 without ``keep_log``)


@dataclass
class FaultProxy:
    """Forward ``upstream`` (the rig's terminal) to a new terminal ``path``, with faults."""

    upstream: str
    schedule: Schedule
    applied: list[Applied] = field(default_factory=list)
    eligible: Callable[[P.Telemetry], bool] | None = None   # which mode frames the schedule counts (default all)
    keep_log: bool = False      # log every mode frame the rig sent (``log``) and which were harmed (``gone``)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.schedule.seed + 1)
        self.up = os.open(self.upstream, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.up)
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self.framer = P.Decoder()
        self.index = 0            # mode TELEMETRY frames seen (that are ``eligible``)
        self.log: list[tuple[int, ...]] = []
        self.gone: list[int] = []   # positions in ``log`` of frames the host cannot receive intact
        self.skipped: dict[int, int] = {}   # position in ``log`` -> frames the rig itself skipped before it
        self.upstream_lost = 0      # frames the rig did not send (its sequence numbers jump): not ours
        self._seq: int | None = None
        self._pending_skip = 0
        self.pending: list[str] = []     # faults due, first first: a deferred one waits here and
                                         # a scheduled one behind it, so none is ever lost
        self._held: _Held | None = None
        self._before = b""          # the last frame forwarded intact
        self.closed = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="fault-proxy", daemon=True)

    def start(self) -> "FaultProxy":
        self._thread.start()
        return self

    # ------------------------------------------------------------------ faults
    def _garbage(self, n: int) -> bytes:
        g = self.rng.integers(0, 256, size=n, dtype=np.uint8)
        g[g == P.SYNC0] = 0x00
        return g.tobytes()

    def _corrupt(self, kind: str, frame: bytes) -> bytes:
        n = len(frame)
        if kind == "flip":
            i = int(self.rng.integers(2, n))
            b = bytearray(frame)
            b[i] ^= 1 << int(self.rng.integers(0, 8))
            return bytes(b)
        if kind == "truncate":
            return frame[:n - int(self.rng.integers(1, n - 2))]
        if kind == "dup_byte":  # not the last byte: the frame's own LEN + 7 bytes would stay intact
            i = int(self.rng.integers(2, n - 1))
            return frame[:i + 1] + frame[i:]
        i = int(self.rng.integers(2, n))
        return frame[:i] + frame[i + 1:]

    def _process(self, frame: bytes, f: P.Frame) -> bytes:
        """The bytes to forward for one frame of the rig's stream (a held corrupted one first)."""
        if self._seq is not None:          # a rig that falls behind skips frames (its own loss, counted apart)
            skip = (f.seq - self._seq - 1) & 0xFF
            self.upstream_lost += skip
            self._pending_skip += skip
        self._seq = f.seq
        if self.closed:
            return b""
        held = self._release(frame)
        out = self._fault(frame, f)
        if out == frame:
            self._before = frame       # what the receiver saw last before a frame held now
        return held + out

    def _release(self, after: bytes) -> bytes:
        """The held frame's bytes now that ``after`` is known: corrupted if that is unambiguous."""
        h, self._held = self._held, None
        if h is None:
            return b""
        d = P.Decoder()
        tail = bytes(P.MAX_PAYLOAD + P.OVERHEAD)      # no SYNC0: completes any frame still waiting for bytes
        got = [P.encode(g.msg_type, g.seq, g.payload) for g in d.feed(self._before + h.out + after + tail)]
        if got != [b for b in (self._before, after) if b] or d.rejected != 1:
            self.pending.insert(0, h.applied.kind)     # the frame goes intact; the next one takes the fault
            return h.frame
        self.applied.append(h.applied)
        if h.log_at >= 0:
            self.gone.append(h.log_at)
        return h.out

    def _fault(self, frame: bytes, f: P.Frame) -> bytes:
        if f.msg_type != P.TELEMETRY:
            return frame
        t = P.Telemetry.unpack(f.payload)
        if t.mode == P.MODE_IDLE:
            return frame
        if self.keep_log:
            if self._pending_skip:
                self.skipped[len(self.log)] = self._pending_skip
                self._pending_skip = 0
            self.log.append((f.seq, t.tick, t.adc, t.pwm1, t.pwm2, t.aux, t.mode, t.flags))
        if self.eligible is not None and not self.eligible(t):
            return frame
        scheduled = self.schedule.at.get(self.index)
        if scheduled is not None:
            self.pending.append(scheduled)
        kind = self.pending.pop(0) if self.pending else None
        self.index += 1
        if kind is None:
            return frame
        applied = Applied(kind, self.index - 1, f.seq, t.tick)
        if kind in CORRUPTIONS:
            out = self._corrupt(kind, frame)
            if P.SYNC0 in out[1:]:          # ambiguous re-hunt: defer to the next frame
                self.pending.insert(0, kind)
                return frame
            self._held = _Held(frame, out, applied, len(self.log) - 1 if self.keep_log else -1)
            return b""
        if kind == "disconnect":
            self.applied.append(applied)
            self._disconnect()
            return b""
        if kind == "drop":
            out = b""
        elif kind == "dup":
            out = frame + frame
        elif kind == "garbage":
            out = self._garbage(int(self.rng.integers(1, 41))) + frame
        else:                               # fake_header
            fake = bytes((P.SYNC0, P.SYNC1, int(self.rng.integers(0, P.MAX_PAYLOAD + 1))))
            out = self._garbage(3) + fake + self._garbage(int(self.rng.integers(0, 8))) + frame
        self.applied.append(applied)
        if self.keep_log and EFFECT[kind][0]:
            self.gone.append(len(self.log) - 1)
        return out

    def expected(self) -> tuple[int, int]:
        """(lost, rejected) the host must count for the faults applied so far."""
        lost = sum(EFFECT[a.kind][0] for a in self.applied)
        return lost, sum(EFFECT[a.kind][1] for a in self.applied)

    # ------------------------------------------------------------------ forwarding
    def _write(self, fd: int, data: bytes) -> None:
        view = memoryview(data)
        while view and not self.closed:
            try:
                view = view[os.write(fd, view):]
            except BlockingIOError:
                select.select([], [fd], [], 0.05)
            except OSError:
                return

    def _host_unread(self) -> int:
        return struct.unpack("i", fcntl.ioctl(self.slave, termios.FIONREAD, b"\0\0\0\0"))[0]

    def _run(self) -> None:
        while not self._stop.is_set():
            # Forward only as fast as the host reads (as the rig's own terminal does), so the
            # rig never runs further ahead of the host than its watchdog allows.
            full = not self.closed and self._host_unread() > MAX_AHEAD_BYTES
            fds = ([] if full else [self.up]) + ([] if self.closed else [self.master])
            if not fds:
                return
            ready, _, _ = select.select(fds, [], [], 0.0005 if full else 0.05)
            if self.up in ready:
                try:
                    data = os.read(self.up, MAX_AHEAD_BYTES)
                except OSError:
                    return
                for f in self.framer.feed(data):
                    frame = P.encode(f.msg_type, f.seq, f.payload)
                    out = self._process(frame, f)
                    if out and not self.closed:
                        self._write(self.master, out)
            if not self.closed and self.master in ready:
                try:
                    data = os.read(self.master, 4096)
                except OSError:
                    data = b""
                if data:
                    self._write(self.up, data)

    def _disconnect(self) -> None:
        if self.closed:
            return  # never close a descriptor twice: its number may belong to a new file by now
        self.closed = True
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=5)
        if not self.closed:
            self._disconnect()
        try:
            os.close(self.up)
        except OSError:
            pass
