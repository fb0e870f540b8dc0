/*
 * What the Cortex-M closed-loop test images share (MPS2 pil_closed.c, STM32F405
 * closed_stm32.c): the controller picked by the command line ("ctl=NAME",
 * ASSG by default) and the JSON line of metrics that the tests compare with
 * the host's virtual ECU (RMSE eq. 42, ARE eq. 43, max error, energy).  Each
 * image prints through its own console (`out`), and adds its own fields
 * between the head and the metrics.
 */
#ifndef ECU_CLOSED_H
#define ECU_CLOSED_H

#include <stdint.h>
#include <string.h>

#include "ecu_fmt.h"
#include "ecu_sim.h"

typedef void (*ecu_closed_puts_fn)(const char *s);

/** The controllers by ecu_ctl_kind_t, as the command line names them. */
static inline const char *ecu_closed_name(uint32_t kind)
{
    static const char *const names[4] = { "pid", "fpid", "smcpid", "assg" };
    return (kind < 4u) ? names[kind] : "?";
}

/** The controller "ctl=NAME" in cmdline picks (the last one named wins); ASSG without one. */
static inline uint32_t ecu_closed_kind(const char *cmdline)
{
    uint32_t kind = ECU_CTL_ASSG, i;
    for (i = 0; cmdline != 0 && i < 4u; i++) {
        char key[16] = "ctl="; /* + the longest name, "smcpid", and its NUL */
        const char *name = ecu_closed_name(i);
        memcpy(key + 4, name, strlen(name) + 1u);
        if (strstr(cmdline, key) != 0) {
            kind = i;
        }
    }
    return kind;
}

/** {"scenario": ..., "controller": ..., "build": ..., "target": ... (no closing brace) */
static inline void ecu_closed_put_head(ecu_closed_puts_fn out, uint32_t kind, const char *target)
{
    out("{\"scenario\": \"");
    out(ecu_scn_builtin.name);
    out("\", \"controller\": \"");
    out(ecu_closed_name(kind));
    out("\", \"build\": \"");
    out(ASSG_FIXED ? "fixed" : "float");
    out("\", \"target\": \"");
    out(target);
    out("\"");
}

/** , "name": value (value a number's text) */
static inline void ecu_closed_put_field(ecu_closed_puts_fn out, const char *name, const char *value)
{
    out(", \"");
    out(name);
    out("\": ");
    out(value);
}

/** , "rmse_m": ..., "are_pct": ..., "max_abs_err_m": ..., "energy_j": ..., "steps": ... */
static inline void ecu_closed_put_metrics(ecu_closed_puts_fn out, const ecu_sim_metrics_t *m)
{
    char b[ECU_FMT_BUF];
    ecu_closed_put_field(out, "rmse_m", ecu_fmt_fixed9(b, m->rmse_m));
    ecu_closed_put_field(out, "are_pct", ecu_fmt_fixed9(b, m->are_pct));
    ecu_closed_put_field(out, "max_abs_err_m", ecu_fmt_fixed9(b, m->max_abs_err_m));
    ecu_closed_put_field(out, "energy_j", ecu_fmt_fixed9(b, m->energy_j));
    ecu_closed_put_field(out, "steps", ecu_fmt_u64(b, (uint64_t)(uint32_t)m->steps));
}

/** , "faults": ..., "ctl_errors": ...}\n */
static inline void ecu_closed_put_tail(ecu_closed_puts_fn out, const ecu_diag_t *d)
{
    char b[ECU_FMT_BUF];
    ecu_closed_put_field(out, "faults", ecu_fmt_u64(b, d->faults));
    ecu_closed_put_field(out, "ctl_errors", ecu_fmt_u64(b, d->ctl_errors));
    out("}\n");
}

#endif /* ECU_CLOSED_H */
