/**
 * @file crc16.h
 * @brief CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no
 *        final xor), the frame check of PROTOCOL.md. Check value:
 *        crc16("123456789") == 0x29B1.
 */
#ifndef RWP_CRC16_H
#define RWP_CRC16_H

#include <stdint.h>

#define CRC16_INIT 0xFFFFu

/** Fold one byte into a running CRC. */
uint16_t crc16_update(uint16_t crc, uint8_t byte);

/** CRC of `len` bytes, starting from CRC16_INIT. */
uint16_t crc16(const uint8_t *data, uint8_t len);

#endif
