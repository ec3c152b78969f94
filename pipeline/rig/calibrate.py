"""``rwp rig calibrate``: the pot's upright code from gravity, checked at a second known angle, stored in the rig.

1. The rod hangs at rest: gravity puts it at theta = +-pi, so its code (the
   centre of the ADC's readings, :func:`code_centre`) is the hanging code, to
   within friction's dead band; the centre of its free swing down from the
   level (step 3, :func:`swing_centre`) removes that.
2. Upright is half a turn away: ``pi / rad_per_count`` counts, the pot's
   counts per turn over two. Which way (the pot is multi-turn) is decided by
3. a second known angle: the rod held horizontal against a level at
   ``level_deg`` (default +90 deg from upright). Its code must lie
   ``level_deg / deg_per_count`` from the upright code within the level's and
   the ADC's tolerance, which checks the scale too; a scale that fails is
   refused, not stored.
4. The result goes to the rig's EEPROM (``CAL_SET``, protocol v3); the host
   reads it back from the next handshake, so the rig holds the only copy and
   every capture's sidecar records it.

With sensor noise the readings dither across codes, and the centre is found
to a fraction of a count by a maximum-likelihood fit of a Gaussian before the
ADC's floor (:func:`code_centre`); without noise one code is all there is and
the centre is known to +-0.5 count (said so).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from pipeline.errors import UserError
from pipeline.rig import calrecord
from pipeline.rig import protocol as P

LEVEL_TOL_DEG = 1.0       # a spirit level and a hand: the horizontal is good to about 1 deg
HANG_S = 2.0              # readings averaged at each position [s of rig time]
SETTLE_TIMEOUT_S = 60.0   # rig time to wait for the rod to come to rest
SWING_TIMEOUT_S = 90.0    # rig time to record the swing down from the level to rest
STILL_MS = 1500           # still this long counts as rest: longer than a slow swing lingers at its
                          # turning point within a count (about 0.7 s at 5 counts, period 2.4 s)


@dataclass(frozen=True)
class Centre:
    """Where the ADC's input sits [counts, the code's centre = the integer], and how well known."""

    counts: float
    stderr: float
    noise_counts: float   # the fitted Gaussian noise (0 when one code only)
    n: int


def code_centre(codes: Sequence[int]) -> Centre:
    """Maximum-likelihood centre of readings ``floor(x + 0.5 + noise)`` of a constant input ``x``.

    One code ``k`` only: ``x`` in ``[k - 0.5, k + 0.5)``, returned as ``k`` with the uniform
    distribution's standard deviation (0.29 count). Otherwise ``x`` and the noise's sigma by
    maximum likelihood over the code histogram (scipy), stderr from the Hessian.
    """
    from scipy.optimize import minimize
    from scipy.stats import norm

    c = np.asarray(codes, dtype=int)
    if c.size == 0:
        raise UserError("no ADC readings (is the rig streaming telemetry?)")
    ks, ns = np.unique(c, return_counts=True)
    if ks.size == 1:
        return Centre(float(ks[0]), 1 / math.sqrt(12), 0.0, int(c.size))

    def nll(v: np.ndarray) -> float:
        x, s = v[0], math.exp(v[1])
        p = norm.cdf((ks + 0.5 - x) / s) - norm.cdf((ks - 0.5 - x) / s)
        return -float(np.sum(ns * np.log(np.maximum(p, 1e-300))))

    x0 = np.array([c.mean(), math.log(max(c.std(), 0.1))])
    res = minimize(nll, x0, method="Nelder-Mead", options={"xatol": 1e-5, "fatol": 1e-8})
    x, s = float(res.x[0]), math.exp(res.x[1])
    h = 1e-3   # curvature in x by central differences: stderr = 1/sqrt(d2 nll / dx2)
    d2 = (nll(res.x + [h, 0]) - 2 * nll(res.x) + nll(res.x - [h, 0])) / h ** 2
    se = 1 / math.sqrt(d2) if d2 > 0 else math.inf
    return Centre(x, se, s, int(c.size))


def swing_centre(codes: Sequence[int], guess: float, hysteresis: float = 1.5,
                 min_amplitude: float = 4.0) -> Centre | None:
    """The centre of a rod's free swing down to rest: the hanging code, free of friction's dead band.

    Coulomb friction stops a pendulum anywhere within ``+-Cc / G`` of true hanging (about
    3 counts on the nominal rig), so the rest code alone is off by up to that. The swing is
    not: with Coulomb friction the turning points ``e_i`` (about the centre, alternating in
    sign) shrink by the same step each half swing, so ``(e_i + 2 e_(i+1) + e_(i+2)) / 4`` is the
    centre for every ``i``; viscous decay leaves an error that alternates in sign with ``i``
    and cancels in the mean over an even number of them. Turning points are the largest
    excursions between crossings of ``guess +- hysteresis``; the first (the release) and
    those under ``min_amplitude`` counts (the quantised tail) are left out; three passes
    re-centre on the estimate. None when fewer than four turning points remain.
    """
    x = np.asarray(codes, dtype=float)
    c0 = float(guess)
    for _ in range(3):
        ext: list[float] = []
        sign, cur = 0, None
        for v in x - c0:
            s = 1 if v > hysteresis else -1 if v < -hysteresis else 0
            if s and s != sign:
                if cur is not None:
                    ext.append(cur)
                sign, cur = s, v
            elif s and cur is not None and abs(v) > abs(cur):
                cur = v
        if cur is not None:
            ext.append(cur)
        e = np.array(ext[1:])
        e = e[np.abs(e) >= min_amplitude]
        if e.size < 4:
            return None
        m = (e[:-2] + 2 * e[1:-1] + e[2:]) / 4
        if m.size % 2:
            m = m[1:]
        c0 += float(m.mean())
    # each estimate's error is the turning points' quantisation (a uniform +-0.5 count, weights
    # 1/4, 1/2, 1/4): sqrt(6)/4 * 0.29 per estimate, neighbours share points, so no better than
    # that over sqrt(n/2)
    se = math.sqrt(6) / 4 / math.sqrt(12) / math.sqrt(max(m.size / 2, 1))
    return Centre(c0, se, 0.0, int(m.size))


@dataclass(frozen=True)
class Calibration:
    """The result: the values to store and how they were checked."""

    rad_per_count: float
    upright_counts: float
    upright_stderr: float
    hanging: Centre
    level: Centre
    level_deg: float
    level_residual_counts: float     # measured minus expected code at the level [counts]
    level_tol_counts: float
    counts_per_turn_measured: float  # the scale the two positions imply
    side: int                        # +1: hanging at theta = +pi (code above upright), -1: at -pi
    rest: Centre | None = None       # the rest code, when the hanging code is the swing's centre

    def lines(self) -> list[str]:
        cpt = 2 * math.pi / self.rad_per_count
        how = (f"centre of the swing, {self.hanging.n} turning-point estimates"
               if self.rest is not None else
               f"at rest, {self.hanging.n} readings, noise {self.hanging.noise_counts:.2f} counts")
        rest = ([f"at rest the rod read {self.rest.counts:.2f} ({self.rest.counts - self.hanging.counts:+.2f} "
                 f"counts: friction holds it off true hanging)"] if self.rest is not None else [])
        return [
            f"hanging code {self.hanging.counts:.2f} +- {self.hanging.stderr:.2f} counts ({how})",
            *rest,
            f"upright code {self.upright_counts:.2f} +- {self.upright_stderr:.2f} counts "
            f"(half a turn {'below' if self.side > 0 else 'above'} at {cpt:.1f} counts/turn)",
            f"level at {self.level_deg:+g} deg: code {self.level.counts:.2f}, "
            f"{self.level_residual_counts:+.2f} counts from expected (tolerance +-{self.level_tol_counts:.1f}); "
            f"scale {self.counts_per_turn_measured:.1f} counts/turn measured",
        ]


def solve(hanging: Centre, level: Centre, rad_per_count: float, level_deg: float = 90.0,
          adc_bits: int = 10, level_tol_deg: float = LEVEL_TOL_DEG, rest: Centre | None = None) -> Calibration:
    """Upright code from the hanging code and the pot's scale; the side and the scale from the level.

    Raises :class:`UserError` when neither side puts the level where it should be (a wrong
    counts-per-turn, a pot reading backwards, or the rod held on the other side).
    """
    if not 0 < abs(level_deg) < 180:
        raise UserError(f"--level-deg {level_deg:g}: the second angle must lie strictly between "
                        f"-180 and 180 deg, not at upright or hanging")
    half = math.pi / rad_per_count
    per_deg = 1 / math.degrees(rad_per_count)
    tol = level_tol_deg * per_deg + 3 * math.hypot(hanging.stderr, level.stderr) + 0.5
    top = (1 << adc_bits) - 1
    best = None
    for side in (+1, -1):
        up = hanging.counts - side * half
        resid = level.counts - (up + level_deg * per_deg)
        if 0 <= up <= top and (best is None or abs(resid) < abs(best[2])):
            best = (side, up, resid)
    if best is None:
        raise UserError(f"hanging code {hanging.counts:.1f}: upright half a turn ({half:.1f} counts) away "
                        f"falls off the ADC's range 0..{top} on both sides; check --counts-per-turn")
    side, up, resid = best
    hang_deg = 180.0 * side
    cpt = 360.0 * (level.counts - hanging.counts) / (level_deg - hang_deg)
    cal = Calibration(rad_per_count=rad_per_count, upright_counts=up,
                      upright_stderr=hanging.stderr, hanging=hanging, level=level, level_deg=level_deg,
                      level_residual_counts=resid, level_tol_counts=tol, counts_per_turn_measured=cpt,
                      side=side, rest=rest)
    if abs(resid) > tol:
        mirrored = level.counts - (up - level_deg * per_deg)
        why = ("the pot reads backwards, or the rod was held on the other side"
               if abs(mirrored) <= tol else
               f"the scale is off: {cpt:.1f} counts/turn measured, {2 * math.pi / rad_per_count:.1f} "
               f"assumed (check --counts-per-turn, the pot's turns)")
        raise UserError(f"level check failed: code {level.counts:.1f} at {level_deg:+g} deg is "
                        f"{resid:+.1f} counts from the expected {up + level_deg * per_deg:.1f} "
                        f"(tolerance +-{tol:.1f}): {why}; nothing stored")
    if not calrecord.valid(rad_per_count, up, adc_bits):
        raise UserError(f"calibration rad_per_count {rad_per_count:g}, upright {up:g} outside what the "
                        f"firmware accepts; nothing stored")
    return cal


def store(link, cal: Calibration) -> P.HelloReply:
    """CAL_SET, then a fresh handshake that must report the stored values from EEPROM."""
    status = link.command(P.CAL_SET, P.pack_cal_set(cal.rad_per_count, cal.upright_counts))
    if status != P.ACK_OK:
        raise UserError(f"rig refused the calibration: {P.ACK_NAMES.get(status, status)}"
                        + (" (a mode is running)" if status == P.ACK_BUSY else ""))
    hello = link.handshake()
    want = P.unpack(P.CAL_SET, P.pack_cal_set(cal.rad_per_count, cal.upright_counts))  # as float32
    if hello.cal_source != P.CAL_EEPROM or (hello.rad_per_count, hello.upright_counts) != want:
        raise UserError(f"rig acknowledged the calibration but reports {hello.rad_per_count:g} rad/count, "
                        f"upright {hello.upright_counts:g} from {P.CAL_SOURCES.get(hello.cal_source)}")
    return hello


def clear(link) -> P.HelloReply:
    status = link.command(P.CAL_CLEAR)
    if status != P.ACK_OK:
        raise UserError(f"rig refused CAL_CLEAR: {P.ACK_NAMES.get(status, status)}")
    return link.handshake()


def measure(link, hello: P.HelloReply, readout, state: str, *, target_deg: float | None = None,
            hold_s: float = HANG_S) -> Centre:
    """Wait until the rod is still (readout on), then take ``hold_s`` of readings."""
    from pipeline.rig.readout import live_wait

    codes = live_wait(link, hello, readout, state, until_still=True, timeout_s=SETTLE_TIMEOUT_S,
                      target_deg=target_deg, still_ms=STILL_MS)
    from pipeline.rig.readout import Stillness

    st = Stillness(hello.rate_hz, STILL_MS)
    for c in codes:
        st.push(c)
    if not st.still:
        raise UserError(f"the rod did not come to rest within {SETTLE_TIMEOUT_S:g} s; nothing stored")
    codes = live_wait(link, hello, readout, state, timeout_s=hold_s, target_deg=target_deg)
    if max(codes) - min(codes) > 3:
        raise UserError(f"the rod moved while it was measured (codes {min(codes)}..{max(codes)}); "
                        f"nothing stored")
    return code_centre(codes)


def calibrate(link, hello: P.HelloReply, *, counts_per_turn: float | None = None, level_deg: float = 90.0,
              virtual: bool = False, prompt: Callable[[str], None] | None = None,
              say: Callable[[str], None] = print, readout=None) -> Calibration:
    """Guide the operator through the two positions and solve; does not store (see :func:`store`)."""
    from pipeline.rig.readout import Readout

    readout = readout or Readout(enabled=False)
    rpc = hello.rad_per_count if counts_per_turn is None else 2 * math.pi / counts_per_turn
    if not (rpc > 0 and math.isfinite(rpc)):
        raise UserError(f"--counts-per-turn {counts_per_turn}: must be a positive number")
    say("Let the rod hang at rest, free (do not touch it).")
    if prompt is not None:
        prompt("Press Enter when it hangs still (Ctrl-C to cancel) ")
    hanging = measure(link, hello, readout, "hang")
    say(f"Hold the rod horizontal against a level, at {level_deg:+g} deg from upright, still.")
    if virtual:
        st = link.command(P.SIM_OPERATOR, P.pack_sim_operator(level_deg, 0.0, 0))  # held true, level
        if st != P.ACK_OK:
            raise UserError(f"virtual rig refused the operator command: {P.ACK_NAMES.get(st, st)}")
    elif prompt is not None:
        prompt("Press Enter when it is held level (Ctrl-C to cancel) ")
    try:
        level = measure(link, hello, readout, "hold", target_deg=level_deg)
    finally:
        if virtual:
            link.command(P.SIM_FREE, bytes((0,)))   # the virtual operator lets go
    say("Let go of the rod (do not push it): its swing down to rest centres the hanging code.")
    if not virtual and prompt is not None:
        prompt("Press Enter as you let go ")
    from pipeline.rig.readout import live_wait

    swing = live_wait(link, hello, readout, "hang", until_still=True, timeout_s=SWING_TIMEOUT_S,
                      still_ms=STILL_MS)
    centre = swing_centre(swing, hanging.counts)
    if centre is None:
        say("warning: no free swing seen (fewer than four turning points): the hanging code is the "
            "rest code, which friction may hold a few counts off")
        return solve(hanging, level, rpc, level_deg, hello.adc_bits)
    return solve(centre, level, rpc, level_deg, hello.adc_bits, rest=hanging)

