/** @file estimator.cpp  @brief fd and fixed-gain Kalman estimates (controller.py). */
#include "estimator.h"

#include <math.h>

void est_init(Estimator *e, float theta0_rad)
{
    e->x[0] = theta0_rad;
    e->x[1] = 0.0f;
    e->x[2] = 0.0f;
    e->w = 0.0f;
    e->thm_prev = theta0_rad;
    e->thd_lp = 0.0f;
    e->thd_prev = 0.0f;
}

/** kf_predict: F x + B w, with friction and its stick zone if enabled. */
static void predict(const Estimator *e, const EstParams *p, const EstConfig *c, float out[3])
{
    const float x0 = e->x[0], x1 = e->x[1], x2 = e->x[2];
    const float *F = p->F;
    const uint8_t model = (c->kind == EST_KALMAN_MODEL);
    const float w = model ? e->w : 0.0f;
    const float b0 = model ? p->B[0] : 0.0f, b1 = model ? p->B[1] : 0.0f,
                b2 = model ? p->B[2] : 0.0f;
    if (F[0] == 1.0f && F[3] == 0.0f && F[4] == 1.0f && F[6] == 0.0f && F[7] == 0.0f && F[8] == 1.0f) {
        // the constant-acceleration form (models.py transition): the same sums without the
        // products by 1 and 0, which are exact, so the result is bit-identical
        out[0] = x0 + F[1] * x1 + F[2] * x2 + b0 * w;
        out[1] = x1 + F[5] * x2 + b1 * w;
        out[2] = x2 + b2 * w;
    } else {
        out[0] = F[0] * x0 + F[1] * x1 + F[2] * x2 + b0 * w;
        out[1] = F[3] * x0 + F[4] * x1 + F[5] * x2 + b1 * w;
        out[2] = F[6] * x0 + F[7] * x1 + F[8] * x2 + b2 * w;
    }
    if (!model || !(c->flags & EST_FLAG_FRICTION)) return;
    const float cvr = p->cv_rod, ccr = p->cc_rod, ts = p->Ts;
    if (cvr == 0.0f && ccr == 0.0f && !p->has_cq) return;
    const float net = w + x2;
    if (x1 == 0.0f && fabsf(net) <= ccr) {  // at rest, inside the stick zone
        out[0] = x0;
        out[1] = 0.0f;
        return;
    }
    const float s = (x1 > 0.0f || (x1 == 0.0f && net > 0.0f)) ? 1.0f : -1.0f;
    const float a1 = fabsf(x1);
    // |friction| at x1; the drag (Cv + Cq |x1|) |x1| costs one multiply-add, nothing without it
    const float cv = p->has_cq ? cvr + p->cq_rod * a1 : cvr;
    const float fm = cv * a1 + ccr;
    const float acc = net - s * fm;
    const float x1n = x1 + acc * ts;
    if (x1n * s < 0.0f && fabsf(net) <= fm) {  // stops within the period
        const float t_stop = -x1 / acc;
        out[0] = x0 + 0.5f * x1 * t_stop;
        out[1] = 0.0f;
        return;
    }
    out[0] = x0 + x1 * ts + 0.5f * acc * ts * ts;
    out[1] = x1n;
}

void est_step(Estimator *e, const EstParams *p, const EstConfig *c, float z_rad,
              float *thd_hat, float *thdd_est, float *theta_law)
{
    *theta_law = z_rad;
    if (c->kind == EST_FD) {
        const float fd = (z_rad - e->thm_prev) * p->rate;
        e->thd_lp += c->lp_a * (fd - e->thd_lp);
        *thd_hat = e->thd_lp;
        *thdd_est = (*thd_hat - e->thd_prev) * p->rate;
    } else {
        float pr[3];
        predict(e, p, c, pr);
        float r = z_rad - pr[0];
        const float dz = c->dz;
        if (dz > 0.0f) {
            // the code says only that theta lies within +-dz of z: correct by how far
            // the prediction lies outside that cell
            r = (r > dz) ? r - dz : ((r < -dz) ? r + dz : 0.0f);
        }
        e->x[0] = pr[0] + c->K[0] * r;
        e->x[1] = pr[1] + c->K[1] * r;
        e->x[2] = pr[2] + c->K[2] * r;
        *thd_hat = e->x[1];
        *thdd_est = e->x[2];
        if (c->flags & EST_FLAG_LAW_THETA) *theta_law = e->x[0];
    }
    e->thm_prev = z_rad;
    e->thd_prev = *thd_hat;
}
