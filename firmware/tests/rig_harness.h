/**
 * @file rig_harness.h
 * @brief A fake host around the Rig logic: encodes commands into bytes,
 *        advances a fake clock, and decodes every frame the rig sends.
 */
#ifndef RWP_RIG_HARNESS_H
#define RWP_RIG_HARNESS_H

#include "../rwp/src/config.h"
#include "../rwp/src/frame.h"
#include "../rwp/src/messages.h"
#include "../rwp/src/rig.h"

#include <vector>

struct Harness {
    RigConfig cfg;
    EstConfig est;          // estimator the next trial() sends (default: the build's)
    Rig rig;
    FrameRx rx;             // decodes what the rig sends
    std::vector<Frame> out; // every frame the rig sent
    uint8_t seq = 0;        // host TX sequence
    uint32_t now_us = 0;
    uint32_t period_us;
    uint8_t eeprom[64];     // the rig's EEPROM (erased: 0xFF); outlives reset()

    Harness();
    /** Power-up again: RAM state lost, the EEPROM kept and read (as rwp.ino's setup). */
    void reset();
    void cal_set(float rad_per_count, float upright_counts);
    MsgHelloReply hello();
    void send(uint8_t type, const uint8_t *payload, uint8_t len);
    void send_raw(const std::vector<uint8_t> &bytes);
    void heartbeat() { send(MSG_HEARTBEAT, 0, 0); }
    void stop() { send(MSG_STOP, 0, 0); }
    void drop(uint32_t ms);
    void step(uint8_t motor, float volts, uint16_t pre_ms, uint32_t ms);
    void trial(uint8_t law, uint8_t alloc, float w, float g0, float g1, float g2,
               float g3, uint32_t ms, float window_deg);
    /** n control periods at `adc`, a heartbeat every 50 periods if hb. */
    void ticks(uint16_t adc, int n, bool hb = true, int16_t pulse = 0);

    // inspection
    int last_ack_status() const;        // -1 if none
    int count(uint8_t type) const;
    int events(uint8_t code) const;
    MsgTelemetry last_telemetry() const;
    int16_t pwm1() const { return rig.pwm1; }
    int16_t pwm2() const { return rig.pwm2; }
    uint16_t adc_at_deg(float deg) const;
    void clear() { out.clear(); }
};

#endif
