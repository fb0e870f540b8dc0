/*
 * Test images only: the end of a run leaves QEMU through semihosting
 * (firmware/port/mps2_an386/semihost.c), with main's status or 100 + the
 * exception number.  Never linked into the product: a semihosting call
 * without a debugger stops a real core.
 */
#include <stdint.h>

#include "semihost.h"
#include "stm32_console.h"
#include "stm32_startup.h"

void stm32_fatal(uint32_t exception)
{
    con_puts("\n*** unexpected exception ");
    con_put_u32(exception);
    con_puts("\n");
    con_flush();
    sh_exit(100 + (int)exception);
}

void stm32_exit(int status)
{
    con_flush();
    sh_exit(status);
}
