/*
 * ARM semihosting calls (semihost.h).  Only the operations the ports need:
 * SYS_WRITE0 (0x04), SYS_GET_CMDLINE (0x15) and SYS_EXIT_EXTENDED (0x20).
 */
#include "semihost.h"

#include "ecu_fmt.h"

#define SH_SYS_WRITE0        0x04
#define SH_SYS_GET_CMDLINE   0x15
#define SH_SYS_EXIT_EXTENDED 0x20
#define SH_ADP_STOPPED_APPLICATION_EXIT 0x20026u

static int sh_call(int op, void *arg)
{
    register int r0 __asm__("r0") = op;
    register void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void sh_puts(const char *s)
{
    if (s != 0) {
        (void)sh_call(SH_SYS_WRITE0, (void *)(uintptr_t)s);
    }
}

void sh_put_u64(uint64_t v)
{
    char buf[ECU_FMT_BUF];
    sh_puts(ecu_fmt_u64(buf, v));
}

void sh_put_u32(uint32_t v)
{
    sh_put_u64(v);
}

void sh_put_i32(int32_t v)
{
    char buf[ECU_FMT_BUF];
    sh_puts(ecu_fmt_i32(buf, v));
}

void sh_put_hex32(uint32_t v)
{
    char buf[ECU_FMT_BUF];
    sh_puts(ecu_fmt_hex32(buf, v));
}

int sh_cmdline(char *buf, uint32_t size)
{
    uint32_t blk[2];
    if (buf == 0 || size < 2u) {
        return -1;
    }
    blk[0] = (uint32_t)(uintptr_t)buf;
    blk[1] = size;
    if (sh_call(SH_SYS_GET_CMDLINE, blk) != 0) {
        buf[0] = '\0';
        return -1;
    }
    buf[size - 1u] = '\0';
    return (int)blk[1];
}

void sh_exit(int code)
{
    uint32_t blk[2];
    blk[0] = SH_ADP_STOPPED_APPLICATION_EXIT;
    blk[1] = (uint32_t)code;
    (void)sh_call(SH_SYS_EXIT_EXTENDED, blk);
    for (;;) {
        /* not reached under QEMU; on a board the debugger has stopped the core */
    }
}
