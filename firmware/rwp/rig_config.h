/**
 * @file rig_config.h
 * @brief The ONE place for this rig's pin map, calibration and compiled-in
 *        maxima. Physical constants and estimator gains are NOT here: they
 *        come from generated_params.h (written from params.yaml by
 *        pipeline/rig/firmware_header.py).
 *
 * Every value may be overridden with -D at build time (e.g.
 * `make RIG_CFLAGS=-DRIG_UPRIGHT_COUNTS=498.5f`).
 */
#ifndef RWP_RIG_CONFIG_H
#define RWP_RIG_CONFIG_H

#include "generated_params.h"

/* ---- firmware identity ------------------------------------------------ */
#define RWP_FW_MAJOR 0
#define RWP_FW_MINOR 3
#define RWP_FW_PATCH 1
#ifndef RIG_CAL_EEPROM_ADDR
#define RIG_CAL_EEPROM_ADDR 0      /**< EEPROM address of the calibration record (src/calib.h) */
#endif
#ifndef RIG_ID
#define RIG_ID "RWP-01"            /**< at most 8 ASCII characters */
#endif

/* ---- pin map (Arduino Uno) -------------------------------------------- */
#define PIN_ANGLE A0               /**< pot wiper (multi-turn pot, 5 V across) */
#define PIN_PWM1 9                 /**< motor 1 PWM board input (Timer1, 490 Hz) */
#define PIN_PWM2 10                /**< motor 2 PWM board input (Timer1, 490 Hz) */
#define PIN_DIR1 7                 /**< motor 1 direction relay (HIGH = negative) */
#define PIN_DIR2 8                 /**< motor 2 direction relay (HIGH = negative) */
#define PIN_PULSE 2                /**< optional tach / hall pulse input (INT0) */

/* ---- pulse input (step mode wheel speed) ------------------------------ */
#ifndef RIG_HAS_PULSE_INPUT
#define RIG_HAS_PULSE_INPUT 1      /**< 0 if nothing is wired to PIN_PULSE */
#endif
#ifndef RIG_PULSES_PER_REV
#define RIG_PULSES_PER_REV 1       /**< pulses per wheel revolution */
#endif
#define RIG_PULSE_TIMEOUT_US 500000UL /**< no pulse this long -> speed 0 */

/* ---- calibration ------------------------------------------------------ */
#ifndef RIG_RAD_PER_COUNT
/** rad per ADC count; nominal 2 pi turns / 2^bits until measured. */
#define RIG_RAD_PER_COUNT GEN_RAD_PER_COUNT_NOMINAL
#endif
#ifndef RIG_UPRIGHT_COUNTS
#define RIG_UPRIGHT_COUNTS 512.0f  /**< ADC counts with wheel 1 straight up */
#endif
#define RIG_ADC_BITS 10            /**< the Uno's ADC */

/* ---- timing ----------------------------------------------------------- */
/** Control rate, Hz: from params.yaml control.rate_hz (Ts and Kg depend on it). */
#define RIG_RATE_HZ GEN_RATE_HZ

/** Write GPIOR0/GPIOR1 around the control step and per received byte, for
 *  the simulator's cycle counts (firmware/simavr); 1 cycle each, harmless on
 *  the board. 0 removes them. */
#ifndef RIG_TIMING_MARKERS
#define RIG_TIMING_MARKERS 1
#endif

/* ---- compiled-in maxima (the host can lower, never raise, them) -------- */
#define RIG_V_MAX 12.0f            /**< |V| ceiling and PWM full scale, V */
#define RIG_WINDOW_MAX_DEG 30.0f   /**< trial aborts beyond this |theta|, deg */
#define RIG_DURATION_MAX_MS 60000UL/**< longest mode, ms */
#define RIG_WATCHDOG_MS 500u       /**< host silence that stops a mode, ms */
#define RIG_INTEG_MAX 1.0f         /**< PID |int e dt| clamp, rad s */
/* Estimator numbers a TRIAL may send (BAD_VALUE outside): 0 <= K0 <= 1 (a larger
 * angle gain overshoots the measurement), |K1| <= 2/Ts, |K2| <= 2/Ts^2 (twice the
 * finite-difference gains 1/Ts, 1/Ts^2: beyond, the filter amplifies one ADC step
 * more than raw differences do), fd low-pass 0 < lp_a <= 1. */
#define RIG_KF_K0_MAX 1.0f
#define RIG_KF_K1_MAX (2.0f * (float)GEN_RATE_HZ)
#define RIG_KF_K2_MAX (2.0f * (float)GEN_RATE_HZ * (float)GEN_RATE_HZ)

/* ---- mode thresholds (PROTOCOL.md) ------------------------------------ */
#define RIG_STILL_MS 500u          /**< hold still this long to start a trial */
#define RIG_STILL_COUNTS 1u        /**< |adc change| <= this counts as still */
#define RIG_RELEASE_COUNTS 2u      /**< drop: |adc change| > this = released */
/** A partial frame with no byte for this long is abandoned and rescanned
 *  (a 55-byte frame takes 2.2 ms at 250000 baud), ms. */
#define RIG_RX_GAP_MS 20u

#if GEN_ADC_BITS != RIG_ADC_BITS
#error "params.yaml sensor.adc_bits does not match the Uno's 10-bit ADC"
#endif

#endif
