/*
 * stm32f405.ld - STM32F405xG/F407xG memory map (RM0090 2.3, Table 5 flash
 * sectors): 1 MiB flash at 0x08000000, 112 KiB SRAM1 at 0x20000000.
 *
 *   sectors 0-2 (48 KiB)   vector table, code, constants, .data image
 *   sector 3    (16 KiB)   the parameter table alone (wt_stm32_params.h)
 *   SRAM1                   stack first (an overflow runs off the bottom of
 *                           SRAM into a bus fault instead of into .data),
 *                           then .data, .bss, .noinit
 *
 * The budgets (flash <= 32 KiB, RAM <= 8 KiB) are checked after linking by
 * tools/arm/budget.py; the regions here are the chip's.
 */
ENTRY(wt_stm32_reset)

WT_STACK_BYTES = 1024;

MEMORY
{
    FLASH  (rx)  : ORIGIN = 0x08000000, LENGTH = 48K
    PARAMS (r)   : ORIGIN = 0x0800C000, LENGTH = 16K
    SRAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 112K
}

SECTIONS
{
    .isr_vector : {
        KEEP(*(.isr_vector))
    } > FLASH

    /* before .text, so that .text's *(.rodata.*) does not take the sector's table */
    .wt_params : {
        __wt_params_start = .;
        KEEP(*(.wt_params_header))
        KEEP(*(.rodata.wt_stm32_params_sector_table))
        . = ALIGN(4);
        __wt_params_crc = .;
    } > PARAMS
    .wt_params_crc : {
        KEEP(*(.wt_params_crc))
    } > PARAMS

    .text : {
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    .stack (NOLOAD) : {
        . = ALIGN(8);
        __stack_bottom = .;
        . += WT_STACK_BYTES;
        __stack_top = .;
    } > SRAM

    .data : {
        . = ALIGN(4);
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end = .;
    } > SRAM AT > FLASH
    __data_load = LOADADDR(.data);

    .bss (NOLOAD) : {
        . = ALIGN(4);
        __bss_start = .;
        *(.bss .bss.*) *(COMMON)
        . = ALIGN(4);
        __bss_end = .;
    } > SRAM

    .noinit (NOLOAD) : {
        *(.noinit .noinit.*)
    } > SRAM
    __ram_end = .;

    /DISCARD/ : { *(.ARM.attributes.dummy) }
}
