/** @file motor.cpp  @brief The direction relay a signed PWM needs. */
#include "motor.h"

uint8_t motor_relay_neg(int16_t pwm, uint8_t relay_neg)
{
    if (pwm > 0) {
        return 0;
    }
    return pwm < 0 ? 1 : relay_neg;
}
