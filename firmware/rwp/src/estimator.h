/**
 * @file estimator.h
 * @brief Fixed-gain (steady-state Kalman) estimator for the rod angle,
 *        constant-acceleration model over x = (theta, thd, thdd).
 *
 *     predict:  x <- F x + B u_known,   F = [[1, Ts, Ts^2/2], [0, 1, Ts], [0, 0, 1]]
 *     update:   x <- x + Kg (z - x[0]), z = measured theta (rad)
 *
 * Kg and B come from generated_params.h. B is zero today: the place where
 * a known-input term (the commanded demand u) enters once the estimation
 * work supplies it.
 */
#ifndef RWP_ESTIMATOR_H
#define RWP_ESTIMATOR_H

struct EstParams {
    float Ts;     /**< period, s */
    float Kg[3];  /**< steady-state Kalman gain (rad, rad/s, rad/s^2 per rad) */
    float B[3];   /**< known-input column, per N m; zero = pure CA model */
};

struct Estimator {
    float x[3];   /**< theta (rad), thd (rad/s), thdd (rad/s^2) */
};

/** Start at rest at the measured angle: x = (theta0, 0, 0). */
void est_init(Estimator *e, float theta0_rad);

/** One period: predict with input u_known (N m), then correct with z (rad). */
void est_step(Estimator *e, const EstParams *p, float z_rad, float u_known);

#endif
