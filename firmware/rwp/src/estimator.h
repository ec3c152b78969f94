/**
 * @file estimator.h
 * @brief The rate (and acceleration) estimate of one control period, as
 *        pipeline/control/controller.py controller_update / kf_predict:
 *
 *     fd:            thd = thd_lp += lp_a ((z - z_prev) / Ts - thd_lp),  thdd = (thd - thd_prev) / Ts
 *     kalman(_model): p = F x + B w  (less Karnopp friction, viscous + Coulomb + quadratic drag,
 *                     with its stick zone when enabled),
 *                     r = z - p[0]   (dead zone: r -+ dz beyond +-dz, else 0),   x = p + K r
 *
 * x = (theta [rad], thd [rad/s], a [rad/s^2]); for kalman, a is the rod's
 * acceleration, for kalman_model the disturbance acceleration and w the
 * known rod acceleration from gravity and the applied volts (set by the
 * control period, control.h ctrl_period). F, B, the dead-zone width and
 * the friction constants are compiled in (generated_params.h); the kind,
 * the flags, K and lp_a come with each TRIAL (protocol v2).
 */
#ifndef RWP_ESTIMATOR_H
#define RWP_ESTIMATOR_H

#include <stdint.h>

/** TRIAL `estimator`. */
enum EstKind { EST_FD = 0, EST_KALMAN = 1, EST_KALMAN_MODEL = 2 };

/** TRIAL `est_flags` bits. */
#define EST_FLAG_DEADZONE 0x01u   /**< update only by how far p[0] leaves the code's cell */
#define EST_FLAG_LAW_THETA 0x02u  /**< the law uses x[0], not the ADC angle (kalman kinds) */
#define EST_FLAG_FRICTION 0x04u   /**< kalman_model: friction in the prediction and in thdd_est */
#define EST_THDD_SHIFT 3u         /**< bits 3-4: thdd_hat source 0 model, 1 estimate, 2 zero */
#define EST_THDD_MASK 0x18u
#define EST_FLAG_REST 0x20u       /**< rest inside the upright code (control.h ctrl_rest) */
#define EST_FLAGS_KNOWN 0x3Fu
enum ThddSrc { THDD_MODEL = 0, THDD_ESTIMATE = 1, THDD_ZERO = 2 };

/** Compiled in: what follows from Ts and the fixed params. */
struct EstParams {
    float Ts;      /**< period, s */
    float rate;    /**< 1 / Ts, Hz */
    float F[9];    /**< transition, row-major */
    float B[3];    /**< known-input column of kalman_model (kalman: none) */
    float cv_rod;  /**< Cv / I_rod, 1/s */
    float cc_rod;  /**< Cc / I_rod, rad/s^2 */
    float cq_rod;  /**< Cq / I_rod, 1/rad (quadratic drag) */
    uint8_t has_cq; /**< cq_rod != 0: without drag the prediction skips its term */
};

/** Per trial (TRIAL v2). */
struct EstConfig {
    uint8_t kind;   /**< EstKind */
    uint8_t flags;  /**< EST_FLAG_*, thdd source */
    float K[3];     /**< steady-state gain (kalman kinds) */
    float lp_a;     /**< fd low-pass coefficient, 0 < lp_a <= 1 (1: raw) */
    float dz;       /**< dead-zone half width, rad (0: linear update) */
    /* Rest inside the upright code (EST_FLAG_REST; control.h ctrl_rest), in radians of
     * the calibration in force (ctrl_rest_scale, at TRIAL start like dz): */
    float rest_half;   /**< |theta_adc| at most this is the upright code, rad */
    float rest_far;    /**< beyond this (two codes away) driving resumes at once, rad */
    float rest_offset; /**< |theta_law - theta_adc| at most this may start a rest, rad */
};

/** State carried between periods (controller.py S_*). */
struct Estimator {
    float x[3];      /**< kalman state */
    float w;         /**< known input for the next prediction, rad/s^2 */
    float thm_prev;  /**< previous ADC angle, rad */
    float thd_lp;    /**< fd: low-passed rate, rad/s */
    float thd_prev;  /**< previous thd_hat, rad/s */
};

/** Start of trial: rod held still at theta0 (controller_reset). */
void est_init(Estimator *e, float theta0_rad);

/**
 * The estimate of one period from the ADC angle z: sets *thd_hat, *thdd_est
 * (fd: difference of rates; kalman kinds: x[2]) and *theta_law (z, or x[0]
 * with EST_FLAG_LAW_THETA for the kalman kinds).
 */
void est_step(Estimator *e, const EstParams *p, const EstConfig *c, float z_rad,
              float *thd_hat, float *thdd_est, float *theta_law);

#endif
