/*
 * wt_crc.h - CRC of the output frames (AUTOSAR E2E profile 2 layout).
 *
 * CRC-8/AUTOSAR: polynomial 0x2F, initial value 0xFF, final XOR 0xFF, no
 * reflection, computed over bytes 1..len-1 of the frame followed by the data
 * ID (the low byte of the frame identifier).  Bit-identical to
 * cantools.autosar.end_to_end.compute_profile2_crc(payload, frame_id & 0xFF).
 */
#ifndef WT_CRC_H
#define WT_CRC_H

#include <stdint.h>

/* CRC for byte 0 of a frame of len bytes (len >= 2); data[0] is not read. */
uint8_t wt_crc8_e2e(const uint8_t *data, uint8_t len, uint8_t data_id);

/* The same for an 8-byte frame (every frame the app sends). */
uint8_t wt_crc8_e2e_8(const uint8_t data[8], uint8_t data_id);

#endif /* WT_CRC_H */
