/*
 * Number formatting for the Cortex-M ports' consoles (semihosting on the
 * MPS2, USART2 on the STM32F405): each function writes the text of a number
 * into the caller's buffer and returns where it starts, so a port prints it
 * with its own puts.  No libc printf (it would pull in a heap and floating-
 * point formatting), no state.  Decimal digits are written from the end of
 * the buffer backwards.
 */
#ifndef ECU_FMT_H
#define ECU_FMT_H

#include <stdint.h>

/** Buffer size every formatter needs: 20 digits of a uint64, or 11 + '.' + 9 of a fixed9, and the NUL. */
#define ECU_FMT_BUF 24

/** Unsigned decimal. */
static inline const char *ecu_fmt_u64(char buf[ECU_FMT_BUF], uint64_t v)
{
    int i = ECU_FMT_BUF - 1;
    buf[i] = '\0';
    do {
        buf[--i] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u && i > 0);
    return &buf[i];
}

/** Signed decimal (the magnitude of INT32_MIN without overflow). */
static inline const char *ecu_fmt_i32(char buf[ECU_FMT_BUF], int32_t v)
{
    char *p;
    if (v >= 0) {
        return ecu_fmt_u64(buf, (uint64_t)v);
    }
    p = (char *)ecu_fmt_u64(buf, (uint64_t)((uint32_t)0 - (uint32_t)v));
    *--p = '-';
    return p;
}

/** v as 0x%08x. */
static inline const char *ecu_fmt_hex32(char buf[ECU_FMT_BUF], uint32_t v)
{
    static const char hex[] = "0123456789abcdef";
    int i;
    buf[0] = '0';
    buf[1] = 'x';
    for (i = 0; i < 8; i++) {
        buf[2 + i] = hex[(v >> (28u - 4u * (uint32_t)i)) & 0xFu];
    }
    buf[10] = '\0';
    return buf;
}

/** x >= 0 with 9 decimals, rounded (a NaN or a negative x prints 0.000000000; x is clamped at 1.8e10). */
static inline const char *ecu_fmt_fixed9(char buf[ECU_FMT_BUF], double x)
{
    uint64_t v, f;
    char *p;
    int i;
    if (!(x >= 0.0)) {
        x = 0.0;
    } else if (x > 1.8e10) {
        x = 1.8e10; /* x * 1e9 stays below 2^64 */
    }
    v = (uint64_t)(x * 1e9 + 0.5);
    f = v % 1000000000u;
    p = &buf[ECU_FMT_BUF - 1];
    *p = '\0';
    for (i = 0; i < 9; i++) {
        *--p = (char)('0' + (int)(f % 10u));
        f /= 10u;
    }
    *--p = '.';
    v /= 1000000000u;
    do {
        *--p = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u);
    return p;
}

#endif /* ECU_FMT_H */
