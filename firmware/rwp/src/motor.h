/**
 * @file motor.h
 * @brief Where a motor's direction relay must be for a signed PWM command.
 *
 * The relay (HIGH = negative) is a separate pin from the PWM: it keeps its
 * position while the PWM is 0, so the direction a command needs is compared
 * with where the relay *is*, never with the sign of the last PWM written
 * (after -33, 0, +17 the relay is still negative and must switch).
 */
#ifndef RWP_MOTOR_H
#define RWP_MOTOR_H

#include <stdint.h>

/**
 * The relay position (1: negative) that PWM `pwm` needs, given where it is:
 * the sign of a non-zero `pwm`; a PWM of 0 leaves it where it is (no click).
 */
uint8_t motor_relay_neg(int16_t pwm, uint8_t relay_neg);

#endif
