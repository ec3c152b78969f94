/** @file config.cpp  @brief RigConfig from the build-time headers. */
#include "config.h"
#include "../rig_config.h"

#include <string.h>

static_assert(RIG_RATE_HZ > 0 && RIG_RATE_HZ <= 2000, "control rate out of range");
static_assert(sizeof(RIG_ID) <= 9, "RIG_ID is at most 8 characters");

void rig_default_config(RigConfig *c)
{
    memset(c, 0, sizeof(*c));
    CtrlParams *p = &c->ctrl;
    p->G = GEN_G;
    p->I_eq = GEN_I_EQ;
    p->J1 = GEN_J1;
    p->J2 = GEN_J2;
    p->Cv = GEN_CV;
    p->Cc = GEN_CC;
    p->Cq = GEN_CQ;
    p->Ra = GEN_RA;
    p->Kt = GEN_KT;
    p->Ts = GEN_TS;
    // params.yaml may ask for a lower limit than the supply; never a higher one
    p->v_limit = (GEN_V_MAX < RIG_V_MAX) ? GEN_V_MAX : RIG_V_MAX;
    p->v_full_scale = RIG_V_MAX;
    p->integ_max = RIG_INTEG_MAX;

    ctrl_precompute(p);
    // the upright code and two codes away, in counts about the calibration (controller.py REST_*_COUNTS)
    p->rest_half_counts = GEN_REST_HALF_COUNTS;
    p->rest_far_counts = GEN_REST_FAR_COUNTS;
    p->rest_max_rate = GEN_REST_MAX_RATE;
    p->rest_enter = GEN_REST_ENTER;
    p->rest_exit = GEN_REST_EXIT;
    p->rest_offset_counts = GEN_REST_OFFSET_COUNTS;
    p->rest_block = GEN_REST_BLOCK;
    p->rest_flicker = GEN_REST_FLICKER;

    static const float F[9] = {GEN_KF_F0, GEN_KF_F1, GEN_KF_F2, GEN_KF_F3, GEN_KF_F4,
                               GEN_KF_F5, GEN_KF_F6, GEN_KF_F7, GEN_KF_F8};
    c->est.Ts = GEN_TS;
    c->est.rate = (float)GEN_RATE_HZ;
    memcpy(c->est.F, F, sizeof(F));
    c->est.B[0] = GEN_KF_B0;
    c->est.B[1] = GEN_KF_B1;
    c->est.B[2] = GEN_KF_B2;
    c->est.cv_rod = GEN_KF_CV_ROD;
    c->est.cc_rod = GEN_KF_CC_ROD;
    c->est.cq_rod = GEN_KF_CQ_ROD;
    c->est.has_cq = GEN_KF_CQ_ROD != 0.0f;

    // the build's default estimator (params.yaml); every TRIAL sends its own
    EstConfig *d = &c->est_default;
    d->kind = GEN_EST_KIND;
    d->flags = GEN_EST_FLAGS;
    const uint8_t model = (GEN_EST_KIND == EST_KALMAN_MODEL);
    d->K[0] = model ? GEN_KF_K_MODEL0 : GEN_KF_K_KALMAN0;
    d->K[1] = model ? GEN_KF_K_MODEL1 : GEN_KF_K_KALMAN1;
    d->K[2] = model ? GEN_KF_K_MODEL2 : GEN_KF_K_KALMAN2;
    d->lp_a = GEN_LP_A;
    d->dz = (GEN_EST_FLAGS & EST_FLAG_DEADZONE) ? 0.5f * RIG_RAD_PER_COUNT : 0.0f;
    ctrl_rest_scale(p, RIG_RAD_PER_COUNT, d);  // the build's calibration; a TRIAL rescales

    c->lim.v_max = RIG_V_MAX;
    c->lim.window_max_deg = RIG_WINDOW_MAX_DEG;
    c->lim.duration_max_ms = RIG_DURATION_MAX_MS;
    c->lim.watchdog_ms = RIG_WATCHDOG_MS;
    c->lim.kf_k_max[0] = RIG_KF_K0_MAX;
    c->lim.kf_k_max[1] = RIG_KF_K1_MAX;
    c->lim.kf_k_max[2] = RIG_KF_K2_MAX;

    c->rad_per_count = RIG_RAD_PER_COUNT;
    c->upright_counts = RIG_UPRIGHT_COUNTS;
    c->rate_hz = RIG_RATE_HZ;
    c->adc_bits = RIG_ADC_BITS;
    memcpy(c->rig_id, RIG_ID, sizeof(RIG_ID) - 1u);  // rest stays NUL
    c->fw[0] = RWP_FW_MAJOR;
    c->fw[1] = RWP_FW_MINOR;
    c->fw[2] = RWP_FW_PATCH;
    c->has_pulse = RIG_HAS_PULSE_INPUT;
    c->still_ms = RIG_STILL_MS;
    c->still_counts = RIG_STILL_COUNTS;
    c->release_counts = RIG_RELEASE_COUNTS;
    c->rx_gap_ms = RIG_RX_GAP_MS;
}
