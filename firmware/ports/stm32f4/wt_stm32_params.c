/*
 * The parameter sector (layout: wt_stm32_params.h) and its check.
 */
#include "wt_stm32.h"
#include "wt_stm32_params.h"

/* The build's copy of the table in the sector: tools/arm/arm.mk compiles
 * build/gen/wt_params_table.c a second time under this name. */
extern const wt_params_t wt_stm32_params_sector_table;
/* linker script symbols: the sector's start and its CRC word */
extern const uint8_t __wt_params_start[], __wt_params_crc[];

__attribute__((section(".wt_params_header"), used))
static const wt_stm32_params_header_t s_header = {
    WT_PARAMS_MAGIC, WT_PARAMS_LAYOUT, (uint32_t)sizeof(wt_params_t), 0u
};

/* Written after linking by tools/arm/params_crc.py; 0 here is never a valid
 * CRC of this header and table, checked by the test. */
__attribute__((section(".wt_params_crc"), used))
static const uint32_t s_crc = 0u;

uint32_t wt_stm32_crc32(const void *data, uint32_t len)
{
    const uint8_t *p = data;
    uint32_t crc = 0xFFFFFFFFu;
    uint32_t i;
    int b;
    for (i = 0u; i < len; i++) {
        crc ^= p[i];
        for (b = 0; b < 8; b++) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return ~crc;
}

const wt_params_t *wt_stm32_params_load(uint32_t *source)
{
    /* read through volatile: the compiler must not fold the constants the
     * build links here, since the flash may have been rewritten since */
    const volatile wt_stm32_params_header_t *h = (const volatile wt_stm32_params_header_t *)(const void *)__wt_params_start;
    const uint32_t len = (uint32_t)(__wt_params_crc - __wt_params_start);
    const volatile uint32_t *crc = (const volatile uint32_t *)(const void *)__wt_params_crc;

    if (h->magic != WT_PARAMS_MAGIC || h->layout != WT_PARAMS_LAYOUT || h->size != sizeof(wt_params_t)
        || (const void *)&wt_stm32_params_sector_table != (const void *)(h + 1)) {
        *source = WT_PARAMS_DEFAULTS_BAD_HEADER;
        return &wt_params_default;
    }
    if (wt_stm32_crc32(__wt_params_start, len) != *crc) {
        *source = WT_PARAMS_DEFAULTS_BAD_CRC;
        return &wt_params_default;
    }
    /* the image's effect set is fixed at the built-in table's
     * (wt_params.h, WT_EFFECTS_FIXED): a table of another set would run
     * with its terms cut to this one's, so it is refused as a bad CRC is */
    {
        const volatile wt_params_t *t = (const volatile wt_params_t *)(const volatile void *)(h + 1);
        if (!wt_params_effects_supported((uint32_t)t->effects[0])) {
            *source = WT_PARAMS_DEFAULTS_EFFECTS;
            return &wt_params_default;
        }
    }
    *source = WT_PARAMS_FLASH;
    return &wt_stm32_params_sector_table;
}
