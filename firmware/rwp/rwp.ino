/**
 * @file rwp.ino
 * @brief Thin Arduino I/O layer of the two-reaction-wheel pendulum rig.
 *
 * Everything that decides anything lives in src/ (plain C++, host-tested);
 * this file only moves bytes and samples: Serial at 250000, analogRead(A0),
 * analogWrite PWM + direction relays, the optional pulse input on pin 2, and
 * the fixed-rate schedule (micros(), RIG_RATE_HZ, default 500 Hz).
 */
#include <avr/eeprom.h>

#include "rig_config.h"
#include "src/calib.h"
#include "src/config.h"
#include "src/motor.h"
#include "src/pulse.h"
#include "src/rig.h"

static const uint32_t PERIOD_US = 1000000UL / RIG_RATE_HZ;
/** Room a received frame's answer needs in the TX buffer (an ACK: 7 + 3 bytes).
 *  Bytes are read only while it is there, so answering never blocks the loop. */
static const int TX_RESERVE = 10;

#if RIG_TIMING_MARKERS
/* For the simulator's cycle counts (firmware/simavr): one `out` each, 1 cycle. */
#define RIG_MARK(v) (GPIOR0 = (v))
#define RIG_MARK_RX(b) (GPIOR1 = (b))
#else
#define RIG_MARK(v) ((void)0)
#define RIG_MARK_RX(b) ((void)0)
#endif

static RigConfig g_cfg;
static Rig g_rig;
static uint32_t g_next_us;
static int16_t g_written1, g_written2;  // PWM currently on the pins
static uint8_t g_relay1, g_relay2;      // direction relays' positions (1: negative)
static uint16_t g_tx_dropped;           // telemetry frames skipped (link full)
static uint16_t g_overruns;             // periods started late by > 1 period

#if RIG_HAS_PULSE_INPUT
static volatile uint32_t g_pulse_last_us;
static volatile uint32_t g_pulse_period_us;

static void on_pulse()
{
    const uint32_t now = micros();
    g_pulse_period_us = now - g_pulse_last_us;
    g_pulse_last_us = now;
}
#endif

/** Frame sink: telemetry is skipped when it would leave no room for an answer. */
static void serial_sink(void *ctx, const uint8_t *bytes, uint8_t len, uint8_t droppable)
{
    (void)ctx;
    if (droppable && Serial.availableForWrite() < (int)len + TX_RESERVE) {  // answers first
        g_tx_dropped++;
        return;
    }
    Serial.write(bytes, len);
}

/** Write one motor: magnitude to PWM, sign to the relay (PWM off while switching).
 *  The relay is compared with where it is, not with the last PWM's sign: a
 *  command through 0 (-33, 0, +17) must still switch it. */
static void write_motor(uint8_t pwm_pin, uint8_t dir_pin, int16_t pwm, int16_t *written, uint8_t *relay_neg)
{
    if (pwm == *written) {
        return;
    }
    const uint8_t neg = motor_relay_neg(pwm, *relay_neg);
    if (neg != *relay_neg) {
        analogWrite(pwm_pin, 0);
        digitalWrite(dir_pin, neg ? HIGH : LOW);
        *relay_neg = neg;
    }
    analogWrite(pwm_pin, (int)(pwm < 0 ? -pwm : pwm));
    *written = pwm;
}

/** The calibration record's writer (CAL_SET, CAL_CLEAR; idle only): eeprom_update_block
 *  writes only the bytes that change, about 3.4 ms each, with the motors off. */
static void eeprom_store(void *ctx, const uint8_t *rec, uint8_t len)
{
    (void)ctx;
    eeprom_update_block(rec, (void *)RIG_CAL_EEPROM_ADDR, len);
}

static void apply_outputs()
{
    int16_t p1, p2;
    rig_outputs(&g_rig, &p1, &p2);
    write_motor(PIN_PWM1, PIN_DIR1, p1, &g_written1, &g_relay1);
    write_motor(PIN_PWM2, PIN_DIR2, p2, &g_written2, &g_relay2);
}

static int16_t read_pulse_aux(uint32_t now)
{
#if RIG_HAS_PULSE_INPUT
    noInterrupts();
    const uint32_t last = g_pulse_last_us, period = g_pulse_period_us;
    interrupts();
    return pulse_speed_aux(period, now - last, RIG_PULSES_PER_REV, RIG_PULSE_TIMEOUT_US, 1);
#else
    (void)now;
    return 0;
#endif
}

void setup()
{
    // Motors off before anything else (safety: off at reset).
    digitalWrite(PIN_PWM1, LOW);
    digitalWrite(PIN_PWM2, LOW);
    pinMode(PIN_PWM1, OUTPUT);
    pinMode(PIN_PWM2, OUTPUT);
    digitalWrite(PIN_DIR1, LOW);
    digitalWrite(PIN_DIR2, LOW);
    pinMode(PIN_DIR1, OUTPUT);
    pinMode(PIN_DIR2, OUTPUT);
    g_written1 = 0;
    g_written2 = 0;
    g_relay1 = 0;
    g_relay2 = 0;
#if RIG_HAS_PULSE_INPUT
    pinMode(PIN_PULSE, INPUT_PULLUP);
    attachInterrupt(digitalPinToInterrupt(PIN_PULSE), on_pulse, RISING);
#endif
    Serial.begin(250000);   // PROTOCOL.md: exact at 16 MHz (UBRR 7, U2X), 38% load at 500 Hz
    rig_default_config(&g_cfg);
    rig_init(&g_rig, &g_cfg, serial_sink, 0, micros());
    uint8_t rec[CAL_RECORD_BYTES];
    eeprom_read_block(rec, (const void *)RIG_CAL_EEPROM_ADDR, CAL_RECORD_BYTES);
    rig_set_calibration(&g_rig, rec, eeprom_store, 0);  // a valid record replaces the build's
    g_next_us = micros() + PERIOD_US;
}

void loop()
{
    // Read while an answer cannot block: a host that commands faster than the
    // link carries the ACKs waits in the RX buffer, never the control period.
    while (Serial.available() > 0 && Serial.availableForWrite() >= TX_RESERVE) {
        const uint8_t b = (uint8_t)Serial.read();
        RIG_MARK_RX(b);
        rig_on_byte(&g_rig, b, micros());
    }
    apply_outputs();  // a STOP or rejected command takes effect at once

    const uint32_t now = micros();
    if ((int32_t)(now - g_next_us) < 0) {
        return;
    }
    g_next_us += PERIOD_US;
    if ((int32_t)(now - g_next_us) >= (int32_t)PERIOD_US) {
        g_next_us = now + PERIOD_US;  // fell behind: skip, never burst
        g_overruns++;
    }
    RIG_MARK(1);
    const uint16_t adc = (uint16_t)analogRead(PIN_ANGLE);
    RIG_MARK(2);
    rig_control(&g_rig, adc, read_pulse_aux(now), now);
    apply_outputs();  // the motors first, then the telemetry frame
    rig_report(&g_rig);
    RIG_MARK(3);
    apply_outputs();
    RIG_MARK(0);
}
