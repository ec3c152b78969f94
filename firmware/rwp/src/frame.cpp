/** @file frame.cpp  @brief Frame encoder, receiver, sequence tracking. */
#include "frame.h"
#include "crc16.h"

#include <string.h>

uint8_t frame_encode(uint8_t *out, uint8_t type, uint8_t seq,
                     const uint8_t *payload, uint8_t len)
{
    if (len > FRAME_MAX_PAYLOAD) {
        return 0;
    }
    out[0] = FRAME_SYNC0;
    out[1] = FRAME_SYNC1;
    out[2] = len;
    out[3] = type;
    out[4] = seq;
    if (len > 0) {
        memcpy(&out[5], payload, len);
    }
    const uint16_t crc = crc16(&out[2], (uint8_t)(len + 3u));
    out[5 + len] = (uint8_t)(crc & 0xFFu);
    out[6 + len] = (uint8_t)(crc >> 8);
    return (uint8_t)(len + FRAME_OVERHEAD);
}

void frame_rx_init(FrameRx *rx)
{
    memset(rx, 0, sizeof(*rx));
}

/** Drop buf[0] (a SYNC0 that led nowhere) and keep the bytes after it. */
static void rx_drop(FrameRx *rx, uint8_t k)
{
    memmove(&rx->buf[0], &rx->buf[k], (size_t)(rx->n - k));
    rx->n = (uint8_t)(rx->n - k);
    rx->owned = rx->owned > k ? (uint8_t)(rx->owned - k) : 0u;
}

static void rx_drop_first(FrameRx *rx)
{
    rx_drop(rx, 1u);
}

/** A failed candidate at buf[0]: counted unless it lies inside an accepted frame. */
static void rx_reject_first(FrameRx *rx)
{
    if (rx->owned == 0) {
        rx->rejected++;
    }
    rx_drop_first(rx);
}

void frame_rx_push(FrameRx *rx, uint8_t byte, FrameHandler handler, void *ctx)
{
    rx->buf[rx->n] = byte;
    rx->n = (uint8_t)(rx->n + 1u);

    // Each pass either needs more bytes (return), consumes a frame, or drops
    // one byte; the buffer never holds more than one maximal frame.
    while (rx->n > 0) {
        if (rx->buf[0] != FRAME_SYNC0) {
            // up to the next SYNC0 in one move (a rescanned frame is up to 54 bytes)
            uint8_t k = 1;
            while (k < rx->n && rx->buf[k] != FRAME_SYNC0) {
                k++;
            }
            rx_drop(rx, k);
            continue;
        }
        if (rx->n < 2) {
            return;
        }
        if (rx->buf[1] != FRAME_SYNC1) {
            rx_drop_first(rx);
            continue;
        }
        if (rx->n < 3) {
            return;
        }
        const uint8_t len = rx->buf[2];
        if (len > FRAME_MAX_PAYLOAD) {
            rx_reject_first(rx);
            continue;
        }
        const uint8_t total = (uint8_t)(len + FRAME_OVERHEAD);
        if (rx->owned > 0 && total <= rx->owned) {  /* wholly inside an accepted frame */
            rx_drop_first(rx);
            continue;
        }
        if (rx->n < total) {
            return;
        }
        const uint16_t want = crc16(&rx->buf[2], (uint8_t)(len + 3u));
        const uint16_t got = (uint16_t)(rx->buf[5 + len] |
                                        (uint16_t)((uint16_t)rx->buf[6 + len] << 8));
        if (want != got) {
            rx_reject_first(rx);
            continue;
        }
        Frame f;
        f.len = len;
        f.type = rx->buf[3];
        f.seq = rx->buf[4];
        memcpy(f.payload, &rx->buf[5], len);
        // Consume the frame's SYNC0 before calling out, so the handler sees a
        // consistent receiver; the rest is rescanned (a frame cut short may
        // have swallowed the next frame's first bytes).
        rx_drop_first(rx);
        rx->owned = (uint8_t)(total - 1u);
        rx->good++;
        if (handler) {
            handler(ctx, &f);
        }
    }
}

void frame_rx_abandon(FrameRx *rx, FrameHandler handler, void *ctx)
{
    if (rx->n == 0) {
        return;
    }
    uint8_t rest[FRAME_MAX_BYTES];
    const uint8_t m = (uint8_t)(rx->n - 1u);
    memcpy(rest, &rx->buf[1], m);
    rx->n = 0;
    if (rx->owned == 0) {
        rx->rejected++;
    }
    rx->owned = rx->owned > 1u ? (uint8_t)(rx->owned - 1u) : 0u;
    for (uint8_t i = 0; i < m; i++) {
        frame_rx_push(rx, rest[i], handler, ctx);
    }
}

void seq_reset(SeqTracker *t)
{
    t->have_ref = 0;
}

SeqResult seq_accept(SeqTracker *t, uint8_t seq)
{
    if (!t->have_ref) {
        t->have_ref = 1;
        t->last = seq;
        return SEQ_FIRST;
    }
    const uint8_t gap = (uint8_t)(seq - t->last);  // mod 256
    if (gap == 0) {
        t->dups++;
        return SEQ_DUP;
    }
    t->last = seq;
    if (gap == 1) {
        return SEQ_NEXT;
    }
    t->lost = (uint16_t)(t->lost + (uint16_t)(gap - 1u));
    return SEQ_GAP;
}
