/** @file test_control.cpp  @brief Laws, allocation, volts/PWM, estimator, pulse, relay. */
#include "testlib.h"

#include "../rwp/generated_params.h"
#include "../rwp/src/config.h"
#include "../rwp/src/control.h"
#include "../rwp/src/estimator.h"
#include "../rwp/src/messages.h"
#include "../rwp/src/motor.h"
#include "../rwp/src/pulse.h"
#include "../rwp/src/rig.h"

#include <cmath>
#include <cstdlib>
#include <limits>

namespace {
RigConfig cfg()
{
    RigConfig c;
    rig_default_config(&c);
    return c;
}
LawConfig law(uint8_t l, uint8_t a, float g0, float g1, float g2 = 0, float g3 = 0, float w = 0.5f)
{
    LawConfig c;
    c.law = l;
    c.alloc = a;
    c.weight = w;
    c.g[0] = g0;
    c.g[1] = g1;
    c.g[2] = g2;
    c.g[3] = g3;
    return c;
}
}  // namespace

TEST(friction_sign_zero_is_zero_and_odd)
{
    const RigConfig c = cfg();
    CHECK(friction_hat(&c.ctrl, 0.0f) == 0.0f);
    CHECK_NEAR(friction_hat(&c.ctrl, 2.0f), 2.0 * c.ctrl.Cv + c.ctrl.Cc, 1e-7);
    CHECK(friction_hat(&c.ctrl, -2.0f) == -friction_hat(&c.ctrl, 2.0f));
}

TEST(friction_with_drag_adds_cq_thd_abs_thd_and_stays_odd)
{
    RigConfig c = cfg();
    c.ctrl.Cq = 0.003f;  // N m s^2/rad^2
    ctrl_precompute(&c.ctrl);
    CHECK(c.ctrl.has_cq);
    CHECK(friction_hat(&c.ctrl, 0.0f) == 0.0f);
    // sgn(thd)(Cv |thd| + Cc) + Cq thd |thd| at 3 rad/s; float32 rounding of a few terms
    const double want = 3.0 * c.ctrl.Cv + c.ctrl.Cc + 0.003 * 9.0;
    CHECK_NEAR(friction_hat(&c.ctrl, 3.0f), want, 1e-6 * want);
    CHECK(friction_hat(&c.ctrl, -3.0f) == -friction_hat(&c.ctrl, 3.0f));
}

TEST(pd_at_rest_upright_commands_nothing)
{
    const RigConfig c = cfg();
    LawConfig l = law(LAW_PD, ALLOC_EQUAL_TORQUE, 15, 15);
    CtrlState s = {0.0f, 0, 0, 0, 0};
    CtrlOut o;
    ctrl_step(&c.ctrl, &l, 0.0f, 0.0f, &s, &o);
    CHECK(o.u == 0.0f);
    CHECK_EQ(o.pwm1, 0);
    CHECK_EQ(o.pwm2, 0);
}

TEST(pd_matches_eq15_by_hand)
{
    const RigConfig c = cfg();
    LawConfig l = law(LAW_PD, ALLOC_EQUAL_TORQUE, 15, 15);
    CtrlState s = {0.0f, 0, 0, 0, 0};
    const double th = 0.05, thd = -0.2;
    const double fr = -(c.ctrl.Cv * 0.2 + c.ctrl.Cc);
    const double u = c.ctrl.G * std::sin(th) - fr + 15 * th + 15 * thd;
    CHECK_NEAR(law_demand(&c.ctrl, &l, 0.05f, -0.2f, &s), u, 1e-5 * std::fabs(u) + 1e-7);
}

TEST(smc_saturates_outside_boundary_layer)
{
    const RigConfig c = cfg();
    LawConfig l = law(LAW_SMC, ALLOC_EQUAL_TORQUE, 10, 2, 0.1f);
    CtrlState s = {0.0f, 0, 0, 0, 0};
    // sigma = 0 + 2*0.3 = 0.6 >> delta: sat = 1
    const double u = c.ctrl.G * std::sin(0.3) + c.ctrl.I_eq * (0 + 10 * 1.0);
    CHECK_NEAR(law_demand(&c.ctrl, &l, 0.3f, 0.0f, &s), u, 1e-6);
    CHECK(sat_unit(5.0f) == 1.0f);
    CHECK(sat_unit(-5.0f) == -1.0f);
    CHECK(sat_unit(0.25f) == 0.25f);
}

TEST(pid_integrator_accumulates_and_clamps)
{
    const RigConfig c = cfg();
    LawConfig l = law(LAW_PID, ALLOC_EQUAL_TORQUE, 0, 1, 0, 0);
    CtrlState s = {0.0f, 0, 0, 0, 0};
    law_demand(&c.ctrl, &l, 0.5f, 0.0f, &s);
    CHECK_NEAR(s.integ, 0.5 * c.ctrl.Ts, 1e-9);
    for (int k = 0; k < 100000; k++) law_demand(&c.ctrl, &l, 0.5f, 0.0f, &s);
    CHECK(s.integ == c.ctrl.integ_max);
    for (int k = 0; k < 100000; k++) law_demand(&c.ctrl, &l, -0.5f, 0.0f, &s);
    CHECK(s.integ == -c.ctrl.integ_max);
}

/* Each law reads each gain from the slot generated_params.h names for it (GEN_GAIN_<LAW>_<NAME>,
 * from pipeline/control/controller.py GAIN_SLOTS): distinct values in every slot, the law's
 * formula by hand with the named gains. A law reading a slot the header gives another gain
 * (the two sides' orders disagreeing) gets another value. Tolerance: float32 rounding of a
 * few terms (relative 1e-5). */
TEST(laws_read_each_gain_from_the_slot_the_header_names)
{
    const RigConfig c = cfg();
    const double th = 0.05, thd = -0.2;
    const double comp = c.ctrl.G * std::sin(th) + (c.ctrl.Cv * 0.2 + c.ctrl.Cc);  // G sin - fr(thd < 0)
    CtrlState s = {0.0f, 0, 0, 0, 0};
    LawConfig l = law(LAW_PD, ALLOC_EQUAL_TORQUE, 0, 0);
    l.g[GEN_GAIN_PD_KP] = 7.0f;
    l.g[GEN_GAIN_PD_KD] = 3.0f;
    double u = comp + 7.0 * th + 3.0 * thd;
    CHECK_NEAR(law_demand(&c.ctrl, &l, 0.05f, -0.2f, &s), u, 1e-5 * std::fabs(u));

    l = law(LAW_SMC, ALLOC_EQUAL_TORQUE, 0, 0);
    l.g[GEN_GAIN_SMC_ETA] = 10.0f;
    l.g[GEN_GAIN_SMC_GAMMA] = 2.0f;
    l.g[GEN_GAIN_SMC_DELTA] = 0.5f;   // sigma = thd + gamma th = -0.1: inside the layer, sat = -0.2
    u = comp + c.ctrl.I_eq * (2.0 * thd + 10.0 * (-0.1 / 0.5));
    CHECK_NEAR(law_demand(&c.ctrl, &l, 0.05f, -0.2f, &s), u, 1e-5 * std::fabs(u));

    l = law(LAW_PID, ALLOC_EQUAL_TORQUE, 0, 0);
    l.g[GEN_GAIN_PID_KP] = 30.0f;
    l.g[GEN_GAIN_PID_KI] = 5.0f;
    l.g[GEN_GAIN_PID_KD] = 2.0f;
    l.g[GEN_GAIN_PID_FEEDFORWARD] = 1.0f;
    s.integ = 0.0f;
    u = 30.0 * th + 5.0 * (th * c.ctrl.Ts) + 2.0 * thd + comp;  // one period integrated
    CHECK_NEAR(law_demand(&c.ctrl, &l, 0.05f, -0.2f, &s), u, 1e-5 * std::fabs(u));

    l = law(LAW_LQR, ALLOC_EQUAL_TORQUE, 0, 0);
    l.g[GEN_GAIN_LQR_K_THETA] = 1.84f;
    l.g[GEN_GAIN_LQR_K_THETA_DOT] = 0.31f;
    u = 1.84 * th + 0.31 * thd;
    CHECK_NEAR(law_demand(&c.ctrl, &l, 0.05f, -0.2f, &s), u, 1e-5 * std::fabs(u));

    // every law's slots are distinct and inside the TRIAL's four
    const int pd[] = {GEN_GAIN_PD_KP, GEN_GAIN_PD_KD};
    const int smc[] = {GEN_GAIN_SMC_ETA, GEN_GAIN_SMC_GAMMA, GEN_GAIN_SMC_DELTA};
    const int pid[] = {GEN_GAIN_PID_KP, GEN_GAIN_PID_KI, GEN_GAIN_PID_KD, GEN_GAIN_PID_FEEDFORWARD};
    const int lqr[] = {GEN_GAIN_LQR_K_THETA, GEN_GAIN_LQR_K_THETA_DOT};
    const int *slots[] = {pd, smc, pid, lqr};
    const int n[] = {2, 3, 4, 2};
    for (int k = 0; k < 4; k++) {
        unsigned seen = 0;
        for (int i = 0; i < n[k]; i++) {
            CHECK(slots[k][i] >= 0 && slots[k][i] < GEN_GAIN_SLOTS);
            CHECK(!(seen & (1u << slots[k][i])));
            seen |= 1u << slots[k][i];
        }
    }
}

TEST(allocation_delivers_the_demand)
{
    const RigConfig c = cfg();
    const float u = 0.037f;
    for (uint8_t a = ALLOC_EQUAL_TORQUE; a <= ALLOC_WHEEL2; a++) {
        LawConfig l = law(LAW_PD, a, 0, 0, 0, 0, 0.3f);
        float add = 0, bdd = 0;
        uint8_t unpowered = 9;
        allocate(&c.ctrl, &l, u, &add, &bdd, &unpowered);
        CHECK_NEAR(c.ctrl.J1 * add + c.ctrl.J2 * bdd, u, 1e-7);
        CHECK_EQ(unpowered, a == ALLOC_WHEEL1 ? 2 : (a == ALLOC_WHEEL2 ? 1 : 0));
    }
    LawConfig eq = law(LAW_PD, ALLOC_EQUAL_ACCEL, 0, 0);
    float add = 0, bdd = 0;
    uint8_t un = 0;
    allocate(&c.ctrl, &eq, u, &add, &bdd, &un);
    CHECK(add == bdd);
}

TEST(single_wheel_allocation_leaves_other_motor_unpowered)
{
    const RigConfig c = cfg();
    for (uint8_t a = ALLOC_WHEEL1; a <= ALLOC_WHEEL2; a++) {
        LawConfig l = law(LAW_PD, a, 15, 15);
        CtrlState s = {0.0f, 0, 0, 0, 0};
        CtrlOut o;
        ctrl_step(&c.ctrl, &l, 0.1f, 0.3f, &s, &o);
        if (a == ALLOC_WHEEL1) {
            CHECK(o.T2 == 0.0f);
            CHECK_EQ(o.pwm2, 0);
            CHECK(o.pwm1 != 0);
        } else {
            CHECK(o.T1 == 0.0f);
            CHECK_EQ(o.pwm1, 0);
            CHECK(o.pwm2 != 0);
        }
    }
}

TEST(pwm_rounds_half_away_from_zero_and_clamps)
{
    const RigConfig c = cfg();
    const float v_per = c.ctrl.v_full_scale / 255.0f;
    CHECK_EQ(volts_to_pwm(&c.ctrl, 0.0f), 0);
    CHECK_EQ(volts_to_pwm(&c.ctrl, 6.0f), 128);   // 127.5 -> 128
    CHECK_EQ(volts_to_pwm(&c.ctrl, -6.0f), -128);
    CHECK_EQ(volts_to_pwm(&c.ctrl, 0.4f * v_per), 0);
    CHECK_EQ(volts_to_pwm(&c.ctrl, -0.4f * v_per), 0);
    CHECK_EQ(volts_to_pwm(&c.ctrl, 0.6f * v_per), 1);
    CHECK_EQ(volts_to_pwm(&c.ctrl, 12.0f), 255);
    CHECK_EQ(volts_to_pwm(&c.ctrl, 1e9f), 255);
    CHECK_EQ(volts_to_pwm(&c.ctrl, -1e9f), -255);
    CHECK_EQ(volts_to_pwm(&c.ctrl, std::numeric_limits<float>::quiet_NaN()), 0);
}

TEST(voltage_never_above_12V_whatever_the_inputs)
{
    const RigConfig c = cfg();
    CHECK(c.ctrl.v_limit <= 12.0f);
    CHECK(c.ctrl.v_limit <= c.lim.v_max);
    std::srand(12345);  // seeded
    const float big[] = {0.0f, 1e-3f, 1.0f, 1e3f, 1e30f, -1e30f,
                         std::numeric_limits<float>::infinity(),
                         std::numeric_limits<float>::quiet_NaN()};
    for (int k = 0; k < 20000; k++) {
        LawConfig l = law((uint8_t)(k % 3), (uint8_t)((k / 3) % 5),
                          big[std::rand() % 8], big[std::rand() % 8],
                          0.01f + (float)(std::rand() % 100), big[std::rand() % 8],
                          (float)(std::rand() % 101) / 100.0f);
        CtrlState s = {0.0f, 0, 0, 0, 0};
        CtrlOut o;
        const float th = ((float)(std::rand() % 2001) - 1000.0f) * 1e-3f;
        const float thd = big[std::rand() % 8] * ((std::rand() & 1) ? 1.0f : -1.0f);
        ctrl_step(&c.ctrl, &l, th, thd, &s, &o);
        CHECK(std::fabs(o.V1) <= 12.0f);
        CHECK(std::fabs(o.V2) <= 12.0f);
        CHECK(o.pwm1 >= -255 && o.pwm1 <= 255);
        CHECK(o.pwm2 >= -255 && o.pwm2 <= 255);
    }
}

/** A kalman-kind config with the build's gains, linear update, law on the ADC angle. */
static EstConfig kalman_cfg(uint8_t kind)
{
    EstConfig k;
    k.kind = kind;
    k.flags = 0;
    k.K[0] = (kind == EST_KALMAN_MODEL) ? GEN_KF_K_MODEL0 : GEN_KF_K_KALMAN0;
    k.K[1] = (kind == EST_KALMAN_MODEL) ? GEN_KF_K_MODEL1 : GEN_KF_K_KALMAN1;
    k.K[2] = (kind == EST_KALMAN_MODEL) ? GEN_KF_K_MODEL2 : GEN_KF_K_KALMAN2;
    k.lp_a = 1.0f;
    k.dz = 0.0f;
    k.rest_half = k.rest_far = k.rest_offset = 0.0f;  // no EST_FLAG_REST: unused
    return k;
}

TEST(estimator_tracks_a_ramp_and_holds_still)
{
    const RigConfig c = cfg();
    const EstConfig k = kalman_cfg(EST_KALMAN);
    Estimator e;
    float thd, thdd, th;
    est_init(&e, 0.1f);
    for (int i = 0; i < 500; i++) est_step(&e, &c.est, &k, 0.1f, &thd, &thdd, &th);
    CHECK_NEAR(e.x[0], 0.1, 1e-6);
    CHECK_NEAR(e.x[1], 0.0, 1e-4);
    // theta = 0.5 rad/s * t: the CA model follows a ramp without bias (float32 sums of
    // 1500 steps: 1e-3 rad/s)
    est_init(&e, 0.0f);
    for (int i = 1; i <= 1500; i++) est_step(&e, &c.est, &k, 0.5f * c.est.Ts * (float)i, &thd, &thdd, &th);
    CHECK_NEAR(thd, 0.5, 1e-3);
}

TEST(estimator_known_input_moves_only_the_model_aided_filter)
{
    const RigConfig c = cfg();
    for (uint8_t kind = EST_KALMAN; kind <= EST_KALMAN_MODEL; kind++) {
        const EstConfig k = kalman_cfg(kind);
        Estimator a, b;
        float thd, thdd, th;
        est_init(&a, 0.2f);
        est_init(&b, 0.2f);
        b.w = 5.0f;
        est_step(&a, &c.est, &k, 0.21f, &thd, &thdd, &th);
        est_step(&b, &c.est, &k, 0.21f, &thd, &thdd, &th);
        const bool same = a.x[0] == b.x[0] && a.x[1] == b.x[1] && a.x[2] == b.x[2];
        CHECK(same == (kind == EST_KALMAN));
    }
}

TEST(estimator_dead_zone_ignores_a_code_that_agrees_with_the_prediction)
{
    const RigConfig c = cfg();
    EstConfig k = kalman_cfg(EST_KALMAN);
    k.dz = 0.5f * c.rad_per_count;
    Estimator e;
    float thd, thdd, th;
    est_init(&e, 0.0f);
    // a reading 0.4 codes away lies inside the cell around the prediction: no correction
    est_step(&e, &c.est, &k, 0.4f * c.rad_per_count, &thd, &thdd, &th);
    CHECK(e.x[0] == 0.0f && e.x[1] == 0.0f && e.x[2] == 0.0f);
    k.flags = EST_FLAG_LAW_THETA;
    est_step(&e, &c.est, &k, 1.5f * c.rad_per_count, &thd, &thdd, &th);
    CHECK(thd > 0.0f);
    CHECK(th == e.x[0]);  // the law sees the estimator's angle
}

TEST(estimator_friction_holds_a_rod_at_rest_inside_the_stick_zone)
{
    const RigConfig c = cfg();
    EstConfig k = kalman_cfg(EST_KALMAN_MODEL);
    k.flags = EST_FLAG_FRICTION;
    k.dz = 0.5f * c.rad_per_count;
    Estimator e;
    float thd, thdd, th;
    est_init(&e, 0.0f);
    e.w = 0.5f * c.est.cc_rod;  // less than Coulomb friction can hold
    for (int i = 0; i < 100; i++) est_step(&e, &c.est, &k, 0.0f, &thd, &thdd, &th);
    CHECK(thd == 0.0f && e.x[0] == 0.0f);
    k.flags = 0;  // without friction in the prediction the same input moves the estimate
    est_init(&e, 0.0f);
    e.w = 0.5f * c.est.cc_rod;
    est_step(&e, &c.est, &k, 0.0f, &thd, &thdd, &th);
    CHECK(thd > 0.0f);
}

TEST(fd_estimate_is_the_difference_quotient_low_passed)
{
    const RigConfig c = cfg();
    EstConfig k = kalman_cfg(EST_FD);
    Estimator e;
    float thd, thdd, th;
    est_init(&e, 0.0f);
    est_step(&e, &c.est, &k, 0.01f, &thd, &thdd, &th);
    CHECK_NEAR(thd, 0.01 / c.est.Ts, 1e-4);
    CHECK_NEAR(thdd, 0.01 / c.est.Ts / c.est.Ts, 1e-1);
    k.lp_a = 0.25f;
    est_init(&e, 0.0f);
    est_step(&e, &c.est, &k, 0.01f, &thd, &thdd, &th);
    CHECK_NEAR(thd, 0.25 * 0.01 / c.est.Ts, 1e-4);
}

TEST(adc_to_theta_uses_calibration)
{
    CHECK(adc_to_theta(512, 512.0f, 0.01f) == 0.0f);
    CHECK_NEAR(adc_to_theta(522, 512.0f, 0.01f), 0.1, 1e-7);
    CHECK_NEAR(adc_to_theta(0, 511.5f, 0.01f), -5.115, 1e-6);
}

TEST(pulse_speed_from_period)
{
    // one pulse per rev every 10 ms = 628.3 rad/s -> 6283 (0.1 rad/s)
    CHECK_EQ(pulse_speed_aux(10000, 1000, 1, 500000, 1), 6283);
    CHECK_EQ(pulse_speed_aux(10000, 1000, 1, 500000, -1), -6283);
    CHECK_EQ(pulse_speed_aux(0, 1000, 1, 500000, 1), 0);        // no pulse yet
    CHECK_EQ(pulse_speed_aux(10000, 600000, 1, 500000, 1), 0);  // timed out
    CHECK_EQ(pulse_speed_aux(10000, 20000, 1, 500000, 1), 3142); // slowing: bounded
    CHECK_EQ(pulse_speed_aux(10, 1, 1, 500000, 1), 32767);      // saturates
}

TEST(relay_follows_the_sign_through_zero)
{
    // the sketch's sequence: relay where it is, each command's position kept for the next
    const int16_t cmd[] = {-33, 0, 17, 0, 0, -5, -5, 0, -1, 255, 0, 0, -255};
    const uint8_t want[] = {1, 1, 0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1};
    uint8_t relay = 0;  // setup(): LOW
    for (unsigned i = 0; i < sizeof cmd / sizeof cmd[0]; i++) {
        relay = motor_relay_neg(cmd[i], relay);
        CHECK_EQ(relay, want[i]);
    }
    // a PWM of 0 never moves the relay, whichever way it is
    CHECK_EQ(motor_relay_neg(0, 0), 0);
    CHECK_EQ(motor_relay_neg(0, 1), 1);
}

TEST(ms_to_ticks_rounds_up_without_16bit_overflow)
{
    CHECK_EQ(rig_ms_to_ticks(60000u, 500), 30000u);
    CHECK_EQ(rig_ms_to_ticks(60000u, 2000), 120000u);
    CHECK_EQ(rig_ms_to_ticks(1u, 500), 1u);
    CHECK_EQ(rig_ms_to_ticks(3u, 500), 2u);
    CHECK_EQ(rig_ms_to_ticks(0u, 500), 0u);
    CHECK_EQ(rig_ms_to_ticks(4294967u, 1000), 4294967u);
}

TEST(sin_rod_matches_sin_within_float32_rounding)
{
    // |x| <= 0.8 rad: the polynomial; the first omitted term is 2e-10, so the error is the
    // float32 rounding of a few products: within 4 ulp of |sin x| (+ 1e-12 near 0)
    for (int i = -2000; i <= 2000; i++) {
        const float x = 0.0005f * (float)i;
        const double ref = std::sin((double)x);
        CHECK_NEAR(sin_rod(x), ref, 4.0 * 6e-8 * std::fabs(ref) + 1e-12);
    }
    CHECK(sin_rod(2.0f) == sinf(2.0f));  // beyond: the library's
}
