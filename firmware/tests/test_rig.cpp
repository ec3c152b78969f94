/** @file test_rig.cpp  @brief Mode state machine and every safety rule. */
#include "testlib.h"
#include "rig_harness.h"
#include "../rwp/generated_params.h"
#include "../rwp/src/calib.h"

#include <limits>

static const float NaN = std::numeric_limits<float>::quiet_NaN();

/** Start a PD trial at upright and get it running. */
static void start_trial(Harness &h, uint32_t ms = 10000, uint8_t alloc = ALLOC_EQUAL_TORQUE)
{
    h.trial(LAW_PD, alloc, 0.5f, 15, 15, 0, 0, ms, 5.0f);
    h.ticks(h.adc_at_deg(2.0f), 260);
}

TEST(reset_motors_off_idle_and_reset_event)
{
    Harness h;
    CHECK_EQ(h.pwm1(), 0);
    CHECK_EQ(h.pwm2(), 0);
    CHECK_EQ(h.rig.mode, MODE_IDLE);
    CHECK_EQ(h.events(EV_RESET), 1);
    h.ticks(512, 3, false);
    MsgTelemetry t = h.last_telemetry();
    CHECK_EQ(t.mode, MODE_IDLE);
    CHECK_EQ(t.pwm1, 0);
    CHECK_EQ(t.pwm2, 0);
    CHECK_EQ(t.flags & FLAG_MOTORS_ENABLED, 0);
    CHECK_EQ(h.count(MSG_TELEMETRY), 3);  // telemetry every period, idle too
}

TEST(hello_reply_reports_compiled_limits)
{
    Harness h;
    h.send(MSG_HELLO, 0, 0);
    CHECK_EQ(h.count(MSG_HELLO_REPLY), 1);
    MsgHelloReply r;
    CHECK(unpack_hello_reply(h.out.back().payload, h.out.back().len, &r));
    CHECK_EQ(r.protocol, 3);
    CHECK_EQ(r.cal_source, CAL_BUILD);          // an erased EEPROM: the build's calibration
    CHECK_EQ(r.rate_hz, h.cfg.rate_hz);
    CHECK_EQ(r.adc_bits, 10);
    CHECK(r.v_max == 12.0f);
    CHECK(r.window_max_deg == h.cfg.lim.window_max_deg);
    CHECK_EQ(r.watchdog_ms, h.cfg.lim.watchdog_ms);
    CHECK(r.rad_per_count == h.cfg.rad_per_count);
}

TEST(heartbeat_acked_ok)
{
    Harness h;
    h.heartbeat();
    CHECK_EQ(h.last_ack_status(), ACK_OK);
}

TEST(drop_streams_motors_off_released_and_end)
{
    Harness h;
    h.drop(1000);
    CHECK_EQ(h.last_ack_status(), ACK_OK);
    h.ticks(700, 10);
    CHECK_EQ(h.last_telemetry().mode, MODE_DROP);
    CHECK_EQ(h.events(EV_RELEASED), 0);
    h.ticks(702, 10);  // 2 counts: still held
    CHECK_EQ(h.events(EV_RELEASED), 0);
    h.ticks(703, 1);   // 3 counts: released
    CHECK_EQ(h.events(EV_RELEASED), 1);
    CHECK(h.last_telemetry().flags & FLAG_RELEASED);
    h.ticks(600, 100);
    CHECK_EQ(h.events(EV_RELEASED), 1);  // once only
    CHECK_EQ(h.pwm1(), 0);
    CHECK_EQ(h.pwm2(), 0);
    h.ticks(600, 379);  // 500 periods = 1000 ms in all
    CHECK_EQ(h.events(EV_END), 0);
    h.ticks(600, 1);
    CHECK_EQ(h.events(EV_END), 1);
    CHECK_EQ(h.rig.mode, MODE_IDLE);
}

TEST(step_pre_then_voltage_then_end)
{
    Harness h;
    h.step(2, 6.0f, 100, 500);
    CHECK_EQ(h.last_ack_status(), ACK_OK);
    h.ticks(512, 50, true, 1234);  // pre_ms = 100 ms = 50 periods at 0 V
    CHECK_EQ(h.last_telemetry().pwm2, 0);
    CHECK_EQ(h.last_telemetry().flags & FLAG_MOTORS_ENABLED, 0);
    h.ticks(512, 1, true, 1234);
    MsgTelemetry t = h.last_telemetry();
    CHECK_EQ(t.pwm2, 128);
    CHECK_EQ(t.pwm1, 0);
    CHECK_EQ(t.aux, 1234);
    CHECK_EQ(t.mode, MODE_STEP);
    CHECK(t.flags & FLAG_MOTORS_ENABLED);
    h.ticks(512, 199, true, 1234);  // 250 periods = 500 ms driven so far
    CHECK_EQ(h.events(EV_END), 0);
    h.ticks(512, 1, true, 1234);
    CHECK_EQ(h.events(EV_END), 1);
    CHECK_EQ(h.pwm2(), 0);
    CHECK_EQ(h.rig.mode, MODE_IDLE);
}

TEST(step_negative_voltage_sign_on_pwm_and_aux)
{
    Harness h;
    h.step(1, -12.0f, 0, 100);
    h.ticks(512, 1, true, 50);
    CHECK_EQ(h.last_telemetry().pwm1, -255);
    CHECK_EQ(h.last_telemetry().aux, -50);
}

TEST(step_rejects_bad_values_and_limits)
{
    struct Case { uint8_t motor; float v; uint16_t pre; uint32_t ms; int status; };
    const Case cases[] = {
        {3, 1.0f, 0, 100, ACK_BAD_VALUE}, {0, 1.0f, 0, 100, ACK_BAD_VALUE},
        {1, NaN, 0, 100, ACK_BAD_VALUE},  {1, 1.0f, 200, 100, ACK_BAD_VALUE},
        {1, 12.01f, 0, 100, ACK_LIMIT},   {1, -13.0f, 0, 100, ACK_LIMIT},
        {1, std::numeric_limits<float>::infinity(), 0, 100, ACK_BAD_VALUE},
        {1, 1.0f, 0, 60001, ACK_LIMIT},   {1, 1.0f, 0, 0, ACK_BAD_VALUE},
        {1, 12.0f, 0, 60000, ACK_OK},
    };
    for (const Case &c : cases) {
        Harness h;
        h.step(c.motor, c.v, c.pre, c.ms);
        CHECK_EQ(h.last_ack_status(), c.status);
        CHECK_EQ(h.rig.mode, c.status == ACK_OK ? MODE_STEP : MODE_IDLE);
    }
}

TEST(trial_rejects_bad_values_and_limits)
{
    struct Case { uint8_t law, alloc; float w, g0, g2; uint32_t ms; float win; int status; };
    const Case cases[] = {
        {4, 0, 0.5f, 1, 0, 1000, 5, ACK_BAD_VALUE}, {0, 5, 0.5f, 1, 0, 1000, 5, ACK_BAD_VALUE},
        {0, 2, 1.5f, 1, 0, 1000, 5, ACK_BAD_VALUE}, {0, 0, 0.5f, NaN, 0, 1000, 5, ACK_BAD_VALUE},
        {1, 0, 0.5f, 1, 0, 1000, 5, ACK_BAD_VALUE},  // SMC with delta = 0
        {0, 0, 0.5f, 1, 0, 1000, NaN, ACK_BAD_VALUE}, {0, 0, 0.5f, 1, 0, 1000, -1, ACK_BAD_VALUE},
        {0, 0, 0.5f, 1, 0, 1000, 30.5f, ACK_LIMIT},  {0, 0, 0.5f, 1, 0, 70000, 5, ACK_LIMIT},
        {1, 2, 0.25f, 10, 0.1f, 60000, 30, ACK_OK},
        {3, 0, 0.5f, 1.84f, 0, 3000, 10, ACK_OK},     // the LQR (firmware 0.3.1): k_theta, k_theta_dot = 2
        {3, 0, 0.5f, NaN, 0, 3000, 10, ACK_BAD_VALUE},
    };
    for (const Case &c : cases) {
        Harness h;
        h.trial(c.law, c.alloc, c.w, c.g0, 2, c.g2, 0, c.ms, c.win);
        CHECK_EQ(h.last_ack_status(), c.status);
        CHECK_EQ(h.rig.mode, c.status == ACK_OK ? MODE_ARMED : MODE_IDLE);
    }
}

TEST(trial_rejects_bad_estimator_numbers)
{
    // v2 fields: kind, flags, gains inside the compiled-in bounds, fd low-pass in (0, 1]
    struct Case { uint8_t kind, flags; float k0, k1, k2, lp_a; int status; };
    const float big1 = 2.5f * (float)GEN_RATE_HZ, big2 = 2.5f * (float)GEN_RATE_HZ * (float)GEN_RATE_HZ;
    const Case cases[] = {
        {3, 0, 0.1f, 5, 25, 1, ACK_BAD_VALUE},  {2, 0x40, 0.1f, 5, 25, 1, ACK_BAD_VALUE},
        {2, 0x18, 0.1f, 5, 25, 1, ACK_BAD_VALUE},  // thdd source 3
        {2, 7, NaN, 5, 25, 1, ACK_BAD_VALUE},      {2, 7, 0.1f, NaN, 25, 1, ACK_BAD_VALUE},
        {2, 7, 0.1f, 5, NaN, 1, ACK_BAD_VALUE},    {2, 7, -0.1f, 5, 25, 1, ACK_BAD_VALUE},
        {2, 7, 1.5f, 5, 25, 1, ACK_BAD_VALUE},     {2, 7, 0.1f, big1, 25, 1, ACK_BAD_VALUE},
        {2, 7, 0.1f, 5, big2, 1, ACK_BAD_VALUE},   {0, 0, 0, 0, 0, 0, ACK_BAD_VALUE},
        {0, 0, 0, 0, 0, 1.5f, ACK_BAD_VALUE},      {0, 0, 0, 0, 0, NaN, ACK_BAD_VALUE},
        {0, 0, 0, 0, 0, 1, ACK_OK},                {1, 0x0B, 0.15f, 6, 130, 1, ACK_OK},
        {2, 0x0F, 0.14f, 5, 25, 1, ACK_OK},     {2, 0x2F, 0.14f, 5, 25, 1, ACK_OK},  // with rest
    };
    for (const Case &c : cases) {
        Harness h;
        h.est.kind = c.kind;
        h.est.flags = c.flags;
        h.est.K[0] = c.k0;
        h.est.K[1] = c.k1;
        h.est.K[2] = c.k2;
        h.est.lp_a = c.lp_a;
        h.trial(LAW_PD, ALLOC_EQUAL_TORQUE, 0.5f, 15, 15, 0, 0, 1000, 5.0f);
        CHECK_EQ(h.last_ack_status(), c.status);
        CHECK_EQ(h.rig.mode, c.status == ACK_OK ? MODE_ARMED : MODE_IDLE);
        if (c.status == ACK_OK) {
            CHECK_EQ(h.rig.estc.kind, c.kind);
            CHECK(h.rig.estc.K[1] == c.k1);
            CHECK(h.rig.estc.dz == ((c.flags & EST_FLAG_DEADZONE) ? 0.5f * h.cfg.rad_per_count : 0.0f));
        }
    }
}

TEST(armed_starts_only_when_held_still_inside_window)
{
    Harness h;
    h.trial(LAW_PD, ALLOC_EQUAL_TORQUE, 0.5f, 15, 15, 0, 0, 5000, 5.0f);
    CHECK_EQ(h.rig.mode, MODE_ARMED);
    // still but outside the 5 deg window: never starts, motors off
    h.ticks(h.adc_at_deg(8.0f), 400);
    CHECK_EQ(h.rig.mode, MODE_ARMED);
    CHECK_EQ(h.pwm1(), 0);
    // inside but moving 2 counts every 100 periods: never 0.5 s still
    const uint16_t a = h.adc_at_deg(1.0f);
    for (int k = 0; k < 6; k++) h.ticks((uint16_t)(a + (k % 2) * 2), 100);
    CHECK_EQ(h.rig.mode, MODE_ARMED);
    CHECK_EQ(h.events(EV_TRIAL_STARTED), 0);
    // inside with 1-count jitter for 0.5 s (250 periods): starts
    for (int k = 0; k < 249; k++) {
        if (k % 50 == 0) h.heartbeat();
        h.ticks((uint16_t)(a + (k % 2)), 1, false);
    }
    CHECK_EQ(h.rig.mode, MODE_ARMED);
    h.ticks(a, 2);
    CHECK_EQ(h.events(EV_TRIAL_STARTED), 1);
    CHECK_EQ(h.rig.mode, MODE_TRIAL);
    MsgTelemetry t = h.last_telemetry();
    CHECK_EQ(t.mode, MODE_TRIAL);
    CHECK(t.flags & FLAG_MOTORS_ENABLED);
    CHECK(t.pwm1 > 0);  // leaning +1 deg: wheels push back
}

TEST(trial_ends_after_duration_motors_off)
{
    Harness h;
    start_trial(h, 1000);
    CHECK_EQ(h.rig.mode, MODE_TRIAL);
    h.ticks(h.adc_at_deg(2.0f), 500);
    CHECK_EQ(h.events(EV_END), 1);
    CHECK_EQ(h.rig.mode, MODE_IDLE);
    CHECK_EQ(h.pwm1(), 0);
    CHECK_EQ(h.pwm2(), 0);
    CHECK_EQ(h.last_telemetry().pwm1, 0);
}

TEST(trial_angle_limit_beyond_window_max)
{
    Harness h;
    start_trial(h);
    h.ticks(h.adc_at_deg(29.0f), 5);  // outside the 5 deg start window: fine
    CHECK_EQ(h.rig.mode, MODE_TRIAL);
    CHECK(h.pwm1() != 0);
    h.ticks(h.adc_at_deg(-31.0f), 1);
    CHECK_EQ(h.events(EV_ANGLE_LIMIT), 1);
    CHECK_EQ(h.rig.mode, MODE_IDLE);
    CHECK_EQ(h.pwm1(), 0);
    CHECK_EQ(h.pwm2(), 0);
    CHECK_EQ(h.last_telemetry().pwm1, 0);
}

TEST(watchdog_stops_every_running_mode)
{
    for (int mode = 0; mode < 4; mode++) {
        Harness h;
        if (mode == 0) h.drop(60000);
        if (mode == 1) h.step(1, 6.0f, 0, 60000);
        if (mode == 2) h.trial(LAW_PD, 0, 0.5f, 15, 15, 0, 0, 60000, 5.0f);
        if (mode == 3) start_trial(h, 60000);
        h.ticks(512, 1000, true);  // heartbeats keep it alive for 2 s
        CHECK_EQ(h.events(EV_WATCHDOG), 0);
        CHECK(h.rig.mode != MODE_IDLE);
        h.ticks(512, 250, false);  // 500 ms silent: not yet (> watchdog_ms)
        CHECK_EQ(h.events(EV_WATCHDOG), 0);
        h.ticks(512, 2, false);
        CHECK_EQ(h.events(EV_WATCHDOG), 1);
        CHECK_EQ(h.rig.mode, MODE_IDLE);
        CHECK_EQ(h.pwm1(), 0);
        CHECK_EQ(h.pwm2(), 0);
    }
}

TEST(watchdog_not_armed_in_idle)
{
    Harness h;
    h.ticks(512, 2000, false);
    CHECK_EQ(h.events(EV_WATCHDOG), 0);
}

TEST(stop_turns_motors_off_at_once)
{
    Harness h;
    h.step(1, 12.0f, 0, 10000);
    h.ticks(512, 3);
    CHECK_EQ(h.pwm1(), 255);
    h.stop();  // between ticks: outputs change before the next period
    CHECK_EQ(h.last_ack_status(), ACK_OK);
    CHECK_EQ(h.pwm1(), 0);
    CHECK_EQ(h.rig.mode, MODE_IDLE);
}

TEST(bad_command_stops_motors)
{
    // unknown type, wrong length, BUSY: all answered and all stop the rig
    for (int k = 0; k < 4; k++) {
        Harness h;
        start_trial(h);
        CHECK(h.pwm1() != 0);
        const uint8_t junk[3] = {1, 2, 3};
        int want = ACK_BAD_FRAME;
        if (k == 0) h.send(0x55, 0, 0);
        if (k == 1) h.send(MSG_DROP, junk, 3);
        if (k == 2) h.send(MSG_HEARTBEAT, junk, 1);
        if (k == 3) { h.drop(1000); want = ACK_BUSY; }
        CHECK_EQ(h.last_ack_status(), want);
        CHECK_EQ(h.pwm1(), 0);
        CHECK_EQ(h.pwm2(), 0);
        CHECK_EQ(h.rig.mode, MODE_IDLE);
        h.ticks(512, 1);
        CHECK_EQ(h.last_telemetry().pwm1, 0);
    }
}

TEST(corrupt_frame_is_ignored_not_acked)
{
    Harness h;
    start_trial(h);
    uint8_t buf[FRAME_MAX_BYTES];
    const uint8_t n = frame_encode(buf, MSG_STOP, 200, 0, 0);
    buf[n - 1] ^= 0x01;
    h.clear();
    h.send_raw(std::vector<uint8_t>(buf, buf + n));
    CHECK_EQ(h.count(MSG_ACK), 0);
    CHECK_EQ(h.rig.mode, MODE_TRIAL);  // noise does not stop a trial; the watchdog covers a dead link
    CHECK_EQ(h.rig.rx.rejected, 1);
}

TEST(duplicate_seq_is_dropped)
{
    Harness h;
    h.heartbeat();
    h.seq--;  // resend the same SEQ
    h.clear();
    h.drop(1000);
    CHECK_EQ(h.count(MSG_ACK), 0);
    CHECK_EQ(h.rig.mode, MODE_IDLE);
    CHECK_EQ(h.rig.seq.dups, 1);
    h.drop(1000);
    CHECK_EQ(h.last_ack_status(), ACK_OK);
    h.seq = (uint8_t)(h.seq + 3);  // 3 frames lost in transit
    h.heartbeat();
    CHECK_EQ(h.rig.seq.lost, 3);
}

TEST(hello_resets_seq_reference)
{
    Harness h;
    h.seq = 0;
    h.send(MSG_HELLO, 0, 0);  // seq 0
    h.heartbeat();            // seq 1
    h.seq = 0;                // host restarted
    h.send(MSG_HELLO, 0, 0);
    CHECK_EQ(h.count(MSG_HELLO_REPLY), 2);
    CHECK_EQ(h.rig.seq.dups, 0);
}

TEST(host_cannot_raise_compiled_maxima)
{
    Harness h;
    const RigLimits before = h.cfg.lim;
    h.step(1, 100.0f, 0, 100);
    h.trial(LAW_PD, 0, 0.5f, 1e30f, 1e30f, 0, 0, 4000000000u, 89.0f);
    h.drop(0xFFFFFFFFu);
    CHECK_EQ(h.rig.mode, MODE_IDLE);
    CHECK(h.cfg.lim.v_max == before.v_max);
    CHECK(h.cfg.lim.window_max_deg == before.window_max_deg);
    CHECK_EQ(h.cfg.lim.duration_max_ms, before.duration_max_ms);
    CHECK_EQ(h.cfg.lim.watchdog_ms, before.watchdog_ms);
    CHECK(h.rig.cfg == &h.cfg);
    // huge but legal-size gains: the output still never exceeds 12 V
    h.trial(LAW_PD, 0, 0.5f, 1e30f, 1e30f, 0, 0, 1000, 5.0f);
    h.ticks(h.adc_at_deg(1.0f), 300);
    CHECK(h.pwm1() >= -255 && h.pwm1() <= 255);
    CHECK(h.pwm2() >= -255 && h.pwm2() <= 255);
}

TEST(telemetry_tick_wraps_mod_65536)
{
    Harness h;
    h.ticks(512, 65537, false);
    CHECK_EQ(h.last_telemetry().tick, 0);
    CHECK_EQ(h.rig.tick, 65537u);
}

TEST(telemetry_aux_is_thd_hat_in_mrad_s)
{
    Harness h;
    start_trial(h);
    h.ticks(h.adc_at_deg(2.0f), 1);
    const MsgTelemetry t = h.last_telemetry();
    CHECK_NEAR(t.aux, h.rig.est.x[1] * 1000.0f, 0.5);
}

TEST(truncated_frame_does_not_delay_a_stop)
{
    Harness h;
    h.step(1, 6.0f, 0, 10000);
    h.ticks(512, 2);
    const std::vector<uint8_t> head = {0xA5, 0x5A, 40, MSG_DROP, h.seq++};  // then the cable glitched
    h.send_raw(head);
    h.stop();
    CHECK_EQ(h.rig.mode, MODE_STEP);  // held back behind the partial frame
    h.ticks(512, 11, false);          // 20 ms of silence: not more than RIG_RX_GAP_MS
    CHECK_EQ(h.rig.mode, MODE_STEP);
    h.ticks(512, 1, false);           // 22 ms
    CHECK_EQ(h.rig.mode, MODE_IDLE);
    CHECK_EQ(h.pwm1(), 0);
}

TEST(calibration_stored_reported_and_kept_across_reset)
{
    Harness h;
    const float rpc = h.cfg.rad_per_count, up = h.cfg.upright_counts + 7.3f;
    h.cal_set(rpc, up);
    CHECK_EQ(h.last_ack_status(), ACK_OK);
    MsgHelloReply r = h.hello();
    CHECK_EQ(r.cal_source, CAL_EEPROM);
    CHECK(r.upright_counts == up && r.rad_per_count == rpc);
    h.reset();                                   // power cycle: RAM lost, EEPROM read back
    r = h.hello();
    CHECK_EQ(r.cal_source, CAL_EEPROM);
    CHECK(r.upright_counts == up);
    // the trial's angle uses it: the code 7 counts above the build's upright is about upright now
    h.trial(LAW_PD, ALLOC_EQUAL_TORQUE, 0.5f, 15, 15, 0, 0, 10000, 1.0f);
    h.ticks((uint16_t)(h.cfg.upright_counts + 7.0f), 260);
    CHECK_EQ(h.rig.mode, MODE_TRIAL);            // inside +-1 deg only with the stored upright
    h.stop();
    h.send(MSG_CAL_CLEAR, 0, 0);
    CHECK_EQ(h.last_ack_status(), ACK_OK);
    h.reset();
    r = h.hello();
    CHECK_EQ(r.cal_source, CAL_BUILD);
    CHECK(r.upright_counts == h.cfg.upright_counts);
}

/**
 * The rest's upright code (half a code either side) and "two codes away" (one and
 * a half) are codes of the calibration in force, not of the build's rad_per_count:
 * a pot of other turns has other codes. fd estimator, rod held still: rate 0 and the
 * law's angle is the ADC angle, so only the code decides. rest_exit = GEN_REST_EXIT.
 */
TEST(rest_inside_the_upright_code_of_the_calibration_in_force)
{
    CHECK(GEN_REST_EXIT > 1);  // else a single reading off the code ends a rest anyway
    for (int finer = 1; finer >= 0; finer--) {
        Harness h;
        const float rpc = h.cfg.rad_per_count;
        const uint16_t up = (uint16_t)h.cfg.upright_counts;  // a whole code: theta 0 exactly
        // finer: twice the counts a turn (one code is half a build code); else half as many
        h.cal_set(finer ? 0.5f * rpc : 2.0f * rpc, (float)up);
        CHECK_EQ(h.last_ack_status(), ACK_OK);
        h.est.kind = EST_FD;
        h.est.flags = EST_FLAG_REST;
        h.est.lp_a = 1.0f;
        h.est.K[0] = h.est.K[1] = h.est.K[2] = 0.0f;
        h.trial(LAW_PD, ALLOC_EQUAL_TORQUE, 0.5f, 15, 15, 0, 0, 10000, 5.0f);
        CHECK_EQ(h.last_ack_status(), ACK_OK);
        h.ticks(up, 260);                 // held still 500 ms: the trial starts, then rests
        CHECK_EQ(h.rig.mode, MODE_TRIAL);
        CHECK_EQ(h.rig.cs.rest, 1);       // its own upright code
        if (finer) {
            // one code off upright: half a build code, yet outside this rig's upright code
            h.stop();
            h.trial(LAW_PD, ALLOC_EQUAL_TORQUE, 0.5f, 15, 15, 0, 0, 10000, 5.0f);
            h.ticks(up + 1, 260);
            CHECK_EQ(h.rig.mode, MODE_TRIAL);
            CHECK_EQ(h.rig.cs.rest, 0);
            CHECK(h.pwm1() != 0 && h.pwm2() != 0);  // the law drives the rod back
        } else {
            // one code off: two build codes, but not two of this rig's codes away, so
            // a reading there is a noisy edge until rest_exit periods say otherwise
            h.ticks(up + 1, 1);
            CHECK_EQ(h.rig.cs.rest, 1);
            CHECK_EQ(h.pwm1(), 0);
            h.ticks(up + 1, GEN_REST_EXIT - 1);
            CHECK_EQ(h.rig.cs.rest, 0);
        }
    }
}

TEST(calibration_refused_busy_out_of_range_and_corrupt_record_ignored)
{
    Harness h;
    h.cal_set(NaN, 512.0f);
    CHECK_EQ(h.last_ack_status(), ACK_BAD_VALUE);
    h.cal_set(h.cfg.rad_per_count, 1024.0f);    // above a 10-bit ADC's top code
    CHECK_EQ(h.last_ack_status(), ACK_BAD_VALUE);
    h.cal_set(0.2f, 512.0f);                    // fewer than 63 counts a turn
    CHECK_EQ(h.last_ack_status(), ACK_BAD_VALUE);
    h.drop(1000);
    h.cal_set(h.cfg.rad_per_count, 500.0f);
    CHECK_EQ(h.last_ack_status(), ACK_BUSY);
    CHECK_EQ(h.eeprom[0], 0xFF);                // nothing written
    h.cal_set(h.cfg.rad_per_count, 500.0f);     // idle again (a rejected command stops the mode)
    CHECK_EQ(h.last_ack_status(), ACK_OK);
    h.eeprom[9] ^= 0x04u;                       // a bit of upright_counts flips in EEPROM
    h.reset();
    MsgHelloReply r = h.hello();
    CHECK_EQ(r.cal_source, CAL_BAD_RECORD);
    CHECK(r.upright_counts == h.cfg.upright_counts);
}
