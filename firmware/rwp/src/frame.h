/**
 * @file frame.h
 * @brief Frame encoder, byte-wise receiver with resync, and sequence
 *        tracking (PROTOCOL.md, "Frame", "Receiver", "Loss").
 *
 * Frame: SYNC0 SYNC1 LEN TYPE SEQ PAYLOAD[LEN] CRC_lo CRC_hi; the CRC covers
 * LEN, TYPE, SEQ, PAYLOAD. Nothing here reads a clock or touches hardware.
 */
#ifndef RWP_FRAME_H
#define RWP_FRAME_H

#include <stdint.h>

#define FRAME_SYNC0 0xA5u
#define FRAME_SYNC1 0x5Au
#define FRAME_MAX_PAYLOAD 48u
#define FRAME_OVERHEAD 7u
#define FRAME_MAX_BYTES (FRAME_MAX_PAYLOAD + FRAME_OVERHEAD)

/** A received (CRC-checked) frame. */
struct Frame {
    uint8_t len;                          /**< payload length, bytes */
    uint8_t type;                         /**< message type */
    uint8_t seq;                          /**< sender's sequence number */
    uint8_t payload[FRAME_MAX_PAYLOAD];
};

/**
 * Encode one frame into `out` (room for FRAME_OVERHEAD + len bytes).
 * @return bytes written, or 0 if len > FRAME_MAX_PAYLOAD.
 */
uint8_t frame_encode(uint8_t *out, uint8_t type, uint8_t seq,
                     const uint8_t *payload, uint8_t len);

/** Called by the receiver for each frame whose CRC is good. */
typedef void (*FrameHandler)(void *ctx, const Frame *frame);

/**
 * Byte-wise receiver. It keeps the bytes of the candidate frame that starts
 * at a SYNC0; when the candidate fails (bad SYNC1, LEN too large, bad CRC) it
 * drops that SYNC0 and rescans the bytes after it, so a bad frame costs at
 * most itself and the next good frame is always found. After a good frame it
 * also rescans the bytes after that frame's SYNC0 (a frame cut short can be
 * completed by the next frame's first bytes and still pass its CRC); a frame
 * found there must end after the accepted one, and a failed attempt there is
 * not counted.
 */
struct FrameRx {
    uint8_t buf[FRAME_MAX_BYTES]; /**< candidate frame, buf[0] == SYNC0 */
    uint8_t n;                    /**< bytes held in buf */
    uint8_t owned;                /**< leading bytes that belong to a frame already accepted */
    uint16_t good;                /**< frames with a good CRC (mod 65536) */
    uint16_t rejected;            /**< bad CRC or LEN > MAX (mod 65536) */
};

void frame_rx_init(FrameRx *rx);

/** Feed one received byte; calls `handler` for each complete good frame. */
void frame_rx_push(FrameRx *rx, uint8_t byte, FrameHandler handler, void *ctx);

/**
 * Give up on the candidate frame held (e.g. after an inter-byte gap: a
 * truncated frame would otherwise hold later frames back until LEN bytes
 * arrived): count it rejected and rescan the bytes after its SYNC0.
 */
void frame_rx_abandon(FrameRx *rx, FrameHandler handler, void *ctx);

/** Result of offering a sequence number to a SeqTracker. */
enum SeqResult { SEQ_FIRST = 0, SEQ_NEXT = 1, SEQ_GAP = 2, SEQ_DUP = 3 };

/**
 * Per-direction sequence bookkeeping: a gap of k counts k lost frames, a
 * repeat of the last accepted SEQ is a duplicate (rejected, dropped).
 */
struct SeqTracker {
    uint8_t last;      /**< last accepted SEQ */
    uint8_t have_ref;  /**< 0 until the first frame after a reset */
    uint16_t lost;     /**< frames lost, summed over gaps (mod 65536) */
    uint16_t dups;     /**< duplicates rejected (mod 65536) */
};

/** Forget the reference (at a handshake); counters are kept. */
void seq_reset(SeqTracker *t);

/** Offer a SEQ; updates counters and, unless SEQ_DUP, the reference. */
SeqResult seq_accept(SeqTracker *t, uint8_t seq);

#endif
