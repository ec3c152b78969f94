/**
 * @file control.h
 * @brief Control laws (docs/model.md section 5), allocation (section 6) and the
 *        torque -> voltage -> PWM conversion (paper eqs. 2-3, 36-37).
 *
 * Pure functions of (inputs, params, state): the same formulas as the
 * Python implementation, in float (the AVR's double is float too), so the
 * parity test can compare them within float32 rounding. theta_d = 0, so
 * e = theta and ed = thd_hat.
 */
#ifndef RWP_CONTROL_H
#define RWP_CONTROL_H

#include <stdint.h>

#include "estimator.h"
#include "../generated_params.h"  /* GEN_GAIN_*: the gain slots by law (controller.py GAIN_SLOTS) */

/** Plant and actuator constants the laws use (SI units). */
struct CtrlParams {
    float G;            /**< gravity torque amplitude (m1-m2) g l / 2, N m */
    float I_eq;         /**< equivalent rod inertia about O, kg m^2 */
    float J1, J2;       /**< wheel spin inertias, kg m^2; also (c1, c2) */
    float Cv;           /**< viscous friction, N m s/rad */
    float Cc;           /**< Coulomb friction, N m */
    float Cq;           /**< quadratic (aerodynamic) drag, N m s^2/rad^2 (torque Cq thd |thd|) */
    float Ra;           /**< armature resistance, ohm */
    float Kt;           /**< torque constant, N m/A */
    float Ts;           /**< control period, s */
    float v_limit;      /**< |V| clamp, V (<= v_full_scale) */
    float v_full_scale; /**< voltage at PWM 255 (supply), V */
    float integ_max;    /**< PID integrator clamp |int e dt|, rad s */
    float I_rod;        /**< I_eq - J1 - J2: the inertia the motors turn, kg m^2 */
    float Ra_Kt;        /**< Ra / Kt, ohm A/(N m) */
    /* Reciprocals and products precomputed by ctrl_precompute (a float division
     * costs ~500 cycles on the AVR, a multiplication ~150): */
    float inv_I_eq, inv_I_rod, inv_2J1, inv_2J2, inv_J1J2, inv_J1, inv_J2;
    float pwm_per_volt;      /**< 255 / v_full_scale */
    float volt_per_pwm;      /**< v_full_scale / 255 */
    float torque_per_pwm;    /**< (v_full_scale / 255) / (Ra / Kt), N m per count */
    /* Rest inside the upright code (EST_FLAG_REST; controller.py rest_update): */
    /* The three thresholds in ADC counts: ctrl_rest_scale turns them into radians with
     * the calibration in force (EstConfig rest_half, rest_far, rest_offset). */
    float rest_half_counts;  /**< |theta_adc| at most this is the upright code, counts */
    float rest_far_counts;   /**< beyond this (two codes away) driving resumes at once, counts */
    float rest_max_rate;     /**< |thd_hat| at most this may start a rest, rad/s */
    float rest_offset_counts;/**< |theta_law - theta_adc| at most this may start a rest, counts */
    uint8_t rest_enter;      /**< periods in the upright code before resting */
    uint8_t rest_exit;       /**< periods outside it before driving again */
    uint8_t rest_block;      /**< resting, readings are checked in blocks of this many periods */
    uint8_t rest_flicker;    /**< this many outside the code in a block end the rest (0: never) */
    uint8_t has_cq;          /**< Cq != 0 (ctrl_precompute): without drag the period skips its term */
};

/** What a TRIAL selects: law, gains, allocation. */
struct LawConfig {
    uint8_t law;    /**< LawId */
    uint8_t alloc;  /**< AllocId */
    float weight;   /**< wheel-1 share for ALLOC_WEIGHTED */
    float g[GEN_GAIN_SLOTS]; /**< gains by law, indexed GEN_GAIN_<LAW>_<NAME> only */
};

/** Law state carried between periods. */
struct CtrlState {
    float integ;    /**< PID integral of e, rad s */
    uint8_t rest;   /**< 1: resting (motors at 0 V) */
    uint8_t rest_n; /**< periods counted towards entering or leaving the rest */
    uint8_t flick;  /**< resting: readings outside the code in this block */
    uint8_t block;  /**< resting: periods of this block so far */
};

/** Everything one control period computes (for telemetry and tests). */
struct CtrlOut {
    float u;         /**< total wheel demand c1 add_d + c2 bdd_d, N m */
    float thdd_hat;  /**< design-model rod acceleration, rad/s^2 */
    float add_d;     /**< wheel-1 acceleration demand, rad/s^2 */
    float bdd_d;     /**< wheel-2 acceleration demand, rad/s^2 */
    float T1, T2;    /**< motor torques, N m (eqs. 2-3) */
    float V1, V2;    /**< clamped voltages, V (eqs. 36-37) */
    int16_t pwm1, pwm2; /**< signed PWM, -255..255 */
    float thd_hat;   /**< rate estimate the law used, rad/s (ctrl_period) */
    float Va1, Va2;  /**< applied volts pwm v_full_scale / 255, V (ctrl_period) */
};

/** Fill the precomputed members of `p` from the physical ones. */
void ctrl_precompute(CtrlParams *p);

/** sin(x): a degree-9 odd polynomial for |x| <= 0.8 rad (error below 2e-10, far
 *  under float32 rounding; every trial angle is within the 30 deg limit), sinf beyond. */
float sin_rod(float x);

/** theta = (adc - upright_counts) * rad_per_count, rad. */
float adc_to_theta(uint16_t adc, float upright_counts, float rad_per_count);

/** Friction estimate sgn(thd)(Cv |thd| + Cc) + Cq thd |thd|, sgn(0) = 0 (paper eq. 8 plus
 *  the quadratic drag, docs/model.md section 3), N m. */
float friction_hat(const CtrlParams *p, float thd);

/** sat(x) clipped to [-1, 1]. */
float sat_unit(float x);

/**
 * Demand u of the selected law, N m. PD eq. 15; SMC eqs. 21-35; PID with
 * integrator update integ += e Ts, |integ| <= integ_max (updates `s`); LQR
 * u = g0 e + g1 ed (the host's gain, docs/model.md section 12).
 */
float law_demand(const CtrlParams *p, const LawConfig *c, float theta,
                 float thd_hat, CtrlState *s);

/** thdd_hat = (G sin(theta) - fr(thd) - u) / I_eq, rad/s^2. */
float thdd_model(const CtrlParams *p, float theta, float thd_hat, float u);

/** Split u into (add_d, bdd_d); sets *unpowered to 1 or 2 for wheelN, else 0. */
void allocate(const CtrlParams *p, const LawConfig *c, float u, float *add_d,
              float *bdd_d, uint8_t *unpowered);

/** V clamped to +-v_limit (NaN -> 0), V. */
float clamp_volts(const CtrlParams *p, float V);

/** V = T Ra / Kt (no back-EMF term), clamped to +-v_limit, V. */
float torque_to_volts(const CtrlParams *p, float T);

/** pwm = round(V 255 / v_full_scale), half away from zero, within +-255. */
int16_t volts_to_pwm(const CtrlParams *p, float V);

/**
 * The rest thresholds in radians for a rig whose calibration in force is
 * `rad_per_count` (the build's or the EEPROM record's): sets ec->rest_half,
 * rest_far and rest_offset from p's counts. Once per TRIAL, not per period.
 */
void ctrl_rest_scale(const CtrlParams *p, float rad_per_count, EstConfig *ec);

/** Rest decision of one period (updates `s`); 1 = motors at 0 V. Off without EST_FLAG_REST. */
uint8_t ctrl_rest(const CtrlParams *p, const EstConfig *ec, CtrlState *s, float theta_adc,
                  float thd_hat, float theta_law);

/** One full period: law, thdd_hat, allocation, torques, volts, PWM. */
void ctrl_step(const CtrlParams *p, const LawConfig *c, float theta,
               float thd_hat, CtrlState *s, CtrlOut *out);

/**
 * The whole control period of pipeline/control/controller.py controller_update
 * from the ADC angle: estimate (est_step), law, thdd_hat (model, the estimator's
 * or zero; model-aided: from the disturbance state), allocation, volts, PWM,
 * and the known input w of the next prediction from the applied volts.
 */
void ctrl_period(const CtrlParams *p, const EstParams *ep, const LawConfig *c,
                 const EstConfig *ec, Estimator *e, CtrlState *s, float theta_adc,
                 CtrlOut *out);

#endif
