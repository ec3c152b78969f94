/**
 * @file rig.h
 * @brief The rig's behaviour: command handling, mode state machine
 *        (idle, drop, step, armed -> trial) and every safety rule of
 *        PROTOCOL.md. No I/O: bytes and samples come in as arguments with
 *        the time (`now_us`), frames go out through a sink, and the PWM to
 *        write is read back with rig_outputs().
 */
#ifndef RWP_RIG_H
#define RWP_RIG_H

#include <stdint.h>

#include "control.h"
#include "estimator.h"
#include "frame.h"
#include "messages.h"

/** Compiled-in maxima: nothing the host sends can exceed them. */
struct RigLimits {
    float v_max;               /**< |V| ceiling, V */
    float window_max_deg;      /**< trial aborts beyond |theta| > this, deg */
    uint32_t duration_max_ms;  /**< longest mode, ms */
    uint16_t watchdog_ms;      /**< host silence that stops a mode, ms */
    float kf_k_max[3];         /**< TRIAL estimator gain bounds (rig_config.h RIG_KF_K*_MAX) */
};

/** Everything fixed at build time (see config.h for the defaults). */
struct RigConfig {
    CtrlParams ctrl;
    EstParams est;
    EstConfig est_default;     /**< params.yaml's estimator (tests; TRIAL sends its own) */
    RigLimits lim;
    float rad_per_count;       /**< calibration, rad/count */
    float upright_counts;      /**< calibration: ADC counts at theta = 0 */
    uint16_t rate_hz;          /**< control rate, Hz */
    uint8_t adc_bits;
    char rig_id[8];            /**< NUL padded */
    uint8_t fw[3];             /**< major, minor, patch */
    uint8_t has_pulse;         /**< pulse input fitted (flag bit 2) */
    uint16_t still_ms;         /**< hold-still time before a trial, ms */
    uint8_t still_counts;      /**< max |adc change| that counts as still */
    uint8_t release_counts;    /**< drop: |adc change| > this = released */
    uint16_t rx_gap_ms;        /**< inter-byte silence that abandons a partial frame, ms */
};

/**
 * Frame sink. `droppable` is 1 for TELEMETRY (the I/O layer may skip it
 * when the link is full; the host then sees a SEQ gap), 0 for frames that
 * must go out (ACK, HELLO_REPLY, EVENT).
 */
typedef void (*RigSink)(void *ctx, const uint8_t *bytes, uint8_t len, uint8_t droppable);

/** EEPROM writer for the calibration record (CAL_SET, CAL_CLEAR); the I/O layer's. */
typedef void (*RigStore)(void *ctx, const uint8_t *rec, uint8_t len);

/** Link counters for diagnostics. */
struct RigStats {
    uint16_t bad_frames;   /**< unknown type or wrong length */
    uint16_t rejected_cmds;/**< any command answered with status != OK */
};

struct Rig {
    const RigConfig *cfg;
    RigSink sink;
    void *sink_ctx;
    FrameRx rx;
    SeqTracker seq;
    RigStats stats;
    uint8_t tx_seq;
    uint32_t now_us;        /**< time of the latest call */
    uint32_t last_rx_us;    /**< last accepted host frame (watchdog) */
    uint32_t last_byte_us;  /**< last byte received (partial-frame gap) */

    uint8_t mode;           /**< RigMode */
    uint32_t tick;          /**< control periods since the mode started */
    uint32_t duration_ticks;
    int16_t pwm1, pwm2;     /**< what the I/O layer must write now */
    uint8_t motors_enabled;

    // drop
    uint16_t ref_adc;
    uint8_t have_ref;
    uint8_t released;
    // step
    uint8_t step_motor;
    int16_t step_pwm;
    uint32_t pre_ticks;
    // armed / trial
    LawConfig law;
    float window_rad;
    uint32_t still_ticks;
    EstConfig estc;         /**< this trial's estimator (TRIAL v2) */
    Estimator est;
    CtrlState cs;
    CtrlOut last;           /**< last control period's numbers */
    uint16_t tel_adc;       /**< this period's ADC and aux, for rig_report */
    int16_t tel_aux;

    // calibration in force (v3): the build's, or the EEPROM record's
    float cal_rpc;          /**< rad/count */
    float cal_up;           /**< ADC counts at theta = 0 */
    uint8_t cal_source;     /**< CalSource */
    RigStore store;         /**< 0: CAL_SET/CAL_CLEAR answer BAD_VALUE (nowhere to keep it) */
    void *store_ctx;
};

/** Power-up: motors off, idle, sends EVENT RESET. */
void rig_init(Rig *r, const RigConfig *cfg, RigSink sink, void *ctx, uint32_t now_us);

/**
 * The calibration record read from EEPROM at power-up (CAL_RECORD_BYTES; calib.h),
 * and where CAL_SET/CAL_CLEAR write. A valid record replaces the build's calibration.
 */
void rig_set_calibration(Rig *r, const uint8_t *rec, RigStore store, void *ctx);

/** One byte from the host. */
void rig_on_byte(Rig *r, uint8_t byte, uint32_t now_us);

/**
 * The control part of a period: watchdog, mode logic, control law; the PWM to
 * write is ready afterwards (rig_outputs). Then rig_report sends its TELEMETRY
 * and counts the period: the I/O layer writes the PWM in between, so the
 * frame's encoding does not delay the motors.
 */
void rig_control(Rig *r, uint16_t adc, int16_t pulse_aux, uint32_t now_us);
void rig_report(Rig *r);

/**
 * One control period: rig_control then rig_report.
 * @param adc     raw angle ADC count
 * @param pulse_aux wheel speed from the pulse input, 0.1 rad/s (step mode)
 */
void rig_tick(Rig *r, uint16_t adc, int16_t pulse_aux, uint32_t now_us);

/** PWM to write now (also changes between ticks, e.g. on STOP). */
void rig_outputs(const Rig *r, int16_t *pwm1, int16_t *pwm2);

/** ms -> control periods, rounded up. */
uint32_t rig_ms_to_ticks(uint32_t ms, uint16_t rate_hz);

#endif
