/**
 * @file calib.h
 * @brief The calibration record kept in EEPROM (PROTOCOL.md, "Calibration"):
 *        "RWC", version 1, rad_per_count f32, upright_counts f32, CRC-16 of
 *        those 12 bytes, little-endian (14 bytes). Encode/decode only; the
 *        I/O layer reads and writes the EEPROM.
 */
#ifndef RWP_CALIB_H
#define RWP_CALIB_H

#include <stdint.h>

#define CAL_RECORD_BYTES 14u
#define CAL_RECORD_VERSION 1u
#define CAL_RPC_MAX 0.1f   /**< rad/count: at least 63 counts a turn */

/** HELLO_REPLY `cal_source`. */
enum CalSource { CAL_BUILD = 0, CAL_EEPROM = 1, CAL_BAD_RECORD = 2 };

/** 1 when CAL_SET may store these (finite, 0 < rpc <= CAL_RPC_MAX, 0 <= up <= 2^bits - 1). */
uint8_t cal_valid(float rad_per_count, float upright_counts, uint8_t adc_bits);

/** Write the record for these values into `rec` (CAL_RECORD_BYTES). */
void cal_encode(uint8_t *rec, float rad_per_count, float upright_counts);

/**
 * Read a record: CAL_EEPROM with the values, CAL_BUILD for an erased or foreign
 * one (no "RWC"), CAL_BAD_RECORD for a bad version, CRC or value (outputs untouched then).
 */
uint8_t cal_decode(const uint8_t *rec, uint8_t adc_bits, float *rad_per_count, float *upright_counts);

#endif
