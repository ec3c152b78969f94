/* The simulator's closed loop in plain C: a reference for pipeline/sim/core.py's compiled loop.
 *
 * The same fixed-step loop, operation for operation, in double precision: the RK4 plant with
 * Karnopp friction (pipeline/model/plant.py), the ADC with splitmix64 + Box-Muller noise
 * (pipeline/model/sensor.py), one control period of the firmware every N_SUB steps (the rate
 * estimate: finite differences or the fixed-gain estimator, rest inside the upright code, the
 * PD, SMC and PID laws, allocation, volts and PWM: pipeline/control/) and the metrics
 * accumulated as the loop runs (pipeline/sim/core.py run). It reads the same plant, controller
 * and run-settings vectors; their layout comes from layout.h, which benchmarks/bench_sim_vs_c.py
 * writes from the Python modules' index constants before it compiles this file, so the two
 * never disagree on a slot.
 *
 * Built at run time: gcc -O2 -shared -fPIC sim_loop.c -lm (benchmarks/bench_sim_vs_c.py).
 * Entry points: sim_run (one trajectory, its metrics) and sim_time (repeats of one trajectory,
 * timed in C with CLOCK_MONOTONIC), sim_batch (rows one after another on one core).
 */

#include <math.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#include "layout.h"

#define RAD2DEG (180.0 / M_PI)

/* ---- plant (pipeline/model/plant.py) ---- */

static inline void wheel_torques(double ad, double bd, double v1, double v2, double d1, double d2,
                                 const double *p, double *t1, double *t2) {
    *t1 = d1 * (p[P_KT1] / p[P_RA1]) * (v1 - p[P_KV1] * ad) - p[P_B1] * ad;
    *t2 = d2 * (p[P_KT2] / p[P_RA2]) * (v2 - p[P_KV2] * bd) - p[P_B2] * bd;
}

static inline double other_torque(double theta, double t1, double t2, const double *p) {
    return p[P_G] * sin(theta) - p[P_K1] * t1 - p[P_K2] * t2;
}

static inline void rhs(double theta, double thd, double ad, double bd, double v1, double v2,
                       double d1, double d2, const double *p, int stuck, double out[4]) {
    double t1, t2, thdd;
    wheel_torques(ad, bd, v1, v2, d1, d2, p, &t1, &t2);
    if (stuck) {
        thd = 0.0;
        thdd = 0.0;
    } else {
        double fr = 0.0;
        if (thd > 0.0)
            fr = (p[P_CV] + p[P_CQ] * thd) * thd + p[P_CC];
        else if (thd < 0.0)
            fr = (p[P_CV] - p[P_CQ] * thd) * thd - p[P_CC];
        thdd = (other_torque(theta, t1, t2, p) - fr) / p[P_I_ROD];
    }
    out[0] = thd;
    out[1] = thdd;
    out[2] = t1 / p[P_J1] - thdd;
    out[3] = t2 / p[P_J2] - thdd;
}

static inline double sgn(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

static inline void step(double *x, double v1, double v2, double d1, double d2, const double *p,
                        double dt) {
    double th = x[0], thd = x[1], ad = x[2], bd = x[3];
    double t1, t2, a[4], b[4], c[4], e[4];
    wheel_torques(ad, bd, v1, v2, d1, d2, p, &t1, &t2);
    double other = other_torque(th, t1, t2, p);
    double cc = p[P_CC];
    int stick_now = fabs(thd) < (cc + fabs(other)) * dt / p[P_I_ROD] && fabs(other) <= cc;
    double h = 0.5 * dt;
    rhs(th, thd, ad, bd, v1, v2, d1, d2, p, stick_now, a);
    rhs(th + h * a[0], thd + h * a[1], ad + h * a[2], bd + h * a[3], v1, v2, d1, d2, p, stick_now, b);
    rhs(th + h * b[0], thd + h * b[1], ad + h * b[2], bd + h * b[3], v1, v2, d1, d2, p, stick_now, c);
    rhs(th + dt * c[0], thd + dt * c[1], ad + dt * c[2], bd + dt * c[3], v1, v2, d1, d2, p, stick_now, e);
    double k = dt / 6.0;
    x[2] = ad + k * (a[2] + 2.0 * b[2] + 2.0 * c[2] + e[2]);
    x[3] = bd + k * (a[3] + 2.0 * b[3] + 2.0 * c[3] + e[3]);
    if (stick_now) {
        x[1] = 0.0;
        return;
    }
    x[0] = th + k * (a[0] + 2.0 * b[0] + 2.0 * c[0] + e[0]);
    x[1] = thd + k * (a[1] + 2.0 * b[1] + 2.0 * c[1] + e[1]);
    double s0 = sgn(thd);
    if (s0 != 0.0 && (sgn(b[0]) == -s0 || sgn(c[0]) == -s0 || sgn(e[0]) == -s0 || sgn(x[1]) == -s0)) {
        double n1, n2;
        wheel_torques(x[2], x[3], v1, v2, d1, d2, p, &n1, &n2);
        if (fabs(other_torque(x[0], n1, n2, p)) <= cc) x[1] = 0.0;
    }
}

static inline double theta_ddot(const double *x, double v1, double v2, double d1, double d2,
                                const double *p) {
    double t1, t2, out[4];
    wheel_torques(x[2], x[3], v1, v2, d1, d2, p, &t1, &t2);
    double other = other_torque(x[0], t1, t2, p);
    if (x[1] == 0.0 && fabs(other) <= p[P_CC]) return 0.0;
    rhs(x[0], x[1], x[2], x[3], v1, v2, d1, d2, p, 0, out);
    return out[1];
}

/* ---- sensor (pipeline/model/sensor.py) ---- */

static inline uint64_t rng_next(uint64_t *state) {
    *state += 0x9E3779B97F4A7C15ULL;
    uint64_t z = *state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static inline double rng_normal(uint64_t *state) {
    double u1 = ((double)(rng_next(state) >> 11) + 0.5) * 0x1p-53;
    double u2 = ((double)(rng_next(state) >> 11) + 0.5) * 0x1p-53;
    return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

static inline double adc_code(double theta, const double *p, uint64_t *state) {
    double x = theta / p[P_ADC_Q] + p[P_ADC_C0] + 0.5;
    if (p[P_ADC_NOISE] > 0.0) x += p[P_ADC_NOISE] * rng_normal(state);
    double code = floor(x);
    double top = p[P_ADC_NCODES] - 1.0;
    return code < 0.0 ? 0.0 : (code > top ? top : code);
}

static inline double measure(double theta, const double *p, const double *c, uint64_t *state,
                             double sensing) {
    if (sensing == 0.0) return theta;
    return (adc_code(theta, p, state) - c[C_C0_CAL]) * c[C_Q_CAL];
}

/* ---- laws, allocation, volts (pipeline/control/) ---- */

static inline double friction_hat(double thd, double cv, double cc, double cq) {
    if (thd > 0.0) return (cv + cq * thd) * thd + cc;
    if (thd < 0.0) return (cv - cq * thd) * thd - cc;
    return 0.0;
}

static inline double sat(double x) { return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x); }

static inline double pd_law(double theta, double thd, double kp, double kd, double g_hat, double cv,
                            double cc, double cq) {
    return g_hat * sin(theta) - friction_hat(thd, cv, cc, cq) + kp * theta + kd * thd;
}

static inline double smc_law(double theta, double thd, double eta, double gamma, double delta,
                             double g_hat, double i_eq, double cv, double cc, double cq) {
    double s = thd + gamma * theta;
    return (g_hat * sin(theta) - friction_hat(thd, cv, cc, cq) + i_eq * (gamma * thd + eta * sat(s / delta)));
}

static inline double pid_integrate(double integ, double theta, double ts, double integ_max) {
    integ += theta * ts;
    return integ > integ_max ? integ_max : (integ < -integ_max ? -integ_max : integ);
}

static inline double pid_law(double theta, double thd, double integ, double kp, double ki, double kd,
                             double ff, double g_hat, double cv, double cc, double cq) {
    double u = kp * theta + ki * integ + kd * thd;
    if (ff != 0.0) u += g_hat * sin(theta) - friction_hat(thd, cv, cc, cq);
    return u;
}

static inline void allocate(double u, double c1, double c2, int mode, double w, double *add_d,
                            double *bdd_d, double *d1, double *d2) {
    *d1 = 1.0;
    *d2 = 1.0;
    if (mode == ALLOC_EQUAL_TORQUE) {
        *add_d = 0.5 * u / c1;
        *bdd_d = 0.5 * u / c2;
    } else if (mode == ALLOC_EQUAL_ACCEL) {
        double a = u / (c1 + c2);
        *add_d = a;
        *bdd_d = a;
    } else if (mode == ALLOC_WEIGHTED) {
        *add_d = w * u / c1;
        *bdd_d = (1.0 - w) * u / c2;
    } else if (mode == ALLOC_WHEEL1) {
        *add_d = u / c1;
        *bdd_d = 0.0;
        *d2 = 0.0;
    } else {
        *add_d = 0.0;
        *bdd_d = u / c2;
        *d1 = 0.0;
    }
}

static inline double torque_to_volts(double torque, double ra_over_kt, double kv, double speed, int full) {
    double v = torque * ra_over_kt;
    if (full) v += kv * speed;
    return v;
}

static inline double round_half_away(double x) { return x >= 0.0 ? floor(x + 0.5) : -floor(-x + 0.5); }

static inline void volts_to_pwm(double v, double v_max, double pwm_max, int quantise, double *pwm,
                                double *volts) {
    if (v > v_max)
        v = v_max;
    else if (v < -v_max)
        v = -v_max;
    if (!quantise) {
        *pwm = v * pwm_max / v_max;
        *volts = v;
        return;
    }
    *pwm = round_half_away(v * pwm_max / v_max);
    *volts = *pwm * v_max / pwm_max;
}

/* ---- one control period (pipeline/control/controller.py) ---- */

static inline void kf_predict(const double *c, double x0, double x1, double x2, double w, double *o0,
                              double *o1, double *o2) {
    double p0 = c[C_KF_F] * x0 + c[C_KF_F + 1] * x1 + c[C_KF_F + 2] * x2 + c[C_KF_B] * w;
    double p1 = c[C_KF_F + 3] * x0 + c[C_KF_F + 4] * x1 + c[C_KF_F + 5] * x2 + c[C_KF_B + 1] * w;
    double p2 = c[C_KF_F + 6] * x0 + c[C_KF_F + 7] * x1 + c[C_KF_F + 8] * x2 + c[C_KF_B + 2] * w;
    double cvr = c[C_KF_CV], ccr = c[C_KF_CC], cqr = c[C_KF_CQ];
    if (cvr == 0.0 && ccr == 0.0 && cqr == 0.0) {
        *o0 = p0; *o1 = p1; *o2 = p2;
        return;
    }
    double ts = c[C_TS];
    double net = w + x2;
    if (x1 == 0.0 && fabs(net) <= ccr) {
        *o0 = x0; *o1 = 0.0; *o2 = p2;
        return;
    }
    double s = (x1 > 0.0 || (x1 == 0.0 && net > 0.0)) ? 1.0 : -1.0;
    double a1 = fabs(x1);
    double fm = (cvr + cqr * a1) * a1 + ccr;
    double acc = net - s * fm;
    double x1n = x1 + acc * ts;
    if (x1n * s < 0.0 && fabs(net) <= fm) {
        double t_stop = -x1 / acc;
        *o0 = x0 + 0.5 * x1 * t_stop; *o1 = 0.0; *o2 = p2;
        return;
    }
    *o0 = x0 + x1 * ts + 0.5 * acc * ts * ts; *o1 = x1n; *o2 = p2;
}

static inline int rest_update(double *cs, const double *c, double theta_adc, double thd_hat,
                              double theta_law) {
    if (c[C_REST_ON] == 0.0) return 0;
    int inside = fabs(theta_adc) <= c[C_REST_HALF];
    if (cs[CS_REST] != 0.0) {
        if (inside) {
            cs[CS_REST_N] = 0.0;
        } else {
            cs[CS_REST_N] += 1.0;
            cs[CS_FLICK] += 1.0;
            if (cs[CS_REST_N] >= c[C_REST_EXIT] || fabs(theta_adc) > c[C_REST_FAR]) {
                cs[CS_REST] = 0.0;
                cs[CS_REST_N] = 0.0;
            }
        }
        cs[CS_BLOCK] += 1.0;
        if (cs[CS_BLOCK] >= c[C_REST_BLOCK]) {
            if (c[C_REST_FLICKER] > 0.0 && cs[CS_FLICK] >= c[C_REST_FLICKER]) {
                cs[CS_REST] = 0.0;
                cs[CS_REST_N] = 0.0;
            }
            cs[CS_BLOCK] = 0.0;
            cs[CS_FLICK] = 0.0;
        }
    } else if (inside) {
        double n = cs[CS_REST_N] + 1.0;
        cs[CS_REST_N] = n < 255.0 ? n : 255.0;
        if (cs[CS_REST_N] >= c[C_REST_ENTER] && fabs(thd_hat) <= c[C_REST_RATE]
            && fabs(theta_law - theta_adc) <= c[C_REST_OFFSET]) {
            cs[CS_REST] = 1.0;
            cs[CS_REST_N] = 0.0;
            cs[CS_FLICK] = 0.0;
            cs[CS_BLOCK] = 0.0;
        }
    } else {
        cs[CS_REST_N] = 0.0;
    }
    return cs[CS_REST] != 0.0;
}

typedef struct {
    double v1, v2, pwm1, pwm2, d1, d2;
} Drive;

static inline Drive controller_update(double *cs, const double *c, double theta_meas, double thd_true,
                                      double thdd_true, double ad, double bd) {
    double ts = c[C_TS];
    double thd_hat, thdd_est;
    if (c[C_SENSING] == 0.0) {
        thd_hat = thd_true;
        thdd_est = thdd_true;
    } else if (c[C_RATE_SRC] == RATE_FD) {
        double fd = (theta_meas - cs[CS_THM_PREV]) / ts;
        cs[CS_THD_LP] += c[C_LP_A] * (fd - cs[CS_THD_LP]);
        thd_hat = cs[CS_THD_LP];
        thdd_est = (thd_hat - cs[CS_THD_PREV]) / ts;
    } else {
        double p0, p1, p2;
        kf_predict(c, cs[CS_X0], cs[CS_X1], cs[CS_X2], cs[CS_W], &p0, &p1, &p2);
        double r = theta_meas - p0;
        double dz = c[C_KF_DZ];
        if (dz > 0.0) r = r > dz ? r - dz : (r < -dz ? r + dz : 0.0);
        cs[CS_X0] = p0 + c[C_KF_K] * r;
        cs[CS_X1] = p1 + c[C_KF_K + 1] * r;
        cs[CS_X2] = p2 + c[C_KF_K + 2] * r;
        thd_hat = cs[CS_X1];
        thdd_est = cs[CS_X2];
    }
    cs[CS_THM_PREV] = theta_meas;
    double theta_adc = theta_meas;
    if (c[C_SENSING] != 0.0 && c[C_RATE_SRC] != RATE_FD && c[C_KF_THETA] != 0.0) theta_meas = cs[CS_X0];
    cs[CS_THD_PREV] = thd_hat;
    int resting = rest_update(cs, c, theta_adc, thd_hat, theta_meas);
    double law = c[C_LAW];
    double g_hat = c[C_G_HAT], i_eq = c[C_IEQ_HAT], cv = c[C_CV_HAT], cc = c[C_CC_HAT], cq = c[C_CQ_HAT];
    double u;
    if (law == LAW_PD) {
        u = pd_law(theta_meas, thd_hat, c[C_GAIN0], c[C_GAIN1], g_hat, cv, cc, cq);
    } else if (law == LAW_SMC) {
        u = smc_law(theta_meas, thd_hat, c[C_GAIN0], c[C_GAIN1], c[C_GAIN2], g_hat, i_eq, cv, cc, cq);
    } else {
        if (!resting) cs[CS_INTEG] = pid_integrate(cs[CS_INTEG], theta_meas, ts, c[C_INTEG_MAX]);
        u = pid_law(theta_meas, thd_hat, cs[CS_INTEG], c[C_GAIN0], c[C_GAIN1], c[C_GAIN2], c[C_GAIN3], g_hat,
                    cv, cc, cq);
    }
    double fr_law = friction_hat(thd_hat, cv, cc, cq);
    double thdd_model = (g_hat * sin(theta_meas) - fr_law - u) / i_eq;
    double c1 = c[C_C1], c2 = c[C_C2];
    if (c[C_RATE_SRC] == RATE_KALMAN_MODEL) {
        double fr_hat = c[C_KF_CC] > 0.0 ? fr_law : 0.0;
        thdd_est = (g_hat * sin(theta_meas) - fr_hat - u + (i_eq - c1 - c2) * cs[CS_X2]) / i_eq;
    }
    double src = c[C_THDD_SRC];
    double thdd_hat = src == 0.0 ? thdd_model : (src == 1.0 ? thdd_est : 0.0);
    double add_d, bdd_d;
    Drive o;
    allocate(u, c1, c2, (int)c[C_ALLOC], c[C_WEIGHT], &add_d, &bdd_d, &o.d1, &o.d2);
    double t1 = o.d1 * c[C_J1_HAT] * (thdd_hat + add_d);
    double t2 = o.d2 * c[C_J2_HAT] * (thdd_hat + bdd_d);
    int full = c[C_VLAW] != 0.0;
    int quant = c[C_PWM_Q] != 0.0;
    volts_to_pwm(o.d1 * torque_to_volts(t1, c[C_RAKT1], c[C_KV1_HAT], ad, full), c[C_VMAX], c[C_PWM_MAX],
                 quant, &o.pwm1, &o.v1);
    volts_to_pwm(o.d2 * torque_to_volts(t2, c[C_RAKT2], c[C_KV2_HAT], bd, full), c[C_VMAX], c[C_PWM_MAX],
                 quant, &o.pwm2, &o.v2);
    if (resting) o.pwm1 = o.v1 = o.pwm2 = o.v2 = 0.0;
    double ta1 = (o.v1 - (full ? c[C_KV1_HAT] * ad : 0.0)) / c[C_RAKT1];
    double ta2 = (o.v2 - (full ? c[C_KV2_HAT] * bd : 0.0)) / c[C_RAKT2];
    cs[CS_W] = (g_hat * sin(theta_adc) - c1 / c[C_J1_HAT] * ta1 - c2 / c[C_J2_HAT] * ta2) / (i_eq - c1 - c2);
    return o;
}

/* ---- the loop (pipeline/sim/core.py run, without the record) ---- */

/* Integrate one trajectory; m gets NM metrics. Returns 0, or -1 for a law this file lacks. */
int sim_run(const double *p, const double *c, const double *s, double *m) {
    double law = c[C_LAW];
    if (law >= 0.0 && law != LAW_PD && law != LAW_SMC && law != LAW_PID) return -1;
    double dt = s[S_DT];
    long n = (long)s[S_N_STEPS];
    long n_sub = (long)c[C_N_SUB];
    double sensing = c[C_SENSING];
    double band = s[S_BAND], fall = s[S_FALL];
    uint64_t state = (uint64_t)(int64_t)s[S_SEED];
    double x[4] = {s[S_THETA0], s[S_THD0], 0.0, 0.0};
    double cs[NCS];
    memset(m, 0, NM * sizeof(double));
    int law_on = law >= 0.0;
    double v1 = 0.0, v2 = 0.0, pwm1 = 0.0, pwm2 = 0.0, d1 = 0.0, d2 = 0.0;
    double sign0 = x[0] > 0.0 ? 1.0 : (x[0] < 0.0 ? -1.0 : 0.0);
    double thm = measure(x[0], p, c, &state, sensing);
    memset(cs, 0, sizeof cs);
    cs[CS_THM_PREV] = thm;
    cs[CS_X0] = thm;
    long last_out = -1;
    double e_prev = fabs(x[0]) * RAD2DEG;
    long n_ctrl = 0, n_sat = 0;
    double overshoot = 0.0, peak_w = 0.0, max_abs = e_prev;
    long n_valid = n + 1;
    long k_rec = (long)ceil(s[S_T_REC] / dt - 1e-9);
    long k_2s = (long)nearbyint(RECOVERY_IAE_S / dt);
    double relay1 = 0.0, relay2 = 0.0;
    long n_switch = 0, n_rec = 0, n_up = 0;
    for (long k = 0; k <= n; k++) {
        double th = x[0];
        double e = fabs(th) * RAD2DEG;
        if (e > band * RAD2DEG) last_out = k;
        double ov = sign0 != 0.0 ? -sign0 * th * RAD2DEG : e;
        if (ov > overshoot) overshoot = ov;
        if (e > max_abs) max_abs = e;
        double w = fmax(fabs(x[2]), fabs(x[3]));
        if (w > peak_w) peak_w = w;
        if (k > 0) {
            double t = k * dt;
            m[M_IAE] += 0.5 * (e_prev + e) * dt;
            m[M_ITAE] += 0.5 * ((t - dt) * e_prev + t * e) * dt;
            if (k <= k_2s) m[M_IAE_2S] += 0.5 * (e_prev + e) * dt;
        }
        e_prev = e;
        if (fabs(th) > fall) {
            m[M_FELL] = 1.0;
            m[M_T_FALL] = k * dt;
            n_valid = k + 1;
            break;
        }
        if (law_on && k % n_sub == 0 && k < n) {
            if (k > 0) thm = measure(th, p, c, &state, sensing);
            double thdd_true = theta_ddot(x, v1, v2, d1, d2, p);
            Drive o = controller_update(cs, c, thm, x[1], thdd_true, x[2], x[3]);
            v1 = o.v1; v2 = o.v2; pwm1 = o.pwm1; pwm2 = o.pwm2; d1 = o.d1; d2 = o.d2;
            n_ctrl++;
            if (fabs(v1) >= c[C_VMAX] || fabs(v2) >= c[C_VMAX]) n_sat++;
            double r1 = pwm1 > 0.0 ? 0.0 : (pwm1 < 0.0 ? 1.0 : relay1);
            double r2 = pwm2 > 0.0 ? 0.0 : (pwm2 < 0.0 ? 1.0 : relay2);
            if (k >= k_rec) {
                n_switch += (r1 != relay1) + (r2 != relay2);
                n_rec++;
                if (fabs(thm) <= c[C_REST_HALF]) n_up++;
            }
            relay1 = r1;
            relay2 = r2;
        } else if (!law_on && sensing != 0.0) {
            thm = measure(th, p, c, &state, sensing);
        } else if (!law_on) {
            thm = th;
        }
        if (k == n) break;
        m[M_RMS_V1] += v1 * v1 * dt;
        m[M_RMS_V2] += v2 * v2 * dt;
        if (k >= k_rec) m[M_RMS_V_REC] += 0.5 * (v1 * v1 + v2 * v2) * dt;
        step(x, v1, v2, d1, d2, p, dt);
    }
    double t_end = (n_valid - 1) * dt;
    if (t_end > 0) {
        m[M_RMS_V1] = sqrt(m[M_RMS_V1] / t_end);
        m[M_RMS_V2] = sqrt(m[M_RMS_V2] / t_end);
    }
    double span_rec = (n - k_rec) * dt;
    if (m[M_FELL] != 0.0 || span_rec <= 0.0 || n_rec == 0) {
        m[M_RELAY_SW] = m[M_RMS_V_REC] = m[M_UPRIGHT_FRAC] = NAN;
    } else {
        m[M_RELAY_SW] = n_switch / span_rec;
        m[M_RMS_V_REC] = sqrt(m[M_RMS_V_REC] / span_rec);
        m[M_UPRIGHT_FRAC] = (double)n_up / n_rec;
    }
    m[M_SETTLE] = (m[M_FELL] != 0.0 || last_out == n) ? NAN : (last_out + 1) * dt;
    m[M_OVERSHOOT] = overshoot;
    m[M_FINAL_ERR] = x[0] * RAD2DEG;
    m[M_PEAK_WHEEL] = peak_w;
    m[M_SAT_FRAC] = n_ctrl > 0 ? (double)n_sat / n_ctrl : 0.0;
    m[M_MAX_ABS] = max_abs;
    if (m[M_FELL] == 0.0) m[M_T_FALL] = NAN;
    return 0;
}

/* Rows i = 0..n-1 of P, C, S one after another (one core); M gets n x NM. Returns 0 or -1. */
int sim_batch(const double *P, const double *C, const double *S, long n, double *M) {
    for (long i = 0; i < n; i++)
        if (sim_run(P + i * NP, C + i * NC, S + i * NS, M + i * NM) != 0) return -1;
    return 0;
}

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* Wall time [s] of sim_batch over the rows, timed in C (no foreign-call cost inside); -1 on error. */
double sim_time(const double *P, const double *C, const double *S, long n, double *M) {
    double t0 = now_s();
    if (sim_batch(P, C, S, n, M) != 0) return -1.0;
    return now_s() - t0;
}

/* Instruction counting under valgrind --tool=callgrind --collect-atstart=no (no-ops otherwise). */
#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define HAVE_CALLGRIND 1
#endif
#endif

void count_toggle(void) {
#ifdef HAVE_CALLGRIND
    CALLGRIND_TOGGLE_COLLECT;
#endif
}

void count_dump(const char *label) {
#ifdef HAVE_CALLGRIND
    CALLGRIND_DUMP_STATS_AT(label);
#else
    (void)label;
#endif
}
