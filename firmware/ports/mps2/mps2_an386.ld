/*
 * mps2_an386.ld - memory map of the Arm MPS2+ board with the AN386
 * (Cortex-M4) FPGA image, as QEMU's `-M mps2-an386` models it:
 * 4 MiB SSRAM1 at 0x00000000 (code, the vector table at 0 is where the core
 * reads its reset vector) and 4 MiB SSRAM2/3 at 0x20000000 (data).
 *
 * QEMU loads every section of the ELF at its address, so .data needs no copy
 * from flash here.  newlib's rdimon start-up (rdimon-crt0) clears
 * __bss_start__ .. __bss_end__ and takes the heap from __end__ (or end).
 */
ENTRY(wt_mps2_reset)

MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

__stack = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init)) KEEP(*(.fini))
        . = ALIGN(4);
        __preinit_array_start = .; KEEP(*(.preinit_array)) __preinit_array_end = .;
        __init_array_start = .;    KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array)) __init_array_end = .;
        __fini_array_start = .;    KEEP(*(SORT(.fini_array.*))) KEEP(*(.fini_array)) __fini_array_end = .;
        KEEP(*(.eh_frame))
    } > CODE
    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > CODE

    .data : { *(.data .data.*) } > RAM
    .bss (NOLOAD) : {
        __bss_start__ = .;
        *(.bss .bss.*) *(COMMON)
        . = ALIGN(8);
        __bss_end__ = .;
    } > RAM
    __end__ = .;
    end = .;
}
