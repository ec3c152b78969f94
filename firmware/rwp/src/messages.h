/**
 * @file messages.h
 * @brief Message types and payload layouts of protocol version 3
 *        (PROTOCOL.md, "Host to rig", "Rig to host"). Little-endian,
 *        f32 = IEEE-754 single. Pack/unpack only; no behaviour.
 */
#ifndef RWP_MESSAGES_H
#define RWP_MESSAGES_H

#include <stdint.h>

#define PROTOCOL_VERSION 3u

/** Message types. */
enum MsgType {
    MSG_HELLO = 0x01,
    MSG_HEARTBEAT = 0x02,
    MSG_STOP = 0x03,
    MSG_DROP = 0x10,
    MSG_STEP = 0x11,
    MSG_TRIAL = 0x12,
    MSG_CAL_SET = 0x20,    /**< v3: store the calibration in EEPROM */
    MSG_CAL_CLEAR = 0x21,  /**< v3: erase it (the build's defaults apply) */
    MSG_ACK = 0x80,
    MSG_HELLO_REPLY = 0x81,
    MSG_TELEMETRY = 0x82,
    MSG_EVENT = 0x83
};

/** Payload lengths, bytes. */
#define LEN_HELLO 0u
#define LEN_HEARTBEAT 0u
#define LEN_STOP 0u
#define LEN_DROP 4u
#define LEN_STEP 11u
#define LEN_TRIAL 48u
#define LEN_ACK 3u
#define LEN_CAL_SET 8u
#define LEN_CAL_CLEAR 0u
#define LEN_HELLO_REPLY 34u
#define LEN_TELEMETRY 12u
#define LEN_EVENT 3u

/** ACK status. */
enum AckStatus {
    ACK_OK = 0,
    ACK_BAD_FRAME = 1,
    ACK_BAD_VALUE = 2,
    ACK_LIMIT = 3,
    ACK_BUSY = 4
};

/** EVENT codes. */
enum EventCode {
    EV_RELEASED = 1,
    EV_TRIAL_STARTED = 2,
    EV_END = 3,
    EV_ANGLE_LIMIT = 4,
    EV_WATCHDOG = 5,
    EV_RESET = 6
};

/** TELEMETRY `mode`. */
enum RigMode { MODE_IDLE = 0, MODE_DROP = 1, MODE_STEP = 2, MODE_ARMED = 3, MODE_TRIAL = 4 };

/** TELEMETRY `flags` bits. */
#define FLAG_MOTORS_ENABLED 0x01u
#define FLAG_RELEASED 0x02u
#define FLAG_PULSE_INPUT 0x04u

/** Control law selector of TRIAL. */
enum LawId { LAW_PD = 0, LAW_SMC = 1, LAW_PID = 2, LAW_LQR = 3 };

/** Allocation selector of TRIAL (docs/model.md section 6). */
enum AllocId {
    ALLOC_EQUAL_TORQUE = 0,
    ALLOC_EQUAL_ACCEL = 1,
    ALLOC_WEIGHTED = 2,
    ALLOC_WHEEL1 = 3,
    ALLOC_WHEEL2 = 4
};

struct MsgDrop { uint32_t duration_ms; };

struct MsgStep {
    uint8_t motor;         /**< 1 or 2 */
    float volts;           /**< step voltage, V */
    uint16_t pre_ms;       /**< time at 0 V before the step, ms */
    uint32_t duration_ms;  /**< whole mode length (pre_ms included), ms */
};

struct MsgTrial {
    uint8_t law;           /**< LawId */
    uint8_t allocation;    /**< AllocId */
    float weight;          /**< wheel-1 share for ALLOC_WEIGHTED, 0..1 */
    float g[4];            /**< gains, meaning by law (PROTOCOL.md) */
    uint32_t duration_ms;  /**< trial length after TRIAL_STARTED, ms */
    float window_deg;      /**< start window half-width, deg */
    uint8_t estimator;     /**< EstKind: 0 fd, 1 kalman, 2 kalman_model (v2) */
    uint8_t est_flags;     /**< EST_FLAG_* and the thdd source (v2) */
    float K[3];            /**< estimator gain (kalman kinds) (v2) */
    float lp_a;            /**< fd low-pass coefficient, 0 < lp_a <= 1 (v2) */
};

struct MsgAck { uint8_t of_type; uint8_t of_seq; uint8_t status; };

struct MsgHelloReply {
    uint8_t fw_major, fw_minor, fw_patch, protocol;
    char rig_id[8];          /**< ASCII, NUL padded, not NUL terminated */
    uint16_t rate_hz;
    uint8_t adc_bits;
    float rad_per_count;     /**< rad/count */
    float upright_counts;    /**< ADC counts at theta = 0 */
    float v_max;             /**< V */
    float window_max_deg;    /**< deg */
    uint16_t watchdog_ms;    /**< ms */
    uint8_t cal_source;      /**< v3: CalSource (calib.h) */
};

struct MsgCalSet { float rad_per_count; float upright_counts; };

struct MsgTelemetry {
    uint16_t tick;  /**< control periods since the mode started, mod 65536 */
    uint16_t adc;   /**< raw ADC count */
    int16_t pwm1;   /**< signed PWM written, -255..255 */
    int16_t pwm2;
    int16_t aux;    /**< step: wheel speed 0.1 rad/s; trial: thd_hat mrad/s */
    uint8_t mode;   /**< RigMode */
    uint8_t flags;  /**< FLAG_* */
};

struct MsgEvent { uint8_t code; uint16_t tick; };

/* Little-endian field helpers. */
void put_u16(uint8_t *p, uint16_t v);
void put_u32(uint8_t *p, uint32_t v);
void put_f32(uint8_t *p, float v);
uint16_t get_u16(const uint8_t *p);
uint32_t get_u32(const uint8_t *p);
float get_f32(const uint8_t *p);

/* Pack: write the payload, return its length. */
uint8_t pack_drop(uint8_t *p, const MsgDrop *m);
uint8_t pack_step(uint8_t *p, const MsgStep *m);
uint8_t pack_trial(uint8_t *p, const MsgTrial *m);
uint8_t pack_ack(uint8_t *p, const MsgAck *m);
uint8_t pack_hello_reply(uint8_t *p, const MsgHelloReply *m);
uint8_t pack_telemetry(uint8_t *p, const MsgTelemetry *m);
uint8_t pack_event(uint8_t *p, const MsgEvent *m);
uint8_t pack_cal_set(uint8_t *p, const MsgCalSet *m);

/* Unpack: return 1 if `len` is right for the type, else 0 (m untouched). */
uint8_t unpack_drop(const uint8_t *p, uint8_t len, MsgDrop *m);
uint8_t unpack_step(const uint8_t *p, uint8_t len, MsgStep *m);
uint8_t unpack_trial(const uint8_t *p, uint8_t len, MsgTrial *m);
uint8_t unpack_ack(const uint8_t *p, uint8_t len, MsgAck *m);
uint8_t unpack_hello_reply(const uint8_t *p, uint8_t len, MsgHelloReply *m);
uint8_t unpack_telemetry(const uint8_t *p, uint8_t len, MsgTelemetry *m);
uint8_t unpack_event(const uint8_t *p, uint8_t len, MsgEvent *m);
uint8_t unpack_cal_set(const uint8_t *p, uint8_t len, MsgCalSet *m);

#endif
