/** @file rig_harness.cpp  @brief Fake host for the rig tests. */
#include "rig_harness.h"

#include <cmath>

static void on_out(void *ctx, const Frame *f)
{
    static_cast<Harness *>(ctx)->out.push_back(*f);
}

static void sink(void *ctx, const uint8_t *b, uint8_t n, uint8_t)
{
    Harness *h = static_cast<Harness *>(ctx);
    for (uint8_t i = 0; i < n; i++) frame_rx_push(&h->rx, b[i], on_out, h);
}

static void store(void *ctx, const uint8_t *rec, uint8_t len)
{
    Harness *h = static_cast<Harness *>(ctx);
    for (uint8_t i = 0; i < len; i++) h->eeprom[i] = rec[i];
}

Harness::Harness()
{
    rig_default_config(&cfg);
    est = cfg.est_default;
    frame_rx_init(&rx);
    period_us = 1000000u / cfg.rate_hz;
    for (uint8_t &b : eeprom) b = 0xFFu;
    reset();
}

void Harness::reset()
{
    rig_init(&rig, &cfg, sink, this, now_us);
    rig_set_calibration(&rig, eeprom, store, this);
    seq = 0;
}

void Harness::cal_set(float rad_per_count, float upright_counts)
{
    MsgCalSet m = {rad_per_count, upright_counts};
    uint8_t p[LEN_CAL_SET];
    send(MSG_CAL_SET, p, pack_cal_set(p, &m));
}

MsgHelloReply Harness::hello()
{
    MsgHelloReply r = {};
    send(MSG_HELLO, 0, 0);
    for (size_t i = out.size(); i-- > 0;) {
        if (out[i].type == MSG_HELLO_REPLY && unpack_hello_reply(out[i].payload, out[i].len, &r)) break;
    }
    return r;
}

void Harness::send_raw(const std::vector<uint8_t> &bytes)
{
    for (uint8_t b : bytes) rig_on_byte(&rig, b, now_us);
}

void Harness::send(uint8_t type, const uint8_t *payload, uint8_t len)
{
    uint8_t buf[FRAME_MAX_BYTES];
    const uint8_t n = frame_encode(buf, type, seq++, payload, len);
    send_raw(std::vector<uint8_t>(buf, buf + n));
}

void Harness::drop(uint32_t ms)
{
    MsgDrop m = {ms};
    uint8_t p[LEN_DROP];
    send(MSG_DROP, p, pack_drop(p, &m));
}

void Harness::step(uint8_t motor, float volts, uint16_t pre_ms, uint32_t ms)
{
    MsgStep m = {motor, volts, pre_ms, ms};
    uint8_t p[LEN_STEP];
    send(MSG_STEP, p, pack_step(p, &m));
}

void Harness::trial(uint8_t law, uint8_t alloc, float w, float g0, float g1, float g2,
                    float g3, uint32_t ms, float window_deg)
{
    MsgTrial m;
    m.law = law;
    m.allocation = alloc;
    m.weight = w;
    m.g[0] = g0;
    m.g[1] = g1;
    m.g[2] = g2;
    m.g[3] = g3;
    m.duration_ms = ms;
    m.window_deg = window_deg;
    m.estimator = est.kind;  // the build's default estimator unless a test set `est`
    m.est_flags = est.flags;
    for (int i = 0; i < 3; i++) m.K[i] = est.K[i];
    m.lp_a = est.lp_a;
    uint8_t p[LEN_TRIAL];
    send(MSG_TRIAL, p, pack_trial(p, &m));
}

void Harness::ticks(uint16_t adc, int n, bool hb, int16_t pulse)
{
    for (int k = 0; k < n; k++) {
        if (hb && k % 50 == 49) heartbeat();
        rig_tick(&rig, adc, pulse, now_us);
        now_us += period_us;
    }
}

int Harness::last_ack_status() const
{
    for (size_t i = out.size(); i-- > 0;) {
        MsgAck a;
        if (out[i].type == MSG_ACK && unpack_ack(out[i].payload, out[i].len, &a)) return a.status;
    }
    return -1;
}

int Harness::count(uint8_t type) const
{
    int n = 0;
    for (const Frame &f : out) n += (f.type == type);
    return n;
}

int Harness::events(uint8_t code) const
{
    int n = 0;
    for (const Frame &f : out) {
        MsgEvent e;
        if (f.type == MSG_EVENT && unpack_event(f.payload, f.len, &e)) n += (e.code == code);
    }
    return n;
}

MsgTelemetry Harness::last_telemetry() const
{
    MsgTelemetry t = {};
    for (size_t i = out.size(); i-- > 0;) {
        if (out[i].type == MSG_TELEMETRY && unpack_telemetry(out[i].payload, out[i].len, &t)) break;
    }
    return t;
}

uint16_t Harness::adc_at_deg(float deg) const
{
    const double counts = cfg.upright_counts + deg * M_PI / 180.0 / cfg.rad_per_count;
    return (uint16_t)std::lround(counts);
}
