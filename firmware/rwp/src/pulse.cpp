/** @file pulse.cpp  @brief Pulse period -> wheel speed. */
#include "pulse.h"

int16_t pulse_speed_aux(uint32_t period_us, uint32_t since_last_us,
                        uint16_t pulses_per_rev, uint32_t timeout_us, int8_t sign)
{
    if (period_us == 0 || pulses_per_rev == 0 || since_last_us > timeout_us) {
        return 0;
    }
    // While no new pulse comes, the wheel is at most as fast as one pulse
    // per since_last_us: use the longer of the two intervals.
    const uint32_t t_us = (since_last_us > period_us) ? since_last_us : period_us;
    // w = 2 pi / (ppr * t) rad/s; aux = 10 w
    const float w = 6.2831853f * 1.0e6f / ((float)pulses_per_rev * (float)t_us);
    float aux = 10.0f * w;
    if (aux > 32767.0f) aux = 32767.0f;
    const int16_t a = (int16_t)(aux + 0.5f);
    return (sign < 0) ? (int16_t)-a : a;
}
