/*
 * wt_stm32_params.h - the parameter sector image.
 *
 * Flash sector 3 (0x0800C000, 16 KiB, RM0090 Table 5) holds the parameter
 * table on its own, so that it can be rewritten without touching the code:
 *
 *   offset 0   wt_stm32_params_header_t   magic, layout version, size
 *   offset 16  wt_params_t                the table (wt_params.h)
 *   then       uint32_t crc               CRC-32 of header + table
 *
 * The build links wt_params_default into the sector (a second copy, named
 * wt_stm32_params_sector_table) and tools/arm/params_crc.py writes the CRC
 * after linking.  At start-up a bad magic, version or size, or a bad CRC,
 * makes the firmware run on the built-in wt_params_default instead and say
 * so (wt_stm32_diag.params_source).
 */
#ifndef WT_STM32_PARAMS_H
#define WT_STM32_PARAMS_H

#include <stdint.h>
#include "wt_params.h"

#define WT_PARAMS_MAGIC   0x31505457u   /* "WTP1" */
#define WT_PARAMS_LAYOUT  1u

typedef struct {
    uint32_t magic;
    uint32_t layout;
    uint32_t size;       /* sizeof(wt_params_t) */
    uint32_t reserved;
} wt_stm32_params_header_t;

#endif /* WT_STM32_PARAMS_H */
