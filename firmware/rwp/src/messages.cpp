/** @file messages.cpp  @brief Little-endian payload pack/unpack. */
#include "messages.h"

#include <string.h>

static_assert(sizeof(float) == 4, "f32 fields need a 4-byte float");

void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}

void put_f32(uint8_t *p, float v)
{
    uint32_t bits;
    memcpy(&bits, &v, 4);
    put_u32(p, bits);
}

uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

float get_f32(const uint8_t *p)
{
    const uint32_t bits = get_u32(p);
    float v;
    memcpy(&v, &bits, 4);
    return v;
}

uint8_t pack_drop(uint8_t *p, const MsgDrop *m)
{
    put_u32(p, m->duration_ms);
    return LEN_DROP;
}

uint8_t pack_step(uint8_t *p, const MsgStep *m)
{
    p[0] = m->motor;
    put_f32(&p[1], m->volts);
    put_u16(&p[5], m->pre_ms);
    put_u32(&p[7], m->duration_ms);
    return LEN_STEP;
}

uint8_t pack_trial(uint8_t *p, const MsgTrial *m)
{
    p[0] = m->law;
    p[1] = m->allocation;
    put_f32(&p[2], m->weight);
    for (uint8_t i = 0; i < 4; i++) {
        put_f32(&p[6 + 4 * i], m->g[i]);
    }
    put_u32(&p[22], m->duration_ms);
    put_f32(&p[26], m->window_deg);
    p[30] = m->estimator;
    p[31] = m->est_flags;
    for (uint8_t i = 0; i < 3; i++) {
        put_f32(&p[32 + 4 * i], m->K[i]);
    }
    put_f32(&p[44], m->lp_a);
    return LEN_TRIAL;
}

uint8_t pack_ack(uint8_t *p, const MsgAck *m)
{
    p[0] = m->of_type;
    p[1] = m->of_seq;
    p[2] = m->status;
    return LEN_ACK;
}

uint8_t pack_hello_reply(uint8_t *p, const MsgHelloReply *m)
{
    p[0] = m->fw_major;
    p[1] = m->fw_minor;
    p[2] = m->fw_patch;
    p[3] = m->protocol;
    memcpy(&p[4], m->rig_id, 8);
    put_u16(&p[12], m->rate_hz);
    p[14] = m->adc_bits;
    put_f32(&p[15], m->rad_per_count);
    put_f32(&p[19], m->upright_counts);
    put_f32(&p[23], m->v_max);
    put_f32(&p[27], m->window_max_deg);
    put_u16(&p[31], m->watchdog_ms);
    p[33] = m->cal_source;
    return LEN_HELLO_REPLY;
}

uint8_t pack_cal_set(uint8_t *p, const MsgCalSet *m)
{
    put_f32(&p[0], m->rad_per_count);
    put_f32(&p[4], m->upright_counts);
    return LEN_CAL_SET;
}

uint8_t unpack_cal_set(const uint8_t *p, uint8_t len, MsgCalSet *m)
{
    if (len != LEN_CAL_SET) return 0;
    m->rad_per_count = get_f32(&p[0]);
    m->upright_counts = get_f32(&p[4]);
    return 1;
}

uint8_t pack_telemetry(uint8_t *p, const MsgTelemetry *m)
{
    put_u16(&p[0], m->tick);
    put_u16(&p[2], m->adc);
    put_u16(&p[4], (uint16_t)m->pwm1);
    put_u16(&p[6], (uint16_t)m->pwm2);
    put_u16(&p[8], (uint16_t)m->aux);
    p[10] = m->mode;
    p[11] = m->flags;
    return LEN_TELEMETRY;
}

uint8_t pack_event(uint8_t *p, const MsgEvent *m)
{
    p[0] = m->code;
    put_u16(&p[1], m->tick);
    return LEN_EVENT;
}

uint8_t unpack_drop(const uint8_t *p, uint8_t len, MsgDrop *m)
{
    if (len != LEN_DROP) return 0;
    m->duration_ms = get_u32(p);
    return 1;
}

uint8_t unpack_step(const uint8_t *p, uint8_t len, MsgStep *m)
{
    if (len != LEN_STEP) return 0;
    m->motor = p[0];
    m->volts = get_f32(&p[1]);
    m->pre_ms = get_u16(&p[5]);
    m->duration_ms = get_u32(&p[7]);
    return 1;
}

uint8_t unpack_trial(const uint8_t *p, uint8_t len, MsgTrial *m)
{
    if (len != LEN_TRIAL) return 0;
    m->law = p[0];
    m->allocation = p[1];
    m->weight = get_f32(&p[2]);
    for (uint8_t i = 0; i < 4; i++) {
        m->g[i] = get_f32(&p[6 + 4 * i]);
    }
    m->duration_ms = get_u32(&p[22]);
    m->window_deg = get_f32(&p[26]);
    m->estimator = p[30];
    m->est_flags = p[31];
    for (uint8_t i = 0; i < 3; i++) {
        m->K[i] = get_f32(&p[32 + 4 * i]);
    }
    m->lp_a = get_f32(&p[44]);
    return 1;
}

uint8_t unpack_ack(const uint8_t *p, uint8_t len, MsgAck *m)
{
    if (len != LEN_ACK) return 0;
    m->of_type = p[0];
    m->of_seq = p[1];
    m->status = p[2];
    return 1;
}

uint8_t unpack_hello_reply(const uint8_t *p, uint8_t len, MsgHelloReply *m)
{
    if (len != LEN_HELLO_REPLY) return 0;
    m->fw_major = p[0];
    m->fw_minor = p[1];
    m->fw_patch = p[2];
    m->protocol = p[3];
    memcpy(m->rig_id, &p[4], 8);
    m->rate_hz = get_u16(&p[12]);
    m->adc_bits = p[14];
    m->rad_per_count = get_f32(&p[15]);
    m->upright_counts = get_f32(&p[19]);
    m->v_max = get_f32(&p[23]);
    m->window_max_deg = get_f32(&p[27]);
    m->watchdog_ms = get_u16(&p[31]);
    m->cal_source = p[33];
    return 1;
}

uint8_t unpack_telemetry(const uint8_t *p, uint8_t len, MsgTelemetry *m)
{
    if (len != LEN_TELEMETRY) return 0;
    m->tick = get_u16(&p[0]);
    m->adc = get_u16(&p[2]);
    m->pwm1 = (int16_t)get_u16(&p[4]);
    m->pwm2 = (int16_t)get_u16(&p[6]);
    m->aux = (int16_t)get_u16(&p[8]);
    m->mode = p[10];
    m->flags = p[11];
    return 1;
}

uint8_t unpack_event(const uint8_t *p, uint8_t len, MsgEvent *m)
{
    if (len != LEN_EVENT) return 0;
    m->code = p[0];
    m->tick = get_u16(&p[1]);
    return 1;
}
