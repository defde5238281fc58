#include "wt_crc.h"

#define WT_CRC8_POLY 0x2Fu

static uint8_t crc8_update(uint8_t crc, uint8_t byte)
{
    unsigned c = (unsigned)crc ^ byte;
    int bit;
    /* bitwise rather than a 256-byte table: 9 frames per tick make it cheap */
    for (bit = 0; bit < 8; bit++) {
        c = (c & 0x80u) ? ((c << 1) ^ WT_CRC8_POLY) : (c << 1);
    }
    return (uint8_t)(c & 0xFFu);
}

uint8_t wt_crc8_e2e(const uint8_t *data, uint8_t len, uint8_t data_id)
{
    uint8_t crc = 0xFFu;
    uint8_t i;
    for (i = 1u; i < len; i++) {
        crc = crc8_update(crc, data[i]);
    }
    crc = crc8_update(crc, data_id);
    return (uint8_t)(crc ^ 0xFFu);
}
