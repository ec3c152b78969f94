/** @file calib.cpp  @brief The EEPROM calibration record. */
#include "calib.h"

#include "crc16.h"
#include "messages.h"

static uint8_t finite_(float x)
{
    return (x == x) && (x - x == 0.0f);
}

uint8_t cal_valid(float rad_per_count, float upright_counts, uint8_t adc_bits)
{
    const float top = (float)((1ul << adc_bits) - 1ul);
    return finite_(rad_per_count) && finite_(upright_counts) && rad_per_count > 0.0f &&
           rad_per_count <= CAL_RPC_MAX && upright_counts >= 0.0f && upright_counts <= top;
}

void cal_encode(uint8_t *rec, float rad_per_count, float upright_counts)
{
    rec[0] = 'R';
    rec[1] = 'W';
    rec[2] = 'C';
    rec[3] = CAL_RECORD_VERSION;
    put_f32(&rec[4], rad_per_count);
    put_f32(&rec[8], upright_counts);
    put_u16(&rec[12], crc16(rec, 12));
}

uint8_t cal_decode(const uint8_t *rec, uint8_t adc_bits, float *rad_per_count, float *upright_counts)
{
    if (rec[0] != 'R' || rec[1] != 'W' || rec[2] != 'C') return CAL_BUILD;
    if (rec[3] != CAL_RECORD_VERSION || crc16(rec, 12) != get_u16(&rec[12])) return CAL_BAD_RECORD;
    const float rpc = get_f32(&rec[4]), up = get_f32(&rec[8]);
    if (!cal_valid(rpc, up, adc_bits)) return CAL_BAD_RECORD;
    *rad_per_count = rpc;
    *upright_counts = up;
    return CAL_EEPROM;
}
