/**
 * @file test_golden.cpp
 * @brief Decode every frame of golden_frames.json (written by gen_golden.py,
 *        an independent Python encoder), compare the fields, re-encode it
 *        byte-identically; run every byte stream through FrameRx+SeqTracker.
 *        The file is argv[1] of the test runner.
 */
#include "../rwp/src/calib.h"
#include "testlib.h"
#include "minijson.h"

#include "../rwp/src/crc16.h"
#include "../rwp/src/frame.h"
#include "../rwp/src/messages.h"

#include <cstring>
#include <string>
#include <vector>

namespace {
std::vector<uint8_t> unhex(const std::string &h)
{
    std::vector<uint8_t> out;
    for (size_t i = 0; i + 1 < h.size(); i += 2) out.push_back((uint8_t)std::stoul(h.substr(i, 2), 0, 16));
    return out;
}

bool load(Json *j)
{
    if (g_test_argc < 2) {
        test_fail(__FILE__, __LINE__, "usage: run_tests golden_frames.json vectors.json");
        return false;
    }
    std::string err;
    if (!json_load(g_test_argv[1], j, &err)) {
        test_fail(__FILE__, __LINE__, err.c_str());
        return false;
    }
    return true;
}

void collect(void *ctx, const Frame *f) { static_cast<std::vector<Frame> *>(ctx)->push_back(*f); }

float F(const Json &f, const char *k) { return (float)f[k].num; }
long long I(const Json &f, const char *k) { return (long long)f[k].num; }

/** Decode payload by type, check fields, re-pack; returns the re-packed payload. */
std::vector<uint8_t> check_and_repack(const Frame &fr, const Json &f)
{
    uint8_t p[FRAME_MAX_PAYLOAD];
    uint8_t n = 0;
    switch (fr.type) {
    case MSG_HELLO: case MSG_HEARTBEAT: case MSG_STOP: case MSG_CAL_CLEAR:
        CHECK_EQ(fr.len, 0);
        break;
    case MSG_CAL_SET: {
        MsgCalSet m;
        CHECK(unpack_cal_set(fr.payload, fr.len, &m));
        CHECK(m.rad_per_count == F(f, "rad_per_count"));
        CHECK(m.upright_counts == F(f, "upright_counts"));
        n = pack_cal_set(p, &m);
        break;
    }
    case MSG_DROP: {
        MsgDrop m;
        CHECK(unpack_drop(fr.payload, fr.len, &m));
        CHECK_EQ(m.duration_ms, I(f, "duration_ms"));
        n = pack_drop(p, &m);
        break;
    }
    case MSG_STEP: {
        MsgStep m;
        CHECK(unpack_step(fr.payload, fr.len, &m));
        CHECK_EQ(m.motor, I(f, "motor"));
        CHECK(m.volts == F(f, "volts"));
        CHECK_EQ(m.pre_ms, I(f, "pre_ms"));
        CHECK_EQ(m.duration_ms, I(f, "duration_ms"));
        n = pack_step(p, &m);
        break;
    }
    case MSG_TRIAL: {
        MsgTrial m;
        CHECK(unpack_trial(fr.payload, fr.len, &m));
        CHECK_EQ(m.law, I(f, "law"));
        CHECK_EQ(m.allocation, I(f, "allocation"));
        CHECK(m.weight == F(f, "weight"));
        CHECK(m.g[0] == F(f, "g0"));
        CHECK(m.g[1] == F(f, "g1"));
        CHECK(m.g[2] == F(f, "g2"));
        CHECK(m.g[3] == F(f, "g3"));
        CHECK_EQ(m.duration_ms, I(f, "duration_ms"));
        CHECK(m.window_deg == F(f, "window_deg"));
        CHECK_EQ(m.estimator, I(f, "estimator"));
        CHECK_EQ(m.est_flags, I(f, "est_flags"));
        CHECK(m.K[0] == F(f, "k0"));
        CHECK(m.K[1] == F(f, "k1"));
        CHECK(m.K[2] == F(f, "k2"));
        CHECK(m.lp_a == F(f, "lp_a"));
        n = pack_trial(p, &m);
        break;
    }
    case MSG_ACK: {
        MsgAck m;
        CHECK(unpack_ack(fr.payload, fr.len, &m));
        CHECK_EQ(m.of_type, I(f, "of_type"));
        CHECK_EQ(m.of_seq, I(f, "of_seq"));
        CHECK_EQ(m.status, I(f, "status"));
        n = pack_ack(p, &m);
        break;
    }
    case MSG_HELLO_REPLY: {
        MsgHelloReply m;
        CHECK(unpack_hello_reply(fr.payload, fr.len, &m));
        CHECK_EQ(m.fw_major, I(f, "fw_major"));
        CHECK_EQ(m.fw_minor, I(f, "fw_minor"));
        CHECK_EQ(m.fw_patch, I(f, "fw_patch"));
        CHECK_EQ(m.protocol, I(f, "protocol"));
        CHECK(std::string(m.rig_id, strnlen(m.rig_id, 8)) == f["rig_id"].str);
        CHECK_EQ(m.rate_hz, I(f, "rate_hz"));
        CHECK_EQ(m.adc_bits, I(f, "adc_bits"));
        CHECK(m.rad_per_count == F(f, "rad_per_count"));
        CHECK(m.upright_counts == F(f, "upright_counts"));
        CHECK(m.v_max == F(f, "v_max"));
        CHECK(m.window_max_deg == F(f, "window_max_deg"));
        CHECK_EQ(m.watchdog_ms, I(f, "watchdog_ms"));
        CHECK_EQ(m.cal_source, I(f, "cal_source"));
        n = pack_hello_reply(p, &m);
        break;
    }
    case MSG_TELEMETRY: {
        MsgTelemetry m;
        CHECK(unpack_telemetry(fr.payload, fr.len, &m));
        CHECK_EQ(m.tick, I(f, "tick"));
        CHECK_EQ(m.adc, I(f, "adc"));
        CHECK_EQ(m.pwm1, I(f, "pwm1"));
        CHECK_EQ(m.pwm2, I(f, "pwm2"));
        CHECK_EQ(m.aux, I(f, "aux"));
        CHECK_EQ(m.mode, I(f, "mode"));
        CHECK_EQ(m.flags, I(f, "flags"));
        n = pack_telemetry(p, &m);
        break;
    }
    case MSG_EVENT: {
        MsgEvent m;
        CHECK(unpack_event(fr.payload, fr.len, &m));
        CHECK_EQ(m.code, I(f, "code"));
        CHECK_EQ(m.tick, I(f, "tick"));
        n = pack_event(p, &m);
        break;
    }
    default:
        test_fail(__FILE__, __LINE__, "unknown type in golden file");
    }
    return std::vector<uint8_t>(p, p + n);
}
}  // namespace

TEST(golden_crc_check_value)
{
    Json j;
    if (!load(&j)) return;
    const std::string s = j["crc_check"]["ascii"].str;
    CHECK_EQ(crc16((const uint8_t *)s.data(), (uint8_t)s.size()), (long long)j["crc_check"]["crc"].num);
}

TEST(golden_frames_decode_and_reencode_byte_identically)
{
    Json j;
    if (!load(&j)) return;
    const Json &frames = j["frames"];
    CHECK(frames.size() >= 10);
    for (size_t i = 0; i < frames.size(); i++) {
        const Json &g = frames[i];
        const std::vector<uint8_t> bytes = unhex(g["hex"].str);
        FrameRx rx;
        frame_rx_init(&rx);
        std::vector<Frame> got;
        for (uint8_t b : bytes) frame_rx_push(&rx, b, collect, &got);
        CHECK_EQ(got.size(), 1u);
        if (got.size() != 1) continue;
        const Frame &fr = got[0];
        CHECK_EQ(fr.type, I(g, "type"));
        CHECK_EQ(fr.seq, I(g, "seq"));
        CHECK_EQ(fr.len, I(g, "len"));
        const std::vector<uint8_t> payload = check_and_repack(fr, g["fields"]);
        uint8_t out[FRAME_MAX_BYTES];
        const uint8_t n = frame_encode(out, fr.type, fr.seq, payload.data(), (uint8_t)payload.size());
        CHECK(std::vector<uint8_t>(out, out + n) == bytes);
    }
}

namespace {
struct StreamState {
    SeqTracker seq;
    std::vector<Frame> accepted;
};
void on_stream_frame(void *ctx, const Frame *f)
{
    StreamState *s = static_cast<StreamState *>(ctx);
    if (f->type == MSG_HELLO) seq_reset(&s->seq);
    if (seq_accept(&s->seq, f->seq) != SEQ_DUP) s->accepted.push_back(*f);
}
}  // namespace

TEST(golden_calibration_records_encode_and_decode)
{
    Json j;
    if (!load(&j)) return;
    const Json &recs = j["cal_records"];
    CHECK(recs.size() >= 1);
    for (size_t i = 0; i < recs.size(); i++) {
        const std::vector<uint8_t> want = unhex(recs[i]["hex"].str);
        CHECK_EQ(want.size(), CAL_RECORD_BYTES);
        uint8_t rec[CAL_RECORD_BYTES];
        cal_encode(rec, F(recs[i], "rad_per_count"), F(recs[i], "upright_counts"));
        CHECK(std::memcmp(rec, want.data(), CAL_RECORD_BYTES) == 0);
        float rpc = 0, up = 0;
        CHECK_EQ(cal_decode(want.data(), 10, &rpc, &up), CAL_EEPROM);
        CHECK(rpc == F(recs[i], "rad_per_count") && up == F(recs[i], "upright_counts"));
        for (size_t b = 0; b < CAL_RECORD_BYTES; b++) {   // any flipped bit: not taken
            std::vector<uint8_t> bad = want;
            bad[b] ^= 0x01u;
            CHECK(cal_decode(bad.data(), 10, &rpc, &up) != CAL_EEPROM);
        }
    }
}

TEST(golden_streams_resync_and_seq_counts)
{
    Json j;
    if (!load(&j)) return;
    const Json &streams = j["streams"];
    CHECK(streams.size() >= 5);
    for (size_t i = 0; i < streams.size(); i++) {
        const Json &s = streams[i];
        FrameRx rx;
        frame_rx_init(&rx);
        StreamState st;
        std::memset(&st.seq, 0, sizeof st.seq);
        for (uint8_t b : unhex(s["hex"].str)) frame_rx_push(&rx, b, on_stream_frame, &st);
        const Json &acc = s["accepted"];
        CHECK_EQ(st.accepted.size(), acc.size());
        for (size_t k = 0; k < acc.size() && k < st.accepted.size(); k++) {
            CHECK_EQ(st.accepted[k].type, I(acc[k], "type"));
            CHECK_EQ(st.accepted[k].seq, I(acc[k], "seq"));
        }
        CHECK_EQ(rx.rejected, I(s, "crc_rejected"));
        CHECK_EQ(st.seq.lost, I(s, "lost"));
        CHECK_EQ(st.seq.dups, I(s, "duplicates"));
    }
}
