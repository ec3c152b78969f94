/** @file estimator.cpp  @brief Fixed-gain CA estimator. */
#include "estimator.h"

void est_init(Estimator *e, float theta0_rad)
{
    e->x[0] = theta0_rad;
    e->x[1] = 0.0f;
    e->x[2] = 0.0f;
}

void est_step(Estimator *e, const EstParams *p, float z_rad, float u_known)
{
    const float Ts = p->Ts;
    const float th = e->x[0], thd = e->x[1], thdd = e->x[2];
    // predict x = F x + B u
    const float th_p = th + Ts * thd + 0.5f * Ts * Ts * thdd + p->B[0] * u_known;
    const float thd_p = thd + Ts * thdd + p->B[1] * u_known;
    const float thdd_p = thdd + p->B[2] * u_known;
    // update with the innovation of the angle measurement
    const float r = z_rad - th_p;
    e->x[0] = th_p + p->Kg[0] * r;
    e->x[1] = thd_p + p->Kg[1] * r;
    e->x[2] = thdd_p + p->Kg[2] * r;
}
