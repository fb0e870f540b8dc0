/*
 * Output sections of the STM32F405 images (included by product.ld and
 * test.ld, which set MEMORY and __stack_size__).  The vector table starts
 * sector 0 at 0x08000000 (the boot address with BOOT0 low, RM0090 2.4).
 * RAM: the main stack first, then .data and .bss, so a stack overflow runs
 * below SRAM into the reserved space and faults instead of overwriting data.
 * No heap: nothing provides _sbrk.
 */
ENTRY(Reset_Handler)

SECTIONS
{
    .isr_vector :
    {
        KEEP(*(.isr_vector))
    } > FLASH0

    /* code only: the constants (with the merged strings, whose size the linker
       changes while it places them) all go to .text */
    .text0 :
    {
        *(.text .text.*)
        . = ALIGN(4);
    } > FLASH0

    .text :
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > FLASH

    .stack (NOLOAD) :
    {
        . = ALIGN(8);
        __stack_limit__ = .;
        . = . + __stack_size__;
        . = ALIGN(8);
        __stack_top__ = .;
    } > RAM

    .data :
    {
        . = ALIGN(4);
        __data_start__ = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end__ = .;
    } > RAM AT > FLASH
    __data_load__ = LOADADDR(.data);

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        __bss_start__ = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        __bss_end__ = .;
    } > RAM

    .noinit (NOLOAD) :
    {
        . = ALIGN(4);
        *(.noinit .noinit.*)
        . = ALIGN(4);
    } > RAM

    /DISCARD/ : { *(.note.GNU-stack) *(.gnu_debuglink) *(.gnu.lgnu.attributes) }
}
