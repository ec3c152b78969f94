"""The calibration record the firmware keeps in EEPROM (``firmware/PROTOCOL.md``, Calibration).

14 bytes at EEPROM address 0: ``"RWC"``, record version 1, ``rad_per_count f32``,
``upright_counts f32``, CRC-16/CCITT-FALSE (the frame CRC) of the first 12 bytes,
little-endian. An erased EEPROM (0xFF), another magic or version, a CRC failure
or a value outside the firmware's bounds leaves the build's defaults in force.
The firmware's copy is ``firmware/rwp/src/calib.cpp``; both are checked against
the same bytes in the tests.
"""

from __future__ import annotations

import math
import struct

from pipeline.rig import protocol as P

MAGIC = b"RWC"
VERSION = 1
SIZE = 14
RAD_PER_COUNT_MAX = 0.1   # rad/count: at least 63 counts a turn (rig_config.h RIG_CAL_RPC_MAX)


def valid(rad_per_count: float, upright_counts: float, adc_bits: int = 10) -> bool:
    """The bounds the firmware enforces on CAL_SET and on a stored record."""
    return (math.isfinite(rad_per_count) and math.isfinite(upright_counts)
            and 0.0 < rad_per_count <= RAD_PER_COUNT_MAX and 0.0 <= upright_counts <= (1 << adc_bits) - 1)


def encode(rad_per_count: float, upright_counts: float) -> bytes:
    body = MAGIC + bytes((VERSION,)) + struct.pack("<ff", rad_per_count, upright_counts)
    return body + struct.pack("<H", P.crc16(body))


def decode(rec: bytes, adc_bits: int = 10) -> tuple[int, float, float]:
    """``(cal_source, rad_per_count, upright_counts)``; values are NaN unless the source is EEPROM.

    ``CAL_BUILD`` for an erased or foreign record (no RWC magic), ``CAL_BAD_RECORD`` for an
    RWC record whose version, CRC or values fail.
    """
    rec = bytes(rec[:SIZE])
    if len(rec) < SIZE or rec[:3] != MAGIC:
        return P.CAL_BUILD, math.nan, math.nan
    if rec[3] != VERSION or P.crc16(rec[:12]) != struct.unpack("<H", rec[12:14])[0]:
        return P.CAL_BAD_RECORD, math.nan, math.nan
    rpc, up = struct.unpack("<ff", rec[4:12])
    if not valid(rpc, up, adc_bits):
        return P.CAL_BAD_RECORD, math.nan, math.nan
    return P.CAL_EEPROM, rpc, up
