/** @file control.cpp  @brief Control laws, allocation, volts and PWM. */
#include "control.h"
#include "messages.h"

#include <math.h>

void ctrl_precompute(CtrlParams *p)
{
    p->I_rod = p->I_eq - p->J1 - p->J2;
    p->Ra_Kt = p->Ra / p->Kt;
    p->inv_I_eq = 1.0f / p->I_eq;
    p->inv_I_rod = 1.0f / p->I_rod;
    p->inv_2J1 = 1.0f / (2.0f * p->J1);
    p->inv_2J2 = 1.0f / (2.0f * p->J2);
    p->inv_J1J2 = 1.0f / (p->J1 + p->J2);
    p->inv_J1 = 1.0f / p->J1;
    p->inv_J2 = 1.0f / p->J2;
    p->pwm_per_volt = 255.0f / p->v_full_scale;
    p->volt_per_pwm = p->v_full_scale / 255.0f;
    p->torque_per_pwm = p->volt_per_pwm / p->Ra_Kt;
    p->has_cq = p->Cq != 0.0f;
}

float sin_rod(float x)
{
    if (!(fabsf(x) <= 0.8f)) return sinf(x);
    // Taylor to x^9: the first omitted term, x^11 / 11!, is below 2.2e-10 at 0.8 rad
    const float x2 = x * x;
    return x * (1.0f + x2 * (-1.0f / 6.0f + x2 * (1.0f / 120.0f + x2 * (-1.0f / 5040.0f +
                                                                       x2 * (1.0f / 362880.0f)))));
}

float adc_to_theta(uint16_t adc, float upright_counts, float rad_per_count)
{
    return ((float)adc - upright_counts) * rad_per_count;
}

static float sgnf(float x)
{
    return (x > 0.0f) ? 1.0f : ((x < 0.0f) ? -1.0f : 0.0f);
}

float friction_hat(const CtrlParams *p, float thd)
{
    const float a = fabsf(thd);
    // (Cv + Cq |thd|) |thd|: the drag costs one multiply-add, and nothing without it (the
    // byte test keeps the Cq = 0 period as it was, bit for bit and within a few cycles)
    const float cv = p->has_cq ? p->Cv + p->Cq * a : p->Cv;
    return sgnf(thd) * (cv * a + p->Cc);
}

float sat_unit(float x)
{
    return (x > 1.0f) ? 1.0f : ((x < -1.0f) ? -1.0f : x);
}

/** G sin(theta) - fr(thd): gravity and friction compensation, N m. */
static float compensation(const CtrlParams *p, float theta, float thd_hat)
{
    return p->G * sin_rod(theta) - friction_hat(p, thd_hat);
}

void ctrl_rest_scale(const CtrlParams *p, float rad_per_count, EstConfig *ec)
{
    ec->rest_half = p->rest_half_counts * rad_per_count;
    ec->rest_far = p->rest_far_counts * rad_per_count;
    ec->rest_offset = p->rest_offset_counts * rad_per_count;
}

uint8_t ctrl_rest(const CtrlParams *p, const EstConfig *ec, CtrlState *s, float theta_adc,
                  float thd_hat, float theta_law)
{
    if (!(ec->flags & EST_FLAG_REST)) return 0;
    const float a = fabsf(theta_adc);
    const uint8_t inside = a <= ec->rest_half;
    if (s->rest) {
        if (inside) {
            s->rest_n = 0;
        } else {
            s->rest_n++;
            s->flick++;
            if (s->rest_n >= p->rest_exit || a > ec->rest_far) {
                s->rest = 0;  // moved out (a noisy code edge flickers for single periods only)
                s->rest_n = 0;
            }
        }
        if (++s->block >= p->rest_block) {
            // the noise reads the next code this often: the rod rests near an edge, try again
            if (p->rest_flicker > 0u && s->flick >= p->rest_flicker) {
                s->rest = 0;
                s->rest_n = 0;
            }
            s->block = 0;
            s->flick = 0;
        }
    } else if (inside) {
        if (s->rest_n < 255u) s->rest_n++;
        if (s->rest_n >= p->rest_enter && fabsf(thd_hat) <= p->rest_max_rate &&
            fabsf(theta_law - theta_adc) <= ec->rest_offset) {
            s->rest = 1;
            s->rest_n = 0;
            s->flick = 0;
            s->block = 0;
        }
    } else {
        s->rest_n = 0;
    }
    return s->rest;
}

/** The laws, given the compensation term (computed once per period). */
static float demand(const CtrlParams *p, const LawConfig *c, float theta,
                    float thd_hat, float comp, CtrlState *s, uint8_t resting = 0)
{
    const float e = theta;    // theta_d = 0
    const float ed = thd_hat; // thd_d = 0
    switch (c->law) {
    case LAW_PD: {  // eq. 15: u = G sin - fr + kp e + kd ed
        return comp + c->g[GEN_GAIN_PD_KP] * e + c->g[GEN_GAIN_PD_KD] * ed;
    }
    case LAW_SMC: { // eqs. 21-35: sigma = ed + gamma e
        const float eta = c->g[GEN_GAIN_SMC_ETA], gamma = c->g[GEN_GAIN_SMC_GAMMA],
                    delta = c->g[GEN_GAIN_SMC_DELTA];
        const float sigma = ed + gamma * e;
        return comp + p->I_eq * (gamma * ed + eta * sat_unit(sigma / delta));
    }
    case LAW_PID: { // u = kp e + ki int(e) + kd ed + ff (G sin - fr)
        float integ = s->integ;
        if (!resting) {  // a resting rod is where it should be: nothing to integrate
            integ += e * p->Ts;
            if (integ > p->integ_max) integ = p->integ_max;
            if (integ < -p->integ_max) integ = -p->integ_max;
            s->integ = integ;
        }
        return c->g[GEN_GAIN_PID_KP] * e + c->g[GEN_GAIN_PID_KI] * integ + c->g[GEN_GAIN_PID_KD] * ed +
               c->g[GEN_GAIN_PID_FEEDFORWARD] * comp;
    }
    case LAW_LQR: { // u = -K (e, ed) = k_theta e + k_theta_dot ed: the host's design, no compensation
        return c->g[GEN_GAIN_LQR_K_THETA] * e + c->g[GEN_GAIN_LQR_K_THETA_DOT] * ed;
    }
    default:
        return 0.0f;  // unreachable: TRIAL validation rejects other laws
    }
}

float law_demand(const CtrlParams *p, const LawConfig *c, float theta,
                 float thd_hat, CtrlState *s)
{
    return demand(p, c, theta, thd_hat, compensation(p, theta, thd_hat), s);
}

float thdd_model(const CtrlParams *p, float theta, float thd_hat, float u)
{
    return (compensation(p, theta, thd_hat) - u) * p->inv_I_eq;
}

void allocate(const CtrlParams *p, const LawConfig *c, float u, float *add_d,
              float *bdd_d, uint8_t *unpowered)
{
    *unpowered = 0;
    switch (c->alloc) {
    case ALLOC_EQUAL_TORQUE:
        *add_d = u * p->inv_2J1;
        *bdd_d = u * p->inv_2J2;
        break;
    case ALLOC_EQUAL_ACCEL:
        *add_d = u * p->inv_J1J2;
        *bdd_d = *add_d;
        break;
    case ALLOC_WEIGHTED:
        *add_d = c->weight * u * p->inv_J1;
        *bdd_d = (1.0f - c->weight) * u * p->inv_J2;
        break;
    case ALLOC_WHEEL1:
        *add_d = u * p->inv_J1;
        *bdd_d = 0.0f;
        *unpowered = 2;
        break;
    case ALLOC_WHEEL2:
        *add_d = 0.0f;
        *bdd_d = u * p->inv_J2;
        *unpowered = 1;
        break;
    default:  // unreachable: TRIAL validation rejects other allocations
        *add_d = 0.0f;
        *bdd_d = 0.0f;
        *unpowered = 3;
        break;
    }
}

float clamp_volts(const CtrlParams *p, float V)
{
    if (V > p->v_limit) return p->v_limit;
    if (V < -p->v_limit) return -p->v_limit;
    if (V != V) return 0.0f;  // NaN: motors off
    return V;
}

float torque_to_volts(const CtrlParams *p, float T)
{
    return clamp_volts(p, T * p->Ra_Kt);  // eqs. 36-37 without Kv w
}

int16_t volts_to_pwm(const CtrlParams *p, float V)
{
    float x = V * p->pwm_per_volt;
    if (x != x) return 0;
    if (x > 255.0f) x = 255.0f;
    if (x < -255.0f) x = -255.0f;
    return (x >= 0.0f) ? (int16_t)(x + 0.5f) : (int16_t)-(int16_t)(-x + 0.5f);
}

void ctrl_step(const CtrlParams *p, const LawConfig *c, float theta,
               float thd_hat, CtrlState *s, CtrlOut *out)
{
    const float comp = compensation(p, theta, thd_hat);  // one sinf per period
    out->u = demand(p, c, theta, thd_hat, comp, s);
    out->thdd_hat = (comp - out->u) * p->inv_I_eq;  // = thdd_model()
    uint8_t unpowered = 0;
    allocate(p, c, out->u, &out->add_d, &out->bdd_d, &unpowered);
    // eqs. 2-3: T = J (thdd + wheel acceleration); an unpowered motor has T = 0
    out->T1 = (unpowered & 1u) ? 0.0f : p->J1 * (out->thdd_hat + out->add_d);
    out->T2 = (unpowered & 2u) ? 0.0f : p->J2 * (out->thdd_hat + out->bdd_d);
    out->V1 = torque_to_volts(p, out->T1);
    out->V2 = torque_to_volts(p, out->T2);
    out->pwm1 = volts_to_pwm(p, out->V1);
    out->pwm2 = volts_to_pwm(p, out->V2);
}

/** PWM count -> the volts it applies, V. */
static float pwm_volts(const CtrlParams *p, int16_t pwm)
{
    return (float)pwm * p->volt_per_pwm;
}

void ctrl_period(const CtrlParams *p, const EstParams *ep, const LawConfig *c,
                 const EstConfig *ec, Estimator *e, CtrlState *s, float theta_adc,
                 CtrlOut *out)
{
    float thd_hat, thdd_est, theta;
    est_step(e, ep, ec, theta_adc, &thd_hat, &thdd_est, &theta);
    out->thd_hat = thd_hat;
    const uint8_t resting = ctrl_rest(p, ec, s, theta_adc, thd_hat, theta);
    const float gs = p->G * sin_rod(theta);
    const float fr = friction_hat(p, thd_hat);
    const float comp = gs - fr;
    out->u = demand(p, c, theta, thd_hat, comp, s, resting);
    const uint8_t src = (uint8_t)((ec->flags & EST_THDD_MASK) >> EST_THDD_SHIFT);
    float thdd;
    if (src == THDD_MODEL) {
        thdd = (comp - out->u) * p->inv_I_eq;
    } else if (src == THDD_ESTIMATE) {
        if (ec->kind == EST_KALMAN_MODEL) {
            // x[2] is the disturbance acceleration on the rod (inertia I_rod):
            // I_rod thdd = G sin - fr - u - (c1 + c2) thdd + I_rod x[2], solved for thdd
            const float base = (ec->flags & EST_FLAG_FRICTION) ? comp : gs;
            thdd = (base - out->u + p->I_rod * e->x[2]) * p->inv_I_eq;
        } else {
            thdd = thdd_est;
        }
    } else {
        thdd = 0.0f;
    }
    out->thdd_hat = thdd;
    uint8_t unpowered = 0;
    allocate(p, c, out->u, &out->add_d, &out->bdd_d, &unpowered);
    out->T1 = (unpowered & 1u) ? 0.0f : p->J1 * (thdd + out->add_d);
    out->T2 = (unpowered & 2u) ? 0.0f : p->J2 * (thdd + out->bdd_d);
    out->V1 = torque_to_volts(p, out->T1);
    out->V2 = torque_to_volts(p, out->T2);
    out->pwm1 = volts_to_pwm(p, out->V1);
    out->pwm2 = volts_to_pwm(p, out->V2);
    if (resting) {  // friction holds the rod: motors at 0 V, and the estimator is told so
        out->V1 = out->V2 = 0.0f;
        out->pwm1 = out->pwm2 = 0;
    }
    out->Va1 = pwm_volts(p, out->pwm1);
    out->Va2 = pwm_volts(p, out->pwm2);
    if (ec->kind == EST_KALMAN_MODEL) {
        // known input of the next prediction: gravity at the ADC angle and the torques the
        // applied volts command (eqs. 36-37 inverted; c1 = J1, c2 = J2), over I_rod
        const float gs_adc = (theta == theta_adc) ? gs : p->G * sin_rod(theta_adc);
        const float ta = (float)(out->pwm1 + out->pwm2) * p->torque_per_pwm;  // both motors' torque
        e->w = (gs_adc - ta) * p->inv_I_rod;
    }
}
