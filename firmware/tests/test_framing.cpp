/** @file test_framing.cpp  @brief CRC, encoder, receiver resync, SEQ counting. */
#include "testlib.h"

#include "../rwp/src/crc16.h"
#include "../rwp/src/frame.h"
#include "../rwp/src/messages.h"

#include <cstring>
#include <vector>

namespace {
struct Collected {
    std::vector<Frame> frames;
};

void collect(void *ctx, const Frame *f)
{
    static_cast<Collected *>(ctx)->frames.push_back(*f);
}

std::vector<uint8_t> make_frame(uint8_t type, uint8_t seq, const uint8_t *p, uint8_t len)
{
    uint8_t buf[FRAME_MAX_BYTES];
    const uint8_t n = frame_encode(buf, type, seq, p, len);
    return std::vector<uint8_t>(buf, buf + n);
}

void feed(FrameRx *rx, const std::vector<uint8_t> &bytes, Collected *c)
{
    for (uint8_t b : bytes) frame_rx_push(rx, b, collect, c);
}

std::vector<uint8_t> cat(std::vector<uint8_t> a, const std::vector<uint8_t> &b)
{
    a.insert(a.end(), b.begin(), b.end());
    return a;
}

const uint8_t k_step_payload[LEN_STEP] = {1, 0, 0, 0x40, 0x40, 0x64, 0, 0x10, 0x27, 0, 0};
}  // namespace

TEST(crc_check_value_123456789_is_0x29B1)
{
    const uint8_t s[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    CHECK_EQ(crc16(s, 9), 0x29B1);
    CHECK_EQ(crc16(s, 0), 0xFFFF);
}

TEST(encode_layout_and_crc_little_endian)
{
    const uint8_t p[3] = {0x10, 0x07, 0x00};
    const std::vector<uint8_t> f = make_frame(MSG_ACK, 5, p, 3);
    CHECK_EQ(f.size(), 10u);
    CHECK_EQ(f[0], 0xA5);
    CHECK_EQ(f[1], 0x5A);
    CHECK_EQ(f[2], 3);
    CHECK_EQ(f[3], 0x80);
    CHECK_EQ(f[4], 5);
    const uint16_t crc = crc16(&f[2], 6);
    CHECK_EQ(f[8], crc & 0xFF);
    CHECK_EQ(f[9], crc >> 8);
    uint8_t big[FRAME_MAX_PAYLOAD + 1] = {0};
    uint8_t out[FRAME_MAX_BYTES + 1];
    CHECK_EQ(frame_encode(out, 1, 0, big, FRAME_MAX_PAYLOAD + 1), 0);
}

TEST(receiver_roundtrip_all_lengths)
{
    for (unsigned len = 0; len <= FRAME_MAX_PAYLOAD; len++) {
        uint8_t p[FRAME_MAX_PAYLOAD];
        for (unsigned k = 0; k < len; k++) p[k] = (uint8_t)(0xA5 ^ (k * 7u));  // sync bytes inside
        FrameRx rx;
        frame_rx_init(&rx);
        Collected c;
        feed(&rx, make_frame(0x42, (uint8_t)len, p, (uint8_t)len), &c);
        CHECK_EQ(c.frames.size(), 1u);
        if (c.frames.size() == 1) {
            CHECK_EQ(c.frames[0].len, len);
            CHECK_EQ(c.frames[0].seq, len);
            CHECK(std::memcmp(c.frames[0].payload, p, len) == 0);
        }
        CHECK_EQ(rx.rejected, 0);
    }
}

TEST(resync_after_garbage)
{
    std::vector<uint8_t> g = {0x00, 0xFF, 0xA5, 0x00, 0xA5, 0xA5, 0x5A};  // ends inside a fake header
    g.push_back(60);  // LEN > MAX: the fake header is rejected
    const std::vector<uint8_t> good = make_frame(MSG_STEP, 9, k_step_payload, LEN_STEP);
    FrameRx rx;
    frame_rx_init(&rx);
    Collected c;
    feed(&rx, cat(g, good), &c);
    CHECK_EQ(c.frames.size(), 1u);
    if (!c.frames.empty()) CHECK_EQ(c.frames[0].type, MSG_STEP);
    CHECK_EQ(rx.rejected, 1);
}

TEST(truncated_frame_costs_only_itself)
{
    const std::vector<uint8_t> a = make_frame(MSG_STEP, 1, k_step_payload, LEN_STEP);
    const std::vector<uint8_t> b = make_frame(MSG_HEARTBEAT, 2, 0, 0);
    for (size_t cut = 1; cut < a.size(); cut++) {
        std::vector<uint8_t> s(a.begin(), a.begin() + (long)cut);
        for (int k = 0; k < 8; k++) s = cat(s, b);
        FrameRx rx;
        frame_rx_init(&rx);
        Collected c;
        feed(&rx, s, &c);
        // The truncated frame swallows following bytes until its CRC fails;
        // the rescan from after its SYNC0 then finds every later frame.
        CHECK_EQ(c.frames.size(), 8u);
        for (const Frame &f : c.frames) CHECK_EQ(f.type, MSG_HEARTBEAT);
    }
}

TEST(frame_cut_by_one_byte_and_completed_by_the_next_sync_costs_only_itself)
{
    // A frame missing its last byte is completed by the next frame's SYNC0;
    // when its CRC's high byte is 0xA5 it passes (1 frame in 256), and the
    // next frame must still be found in the bytes after the accepted SYNC0.
    uint8_t seq = 0;
    std::vector<uint8_t> a;
    for (unsigned s = 0; s < 256; s++) {
        a = make_frame(MSG_STEP, (uint8_t)s, k_step_payload, LEN_STEP);
        if (a.back() == FRAME_SYNC0) {
            seq = (uint8_t)s;
            break;
        }
    }
    CHECK_EQ(a.back(), FRAME_SYNC0);
    a.pop_back();
    const std::vector<uint8_t> b = make_frame(MSG_STOP, (uint8_t)(seq + 1u), 0, 0);
    FrameRx rx;
    frame_rx_init(&rx);
    Collected c;
    feed(&rx, cat(a, b), &c);
    CHECK_EQ(c.frames.size(), 2u);
    if (c.frames.size() == 2u) CHECK_EQ(c.frames[1].type, MSG_STOP);
    CHECK_EQ(rx.rejected, 0);
}

TEST(truncated_frame_abandoned_after_silence)
{
    // Without more traffic a truncated header would hold the next frame
    // back; frame_rx_abandon (called by the rig after an inter-byte gap)
    // rescans what is held.
    const std::vector<uint8_t> a = make_frame(MSG_STEP, 1, k_step_payload, LEN_STEP);
    const std::vector<uint8_t> b = make_frame(MSG_STOP, 2, 0, 0);
    std::vector<uint8_t> s(a.begin(), a.begin() + 6);
    FrameRx rx;
    frame_rx_init(&rx);
    Collected c;
    feed(&rx, cat(s, b), &c);
    CHECK_EQ(c.frames.size(), 0u);
    frame_rx_abandon(&rx, collect, &c);
    CHECK_EQ(c.frames.size(), 1u);
    if (!c.frames.empty()) CHECK_EQ(c.frames[0].type, MSG_STOP);
    CHECK_EQ(rx.rejected, 1);
    CHECK_EQ(rx.n, 0);
    frame_rx_abandon(&rx, collect, &c);  // nothing held: no-op
    CHECK_EQ(rx.rejected, 1);
}

TEST(every_single_bit_flip_is_rejected_next_frame_found)
{
    const std::vector<uint8_t> a = make_frame(MSG_STEP, 1, k_step_payload, LEN_STEP);
    const std::vector<uint8_t> b = make_frame(MSG_STOP, 2, 0, 0);
    for (size_t byte = 0; byte < a.size(); byte++) {
        for (int bit = 0; bit < 8; bit++) {
            std::vector<uint8_t> bad = a;
            bad[byte] = (uint8_t)(bad[byte] ^ (1u << bit));
            FrameRx rx;
            frame_rx_init(&rx);
            Collected c;
            std::vector<uint8_t> s = bad;
            for (int k = 0; k < 8; k++) s = cat(s, b);  // > MAX_PAYLOAD bytes follow
            feed(&rx, s, &c);
            // Never a corrupted STEP, and every following frame is found
            // (a flipped LEN only delays the verdict until LEN bytes came).
            int steps = 0, stops = 0;
            for (const Frame &f : c.frames) {
                if (f.type == MSG_STEP) steps++;
                if (f.type == MSG_STOP) stops++;
            }
            CHECK_EQ(steps, 0);
            CHECK_EQ(stops, 8);
        }
    }
}

TEST(back_to_back_frames_and_split_delivery)
{
    std::vector<uint8_t> s;
    for (uint8_t k = 0; k < 20; k++) s = cat(s, make_frame(MSG_HEARTBEAT, k, 0, 0));
    FrameRx rx;
    frame_rx_init(&rx);
    Collected c;
    feed(&rx, s, &c);
    CHECK_EQ(c.frames.size(), 20u);
    CHECK_EQ(rx.good, 20);
    CHECK_EQ(rx.rejected, 0);
}

TEST(seq_loss_and_duplicate_counting)
{
    SeqTracker t;
    std::memset(&t, 0, sizeof t);
    CHECK_EQ(seq_accept(&t, 250), SEQ_FIRST);
    CHECK_EQ(seq_accept(&t, 251), SEQ_NEXT);
    CHECK_EQ(seq_accept(&t, 251), SEQ_DUP);
    CHECK_EQ(t.dups, 1);
    CHECK_EQ(seq_accept(&t, 255), SEQ_GAP);  // 252..254 lost
    CHECK_EQ(t.lost, 3);
    CHECK_EQ(seq_accept(&t, 0), SEQ_NEXT);   // wraps mod 256
    CHECK_EQ(seq_accept(&t, 2), SEQ_GAP);
    CHECK_EQ(t.lost, 4);
    seq_reset(&t);
    CHECK_EQ(seq_accept(&t, 2), SEQ_FIRST);  // handshake: not a duplicate
    CHECK_EQ(t.dups, 1);
}
