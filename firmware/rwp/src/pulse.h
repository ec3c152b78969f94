/**
 * @file pulse.h
 * @brief Wheel speed from an optional pulse input (tachometer / hall), for
 *        the step test's `aux` field. Between pulses the speed is bounded
 *        by one pulse per time since the last one. The pulse has no direction: the sign
 *        is the sign of the commanded step voltage.
 */
#ifndef RWP_PULSE_H
#define RWP_PULSE_H

#include <stdint.h>

/**
 * Speed in 0.1 rad/s units, saturated to int16.
 * @param period_us    time between the last two pulses, us (0: none yet)
 * @param since_last_us time since the last pulse, us
 * @param pulses_per_rev pulses per wheel revolution (>= 1)
 * @param timeout_us   no pulse for longer than this -> 0
 * @param sign         +1 or -1 (direction of the command)
 */
int16_t pulse_speed_aux(uint32_t period_us, uint32_t since_last_us,
                        uint16_t pulses_per_rev, uint32_t timeout_us, int8_t sign);

#endif
