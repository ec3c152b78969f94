/** @file rig.cpp  @brief Command handling, modes and safety. */
#include "rig.h"

#include "calib.h"

#include <math.h>
#include <string.h>

#define DEG_TO_RAD_F 0.017453292519943295f

uint32_t rig_ms_to_ticks(uint32_t ms, uint16_t rate_hz)
{
    // 60 000 ms * 65 535 Hz overflows, so split: ms = 1000 q + rem
    const uint32_t q = ms / 1000u, rem = ms % 1000u;
    return q * rate_hz + (rem * rate_hz + 999u) / 1000u;
}

static uint8_t finitef_(float x)
{
    return (x == x) && (x - x == 0.0f);  // false for NaN and +-inf
}

/* ---- output ---------------------------------------------------------- */

static void send(Rig *r, uint8_t type, const uint8_t *payload, uint8_t len,
                 uint8_t droppable)
{
    uint8_t buf[FRAME_MAX_BYTES];
    const uint8_t n = frame_encode(buf, type, r->tx_seq, payload, len);
    r->tx_seq = (uint8_t)(r->tx_seq + 1u);
    if (r->sink) {
        r->sink(r->sink_ctx, buf, n, droppable);
    }
}

static void send_ack(Rig *r, uint8_t of_type, uint8_t of_seq, uint8_t status)
{
    uint8_t p[LEN_ACK];
    MsgAck a = {of_type, of_seq, status};
    send(r, MSG_ACK, p, pack_ack(p, &a), 0);
}

static void send_event(Rig *r, uint8_t code)
{
    uint8_t p[LEN_EVENT];
    MsgEvent e = {code, (uint16_t)r->tick};
    send(r, MSG_EVENT, p, pack_event(p, &e), 0);
}

static void send_hello_reply(Rig *r)
{
    const RigConfig *c = r->cfg;
    MsgHelloReply h;
    h.fw_major = c->fw[0];
    h.fw_minor = c->fw[1];
    h.fw_patch = c->fw[2];
    h.protocol = PROTOCOL_VERSION;
    memcpy(h.rig_id, c->rig_id, 8);
    h.rate_hz = c->rate_hz;
    h.adc_bits = c->adc_bits;
    h.rad_per_count = r->cal_rpc;
    h.upright_counts = r->cal_up;
    h.cal_source = r->cal_source;
    h.v_max = c->lim.v_max;
    h.window_max_deg = c->lim.window_max_deg;
    h.watchdog_ms = c->lim.watchdog_ms;
    uint8_t p[LEN_HELLO_REPLY];
    send(r, MSG_HELLO_REPLY, p, pack_hello_reply(p, &h), 0);
}

/* ---- modes ----------------------------------------------------------- */

static void enter_mode(Rig *r, uint8_t mode)
{
    r->mode = mode;
    r->tick = 0;
    r->pwm1 = 0;
    r->pwm2 = 0;
    r->motors_enabled = 0;
}

/** Motors off, idle: the safe state every rule falls back to. */
static void go_idle(Rig *r)
{
    enter_mode(r, MODE_IDLE);
    r->duration_ticks = 0;
}

/** Event that ends a mode: motors off, idle, then report with the old tick. */
static void stop_with_event(Rig *r, uint8_t code)
{
    send_event(r, code);
    go_idle(r);
}

void rig_init(Rig *r, const RigConfig *cfg, RigSink sink, void *ctx, uint32_t now_us)
{
    memset(r, 0, sizeof(*r));
    r->cfg = cfg;
    r->sink = sink;
    r->sink_ctx = ctx;
    frame_rx_init(&r->rx);
    r->now_us = now_us;
    r->last_rx_us = now_us;
    rig_set_calibration(r, 0, 0, 0);  // the build's, until the I/O layer hands over the EEPROM's
    go_idle(r);
    send_event(r, EV_RESET);
}

void rig_outputs(const Rig *r, int16_t *pwm1, int16_t *pwm2)
{
    *pwm1 = r->pwm1;
    *pwm2 = r->pwm2;
}

/* ---- commands -------------------------------------------------------- */

static uint8_t check_duration(const Rig *r, uint32_t ms)
{
    if (ms == 0) return ACK_BAD_VALUE;
    if (ms > r->cfg->lim.duration_max_ms) return ACK_LIMIT;
    return ACK_OK;
}

static uint8_t cmd_drop(Rig *r, const MsgDrop *m)
{
    const uint8_t st = check_duration(r, m->duration_ms);
    if (st != ACK_OK) return st;
    enter_mode(r, MODE_DROP);
    r->duration_ticks = rig_ms_to_ticks(m->duration_ms, r->cfg->rate_hz);
    r->have_ref = 0;
    r->released = 0;
    return ACK_OK;
}

static uint8_t cmd_step(Rig *r, const MsgStep *m)
{
    if (m->motor != 1 && m->motor != 2) return ACK_BAD_VALUE;
    if (!finitef_(m->volts)) return ACK_BAD_VALUE;
    if (m->pre_ms > m->duration_ms) return ACK_BAD_VALUE;
    const uint8_t st = check_duration(r, m->duration_ms);
    if (st != ACK_OK) return st;
    if (fabsf(m->volts) > r->cfg->lim.v_max) return ACK_LIMIT;
    enter_mode(r, MODE_STEP);
    r->duration_ticks = rig_ms_to_ticks(m->duration_ms, r->cfg->rate_hz);
    r->pre_ticks = rig_ms_to_ticks(m->pre_ms, r->cfg->rate_hz);
    r->step_motor = m->motor;
    // clamp again through the controller's own limit (never above v_max)
    r->step_pwm = volts_to_pwm(&r->cfg->ctrl, clamp_volts(&r->cfg->ctrl, m->volts));
    return ACK_OK;
}

static_assert(sizeof(MsgTrial::g) == sizeof(LawConfig::g), "a TRIAL carries every gain slot (GEN_GAIN_SLOTS)");
// the TRIAL's codes as the host sends them (generated_params.h from pipeline/rig/protocol.py)
static_assert(LAW_PD == GEN_CODE_LAW_PD && LAW_SMC == GEN_CODE_LAW_SMC && LAW_PID == GEN_CODE_LAW_PID &&
                  LAW_LQR == GEN_CODE_LAW_LQR, "law codes differ from the host's");
static_assert(ALLOC_EQUAL_TORQUE == GEN_CODE_ALLOC_EQUAL_TORQUE && ALLOC_EQUAL_ACCEL == GEN_CODE_ALLOC_EQUAL_ACCEL &&
                  ALLOC_WEIGHTED == GEN_CODE_ALLOC_WEIGHTED && ALLOC_WHEEL1 == GEN_CODE_ALLOC_WHEEL1 &&
                  ALLOC_WHEEL2 == GEN_CODE_ALLOC_WHEEL2, "allocation codes differ from the host's");
static_assert(EST_FD == GEN_CODE_EST_FD && EST_KALMAN == GEN_CODE_EST_KALMAN &&
                  EST_KALMAN_MODEL == GEN_CODE_EST_KALMAN_MODEL, "estimator codes differ from the host's");
static_assert(THDD_MODEL == GEN_CODE_THDD_MODEL && THDD_ESTIMATE == GEN_CODE_THDD_ESTIMATE &&
                  THDD_ZERO == GEN_CODE_THDD_ZERO, "thdd source codes differ from the host's");

static uint8_t cmd_trial(Rig *r, const MsgTrial *m)
{
    if (m->law > LAW_LQR || m->allocation > ALLOC_WHEEL2) return ACK_BAD_VALUE;
    if (!finitef_(m->weight) || !finitef_(m->window_deg)) return ACK_BAD_VALUE;
    for (uint8_t i = 0; i < GEN_GAIN_SLOTS; i++) {
        if (!finitef_(m->g[i])) return ACK_BAD_VALUE;
    }
    if (m->allocation == ALLOC_WEIGHTED && (m->weight < 0.0f || m->weight > 1.0f)) {
        return ACK_BAD_VALUE;
    }
    if (m->law == LAW_SMC && !(m->g[GEN_GAIN_SMC_DELTA] > 0.0f)) return ACK_BAD_VALUE;
    if (!(m->window_deg > 0.0f)) return ACK_BAD_VALUE;
    if (m->estimator > EST_KALMAN_MODEL) return ACK_BAD_VALUE;
    if ((m->est_flags & ~EST_FLAGS_KNOWN) ||
        ((m->est_flags & EST_THDD_MASK) >> EST_THDD_SHIFT) > THDD_ZERO) {
        return ACK_BAD_VALUE;
    }
    // finite and inside the compiled-in bounds (rig_config.h), NaN fails every comparison
    if (!(m->lp_a > 0.0f && m->lp_a <= 1.0f)) return ACK_BAD_VALUE;
    const float *kmax = r->cfg->lim.kf_k_max;
    if (!(m->K[0] >= 0.0f && m->K[0] <= kmax[0])) return ACK_BAD_VALUE;
    if (!(fabsf(m->K[1]) <= kmax[1]) || !(fabsf(m->K[2]) <= kmax[2])) return ACK_BAD_VALUE;
    const uint8_t st = check_duration(r, m->duration_ms);
    if (st != ACK_OK) return st;
    if (m->window_deg > r->cfg->lim.window_max_deg) return ACK_LIMIT;
    enter_mode(r, MODE_ARMED);
    r->duration_ticks = rig_ms_to_ticks(m->duration_ms, r->cfg->rate_hz);
    r->law.law = m->law;
    r->law.alloc = m->allocation;
    r->law.weight = m->weight;
    for (uint8_t i = 0; i < GEN_GAIN_SLOTS; i++) r->law.g[i] = m->g[i];
    r->window_rad = m->window_deg * DEG_TO_RAD_F;
    r->estc.kind = m->estimator;
    r->estc.flags = m->est_flags;
    for (uint8_t i = 0; i < 3; i++) r->estc.K[i] = m->K[i];
    r->estc.lp_a = m->lp_a;
    r->estc.dz = (m->est_flags & EST_FLAG_DEADZONE) ? 0.5f * r->cal_rpc : 0.0f;
    ctrl_rest_scale(&r->cfg->ctrl, r->cal_rpc, &r->estc);  // the calibration in force, not the build's
    r->have_ref = 0;
    r->still_ticks = 0;
    return ACK_OK;
}

/* ---- calibration (v3) ------------------------------------------------ */

void rig_set_calibration(Rig *r, const uint8_t *rec, RigStore store, void *ctx)
{
    r->store = store;
    r->store_ctx = ctx;
    r->cal_rpc = r->cfg->rad_per_count;
    r->cal_up = r->cfg->upright_counts;
    r->cal_source = rec ? cal_decode(rec, r->cfg->adc_bits, &r->cal_rpc, &r->cal_up) : (uint8_t)CAL_BUILD;
}

static uint8_t cmd_cal_set(Rig *r, const MsgCalSet *m)
{
    if (!r->store || !cal_valid(m->rad_per_count, m->upright_counts, r->cfg->adc_bits)) return ACK_BAD_VALUE;
    uint8_t rec[CAL_RECORD_BYTES];
    cal_encode(rec, m->rad_per_count, m->upright_counts);
    r->store(r->store_ctx, rec, CAL_RECORD_BYTES);
    r->cal_rpc = m->rad_per_count;
    r->cal_up = m->upright_counts;
    r->cal_source = CAL_EEPROM;
    return ACK_OK;
}

static uint8_t cmd_cal_clear(Rig *r)
{
    if (!r->store) return ACK_BAD_VALUE;
    const uint8_t erased = 0xFFu;   // the magic's first byte: no record
    r->store(r->store_ctx, &erased, 1);
    rig_set_calibration(r, 0, r->store, r->store_ctx);
    return ACK_OK;
}

/** Handle one CRC-good frame from the host. */
static void on_frame(void *ctx, const Frame *f)
{
    Rig *r = (Rig *)ctx;
    if (f->type == MSG_HELLO && f->len == LEN_HELLO) {
        // A handshake resets the SEQ reference; HELLO itself sets it, so a
        // restarted host is never taken for a duplicate.
        seq_reset(&r->seq);
    }
    if (seq_accept(&r->seq, f->seq) == SEQ_DUP) {
        return;  // duplicate: rejected and dropped, not answered
    }
    r->last_rx_us = r->now_us;  // any accepted frame feeds the watchdog

    uint8_t status = ACK_OK;
    const uint8_t busy = (r->mode != MODE_IDLE);
    switch (f->type) {
    case MSG_HELLO:
        if (f->len != LEN_HELLO) { status = ACK_BAD_FRAME; break; }
        send_hello_reply(r);
        return;
    case MSG_HEARTBEAT:
        if (f->len != LEN_HEARTBEAT) status = ACK_BAD_FRAME;
        break;
    case MSG_STOP:
        if (f->len != LEN_STOP) { status = ACK_BAD_FRAME; break; }
        go_idle(r);
        break;
    case MSG_DROP: {
        MsgDrop m;
        if (!unpack_drop(f->payload, f->len, &m)) status = ACK_BAD_FRAME;
        else if (busy) status = ACK_BUSY;
        else status = cmd_drop(r, &m);
        break;
    }
    case MSG_STEP: {
        MsgStep m;
        if (!unpack_step(f->payload, f->len, &m)) status = ACK_BAD_FRAME;
        else if (busy) status = ACK_BUSY;
        else status = cmd_step(r, &m);
        break;
    }
    case MSG_CAL_SET: {
        MsgCalSet m;
        if (!unpack_cal_set(f->payload, f->len, &m)) status = ACK_BAD_FRAME;
        else if (busy) status = ACK_BUSY;
        else status = cmd_cal_set(r, &m);
        break;
    }
    case MSG_CAL_CLEAR:
        if (f->len != LEN_CAL_CLEAR) status = ACK_BAD_FRAME;
        else if (busy) status = ACK_BUSY;
        else status = cmd_cal_clear(r);
        break;
    case MSG_TRIAL: {
        MsgTrial m;
        if (!unpack_trial(f->payload, f->len, &m)) status = ACK_BAD_FRAME;
        else if (busy) status = ACK_BUSY;
        else status = cmd_trial(r, &m);
        break;
    }
    default:
        status = ACK_BAD_FRAME;
        break;
    }
    if (status != ACK_OK) {
        // Safety: a rejected command leaves the motors off and the rig idle,
        // whatever was running (BUSY included).
        go_idle(r);
        r->stats.rejected_cmds++;
        if (status == ACK_BAD_FRAME) r->stats.bad_frames++;
    }
    send_ack(r, f->type, f->seq, status);
}

void rig_on_byte(Rig *r, uint8_t byte, uint32_t now_us)
{
    r->now_us = now_us;
    r->last_byte_us = now_us;
    frame_rx_push(&r->rx, byte, on_frame, r);
}

/* ---- control period -------------------------------------------------- */

static uint16_t adc_diff(uint16_t a, uint16_t b)
{
    return (a > b) ? (uint16_t)(a - b) : (uint16_t)(b - a);
}

static int16_t clip_i16(float x)
{
    if (!(x == x)) return 0;
    if (x > 32767.0f) return 32767;
    if (x < -32767.0f) return -32767;
    return (x >= 0.0f) ? (int16_t)(x + 0.5f) : (int16_t)-(int16_t)(-x + 0.5f);
}

/** Drop: motors off; RELEASED once the angle leaves where it was held. */
static void tick_drop(Rig *r, uint16_t adc)
{
    if (!r->have_ref) {
        r->ref_adc = adc;
        r->have_ref = 1;
    }
    if (!r->released && adc_diff(adc, r->ref_adc) > r->cfg->release_counts) {
        r->released = 1;
        send_event(r, EV_RELEASED);
    }
}

/** Step: 0 V for pre_ticks, then the step voltage on one motor. */
static int16_t tick_step(Rig *r, int16_t pulse_aux)
{
    int16_t pwm = 0;
    if (r->tick >= r->pre_ticks) {
        pwm = r->step_pwm;
        r->motors_enabled = 1;
    }
    r->pwm1 = (r->step_motor == 1) ? pwm : 0;
    r->pwm2 = (r->step_motor == 2) ? pwm : 0;
    return (r->step_pwm < 0) ? (int16_t)-pulse_aux : pulse_aux;
}

/** Armed: start once held still inside the window for still_ms. */
static void tick_armed(Rig *r, uint16_t adc, float theta)
{
    const uint32_t need = rig_ms_to_ticks(r->cfg->still_ms, r->cfg->rate_hz);
    const uint8_t inside = fabsf(theta) <= r->window_rad;
    if (r->have_ref && inside && adc_diff(adc, r->ref_adc) <= r->cfg->still_counts) {
        r->still_ticks++;
    } else {
        r->ref_adc = adc;  // moved (or outside): restart the still timer here
        r->have_ref = 1;
        r->still_ticks = 0;
    }
    if (inside && r->still_ticks >= need) {
        enter_mode(r, MODE_TRIAL);
        send_event(r, EV_TRIAL_STARTED);
        est_init(&r->est, theta);
        r->cs.integ = 0.0f;
        r->cs.rest = 0;
        r->cs.rest_n = 0;
        r->cs.flick = 0;
        r->cs.block = 0;
    }
}

/** Trial: estimator, law, allocation, PWM; abort beyond the angle limit. */
static int16_t tick_trial(Rig *r, float theta)
{
    const RigConfig *c = r->cfg;
    if (fabsf(theta) > c->lim.window_max_deg * DEG_TO_RAD_F) {
        stop_with_event(r, EV_ANGLE_LIMIT);
        return 0;
    }
    ctrl_period(&c->ctrl, &c->est, &r->law, &r->estc, &r->est, &r->cs, theta, &r->last);
    const float thd_hat = r->last.thd_hat;
    r->pwm1 = r->last.pwm1;
    r->pwm2 = r->last.pwm2;
    r->motors_enabled = 1;
    return clip_i16(thd_hat * 1000.0f);  // mrad/s
}

void rig_control(Rig *r, uint16_t adc, int16_t pulse_aux, uint32_t now_us)
{
    const RigConfig *c = r->cfg;
    r->now_us = now_us;
    if (r->rx.n > 0 && now_us - r->last_byte_us > (uint32_t)c->rx_gap_ms * 1000u) {
        // a frame stopped half way: do not let it hold the next one back
        frame_rx_abandon(&r->rx, on_frame, r);
    }
    const uint32_t silent_us = now_us - r->last_rx_us;  // wraps safely
    if (r->mode != MODE_IDLE && silent_us > (uint32_t)c->lim.watchdog_ms * 1000u) {
        stop_with_event(r, EV_WATCHDOG);
    }
    if (r->mode != MODE_IDLE && r->mode != MODE_ARMED && r->tick >= r->duration_ticks) {
        stop_with_event(r, EV_END);
    }

    const float theta = adc_to_theta(adc, r->cal_up, r->cal_rpc);
    int16_t aux = 0;
    r->motors_enabled = 0;
    switch (r->mode) {
    case MODE_DROP:
        r->pwm1 = 0;
        r->pwm2 = 0;
        tick_drop(r, adc);
        break;
    case MODE_STEP:
        aux = tick_step(r, pulse_aux);
        break;
    case MODE_ARMED:
        r->pwm1 = 0;
        r->pwm2 = 0;
        tick_armed(r, adc, theta);
        if (r->mode == MODE_TRIAL) {
            aux = tick_trial(r, theta);
        }
        break;
    case MODE_TRIAL:
        aux = tick_trial(r, theta);
        break;
    default:
        r->pwm1 = 0;
        r->pwm2 = 0;
        break;
    }
    r->tel_adc = adc;
    r->tel_aux = aux;
}

void rig_report(Rig *r)
{
    const RigConfig *c = r->cfg;
    MsgTelemetry t;
    t.tick = (uint16_t)r->tick;
    t.adc = r->tel_adc;
    t.pwm1 = r->pwm1;
    t.pwm2 = r->pwm2;
    t.aux = r->tel_aux;
    t.mode = r->mode;
    t.flags = (uint8_t)((r->motors_enabled ? FLAG_MOTORS_ENABLED : 0u) |
                        ((r->mode == MODE_DROP && r->released) ? FLAG_RELEASED : 0u) |
                        (c->has_pulse ? FLAG_PULSE_INPUT : 0u));
    uint8_t p[LEN_TELEMETRY];
    send(r, MSG_TELEMETRY, p, pack_telemetry(p, &t), 1);
    r->tick++;
}

void rig_tick(Rig *r, uint16_t adc, int16_t pulse_aux, uint32_t now_us)
{
    rig_control(r, adc, pulse_aux, now_us);
    rig_report(r);
}
