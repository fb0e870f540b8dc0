/*
 * Output sections of the STM32F405 images (included by product.ld and
 * test.ld, which set MEMORY and __stack_size__).  The vector table starts
 * sector 0 at 0x08000000 (the boot address with BOOT0 low, RM0090 2.4).
 * RAM: the stack guard and the main stack first, then .data and .bss: a stack
 * overflow writes into the guard, which the MPU makes inaccessible
 * (stm32_fault.h), so it faults cleanly before it leaves the RAM or reaches
 * any data.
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

    /* the stack guard: 512 bytes (STM32_STACK_GUARD_LOG2) the MPU makes inaccessible (stm32_fault.h), aligned to its size */
    .stack (NOLOAD) :
    {
        . = ALIGN(512);
        . = . + 512;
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
