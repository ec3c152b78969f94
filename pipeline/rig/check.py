"""``rwp rig check``: is the rig fit to use? One line per item, pass or fail with the measured value.

Items, in the order they run:

``firmware``, ``protocol``
    The handshake's firmware version (major.minor must be the host's
    :data:`~pipeline.rig.protocol.FIRMWARE_VERSION`) and protocol (must equal
    the host's). Read from the first bytes of ``HELLO_REPLY``, which every
    protocol version shares, so an old rig is named, not just unreadable.
``link``
    Frames lost and rejected while the rig streams idle telemetry for
    ``LINK_S`` of its time; at most ``LINK_MAX_ERROR_FRAC`` of them.
``adc noise``
    The standard deviation of the ADC at rest over the same frames, against
    the fit's expectation: quantisation plus the measured noise of
    ``sensor.noise_counts`` (``sqrt(1/12 + noise^2)`` counts, the measurement
    noise of :func:`pipeline.estimate.models.measurement_variance`); at most
    ``NOISE_FACTOR`` times that.
``motor N direction``, ``motor N relay``
    The rig's tachometer is a pulse input without a direction, so the
    direction is read from the rod: with the rod hanging free, a wheel driven
    by a positive voltage speeds up forwards and its reaction turns the rod
    backwards (theta, hence the ADC code, falls). Each motor gets
    ``+V, -V, +V`` (``STEP``, motors off in between: the relay must switch
    each time the command passes through zero). Direction passes when the
    first step turns the rod the right way by at least ``MIN_SWING_COUNTS``;
    the relay passes when the rod's swing changes sign with every command.
    Both motors backwards points at the pot (or both motors' wiring).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from pipeline.errors import UserError
from pipeline.rig import protocol as P
from pipeline.rig.readout import Readout, live_wait

LINK_S = 10.0               # idle telemetry counted for the link item [s of rig time]
LINK_MAX_ERROR_FRAC = 2e-3  # (lost + rejected) / frames: a clean USB link loses none, but the firmware
                            # skips a frame now and then when an answer fills its TX buffer (the
                            # simavr engine: 0-4 in 10 s idle); a 1 % lossy link is 5 times over
NOISE_FACTOR = 3.0          # measured ADC std over the fit's expectation that still passes
STEP_VOLTS = 8.0            # reaction test voltage [V]: 10-16 counts (deg) of swing on the nominal rig
STEP_MS = 500               # reaction test length [ms]
WATCH_MS = 1000             # the swing's first excursion is looked for this long from the step [ms]
MIN_SWING_COUNTS = 2        # an excursion smaller than this is no answer (noise at rest: ~0.4 count rms)
SETTLE_TIMEOUT_S = 30.0     # rig time to wait for the rod to hang still between steps
STEP_WALL_S = 60.0          # wall time allowed for a step's WATCH_MS of telemetry (a loaded host)
SETTLE_STILL_MS = 1500      # still this long before a step: more than half the swing's period (~2.4 s),
                            # so a slow swing of a count does not pass for rest


@dataclass(frozen=True)
class Item:
    name: str
    ok: bool
    value: str
    hint: str = ""

    def line(self) -> str:
        hint = f" ({self.hint})" if self.hint else ""
        return f"{'PASS' if self.ok else 'FAIL'}  {self.name:<18} {self.value}{hint}"


def probe(link, timeout_s: float = 1.0, attempts: int = 5) -> tuple[tuple[int, int, int], int, bytes]:
    """HELLO and the reply's firmware version, protocol and payload, whatever the protocol."""
    dec = P.Decoder()      # no length table: a reply of another protocol version still arrives
    for _ in range(attempts):
        link.send(P.HELLO)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for f in dec.feed(link._read()):
                if f.msg_type == P.HELLO_REPLY and len(f.payload) >= 4:
                    return tuple(f.payload[:3]), f.payload[3], f.payload
    raise UserError("no HELLO_REPLY from the rig: is it the rig's port, and is the firmware loaded?")


def version_items(fw: tuple[int, int, int], protocol: int) -> list[Item]:
    host = P.FIRMWARE_VERSION
    fw_s = ".".join(map(str, fw))
    return [
        Item("firmware", fw[:2] == host[:2], fw_s, "" if fw[:2] == host[:2] else
             f"host expects {host[0]}.{host[1]}.x: flash firmware/build/rwp.hex"),
        Item("protocol", protocol == P.PROTOCOL_VERSION, f"{protocol} (host {P.PROTOCOL_VERSION})",
             "" if protocol == P.PROTOCOL_VERSION else "host and rig cannot talk: flash the firmware"),
    ]


def expected_noise_counts(noise_counts: float) -> float:
    """The ADC's spread at rest the fit expects: quantisation (1/12) plus measured noise [counts]."""
    return math.sqrt(1 / 12 + noise_counts ** 2)


def link_noise_items(link, hello: P.HelloReply, noise_counts: float, readout: Readout,
                     seconds: float = LINK_S) -> list[Item]:
    # the firmware may skip a telemetry frame while its handshake reply fills the TX buffer
    # (firmware/README.md): start counting a moment after it
    live_wait(link, hello, readout, "hang", timeout_s=0.2)
    link.reset_counts()
    codes = live_wait(link, hello, readout, "hang", timeout_s=seconds)
    frames = len(codes)
    errors = link.lost + link.rejected
    ok_link = frames > 0 and errors <= LINK_MAX_ERROR_FRAC * (frames + link.lost)
    link_item = Item("link", ok_link, f"{frames} frames in {seconds:g} s, {link.lost} lost, "
                     f"{link.rejected} rejected", "" if ok_link else
                     f"more than {LINK_MAX_ERROR_FRAC:.1%} bad: cable, USB hub, or another program on the port")
    std = float(np.std(codes)) if codes else math.nan
    want = expected_noise_counts(noise_counts)
    ok_noise = std <= NOISE_FACTOR * want
    noise_item = Item("adc noise", ok_noise, f"{std:.2f} counts rms at rest (fit expects {want:.2f}, "
                      f"limit {NOISE_FACTOR * want:.2f})", "" if ok_noise else
                      "noisy pot wiper, supply or ground, or the rod was moving")
    return [link_item, noise_item]


def swing(link, hello: P.HelloReply, motor: int, volts: float, readout: Readout,
          virtual: bool) -> tuple[int, float]:
    """One reaction step on the hanging rod: its swing [counts; the peak, signed the way it first went
    past ``MIN_SWING_COUNTS``] and the tachometer's peak [rad/s]."""
    codes = live_wait(link, hello, readout, "hang", until_still=True, timeout_s=SETTLE_TIMEOUT_S,
                      still_ms=SETTLE_STILL_MS)
    if not codes:
        raise UserError("no telemetry from the rig")
    adc0 = codes[-1]
    if virtual:   # the virtual operator lets the rod hang free through the step
        st = link.command(P.SIM_FREE, bytes((1,)))
        if st != P.ACK_OK:
            raise UserError(f"virtual rig refused the operator command: {P.ACK_NAMES.get(st, st)}")
    frames: list[P.Received] = []
    st = link.command(P.STEP, P.pack_step(motor, volts, 0, STEP_MS), sink=frames)
    if st != P.ACK_OK:
        raise UserError(f"rig refused the check's step on motor {motor}: {P.ACK_NAMES.get(st, st)}")
    need = math.ceil(WATCH_MS * hello.rate_hz / 1000)
    adcs: list[int] = []
    aux_peak = 0
    deadline = time.monotonic() + STEP_WALL_S
    while len(adcs) < need and time.monotonic() < deadline:
        for r in frames or link.poll():
            if r.frame.msg_type == P.TELEMETRY:
                t = P.Telemetry.unpack(r.frame.payload)
                adcs.append(t.adc)
                if t.mode == P.MODE_STEP:
                    aux_peak = max(aux_peak, abs(t.aux))
        frames = []
    if len(adcs) < need:
        raise UserError(f"only {len(adcs)} of {need} telemetry frames within {STEP_WALL_S:g} s of the "
                        f"step on motor {motor}: the link is too slow or stalled")
    dev = np.asarray(adcs, dtype=int) - adc0
    if not dev.size:
        return 0, aux_peak / 10.0
    big = np.flatnonzero(np.abs(dev) >= MIN_SWING_COUNTS)
    sign = np.sign(dev[big[0]]) if big.size else np.sign(dev[np.argmax(np.abs(dev))])
    return int(sign * np.max(np.abs(dev) * (np.sign(dev) == sign))), aux_peak / 10.0   # peak, first way


def motor_items(link, hello: P.HelloReply, readout: Readout, virtual: bool,
                volts: float = STEP_VOLTS) -> list[Item]:
    volts = min(volts, hello.v_max)
    items: list[Item] = []
    backwards = []
    for motor in (1, 2):
        cmds = (volts, -volts, volts)
        swings = [swing(link, hello, motor, v, readout, virtual) for v in cmds]
        first, tach = swings[0]
        seen = ", ".join(f"{v:+g} V: {s:+d}" for v, (s, _) in zip(cmds, swings))
        tach_s = f", tach {tach:.0f} rad/s" if hello and tach else ""
        if abs(first) < MIN_SWING_COUNTS:
            items.append(Item(f"motor {motor} direction", False, f"rod swung {first:+d} counts on {volts:+g} V"
                              f"{tach_s}", "no reaction: motor, board or supply dead, or the rod is clamped"))
        else:
            ok = first < 0
            if not ok:
                backwards.append(motor)
            items.append(Item(f"motor {motor} direction", ok, f"rod swung {first:+d} counts on {volts:+g} V"
                              f" (a forward wheel turns it back: expect -){tach_s}",
                              "" if ok else "motor wired backwards: swap its leads"))
        signs = [int(np.sign(s)) if abs(s) >= MIN_SWING_COUNTS else 0 for s, _ in swings]
        follows = all(signs) and all(a == -b for a, b in zip(signs, signs[1:]))
        items.append(Item(f"motor {motor} relay", follows, f"swings {seen} counts",
                          "" if follows else "the swing does not change sign with the command: the "
                          "direction relay does not switch (or the motor did not answer)"))
    if len(backwards) == 2:
        items = [Item(i.name, i.ok, i.value, "both motors backwards: the pot reads backwards, or both "
                      "are wired backwards") if i.name.endswith("direction") else i for i in items]
    return items


def run_check(link, *, noise_counts: float, virtual: bool, say: Callable[[str], None] = print,
              readout: Readout | None = None, link_s: float = LINK_S) -> list[Item]:
    """Every item (those that cannot run, for the protocol or the ADC noise, fail as not run)."""
    readout = readout or Readout(enabled=False)
    fw, protocol, _ = probe(link)
    items = version_items(fw, protocol)
    for it in items:
        say(it.line())
    if protocol != P.PROTOCOL_VERSION:
        rest = [Item(n, False, "not run", "needs the host's protocol")
                for n in ("link", "adc noise", "motor 1 direction", "motor 1 relay", "motor 2 direction",
                          "motor 2 relay")]
        for it in rest:
            say(it.line())
        return items + rest
    hello = link.handshake()
    say("Let the rod hang free and still, wheels clear; the check drives each wheel briefly.")
    for it in link_noise_items(link, hello, noise_counts, readout, link_s):
        items.append(it)
        say(it.line())
    if not items[-1].ok:    # the swing of a few counts cannot be read through that noise
        motors = [Item(f"motor {m} {what}", False, "not run", "the ADC is too noisy to read the rod's swing")
                  for m in (1, 2) for what in ("direction", "relay")]
    else:
        motors = motor_items(link, hello, readout, virtual)
    for it in motors:
        items.append(it)
        say(it.line())
    link.send(P.STOP)
    return items
