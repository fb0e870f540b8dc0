/*
 * Processor-in-the-loop test image 3: cost of the controllers on the target.
 *
 * Run under `qemu-system-arm -icount shift=0`: every guest instruction then
 * advances the virtual clock by exactly 1 ns, and SysTick (processor clock,
 * 25 MHz on the AN386) counts one tick per 40 instructions (DWT CYCCNT is not
 * emulated by QEMU).  The image checks that first with a loop of known length.
 *
 * For each controller (configured from the compiled-in defaults, i.e.
 * params/ctl_*.ini) it runs the library's step N and 2N times from a fresh
 * instance on the recorded sinusoid (the host's (reference, measurement)
 * sequence of the ASSG record, from the first RUN tick on), and reports
 * (count(2N) - count(N)) / N: the instructions of one step in steady state,
 * without the set-up.  The same loop around an empty step function is
 * subtracted, so the figure counts what runs inside the step function, as the
 * callgrind figures of `make bench` do.  The whole control task
 * (ecu_app_tick with ASSG, HAL calls to a replay HAL included) is measured the
 * same way.  Counts are instructions, not cycles.
 */
#include <stdint.h>
#include <string.h>

#include "ecu_ctl.h"
#include "ecu_replay.h"
#include "mps2_an386.h"
#include "semihost.h"
#include "assg/fuzzy_rules.h"

typedef struct {
    const uint8_t *data;
    uint32_t len;
} pil_record_t;

extern const pil_record_t pil_records[];

#define BENCH_N 2000u
#define INSTR_PER_TICK 40u /* 1 ns per instruction at 25 MHz */

static ecu_params_t params;
static ecu_ctl_t ctl;
static ecu_replay_t rp;
static ecu_app_t app;
static ecu_hal_t hal;
static assg_real_t tab_r[2u * BENCH_N], tab_y[2u * BENCH_N];
static assg_real_t tab_rd[2u * BENCH_N], tab_rdd[2u * BENCH_N]; /* differences of tab_r, for the feedforward kinds */

static void timer_start(void)
{
    MPS2_REG(MPS2_SYST_CSR) = 0u;
    MPS2_REG(MPS2_SYST_RVR) = 0x00FFFFFFu;
    MPS2_REG(MPS2_SYST_CVR) = 0u;
    MPS2_REG(MPS2_SYST_CSR) = MPS2_SYST_CSR_CLKSOURCE | MPS2_SYST_CSR_ENABLE;
    while (MPS2_REG(MPS2_SYST_CVR) == 0u) {
    }
}

static uint32_t timer_now(void)
{
    return MPS2_REG(MPS2_SYST_CVR);
}

static uint32_t elapsed_instr(uint32_t a, uint32_t b)
{
    return ((a - b) & 0x00FFFFFFu) * INSTR_PER_TICK;
}

typedef int (*step_fn)(ecu_ctl_t *c, assg_real_t r, assg_real_t y, assg_real_t *u);

static int step_pid(ecu_ctl_t *c, assg_real_t r, assg_real_t y, assg_real_t *u)
{
    return assg_pid_step(&c->u.pid, r, y, u, 0);
}
static int step_fpid(ecu_ctl_t *c, assg_real_t r, assg_real_t y, assg_real_t *u)
{
    return assg_fpid_step(&c->u.fpid, r, y, u, 0);
}
static int step_smcpid(ecu_ctl_t *c, assg_real_t r, assg_real_t y, assg_real_t *u)
{
    return assg_smcpid_step(&c->u.smc, r, y, u, 0);
}
static int step_assg(ecu_ctl_t *c, assg_real_t r, assg_real_t y, assg_real_t *u)
{
    return assg_ctrl_step(&c->u.assg, r, y, u, 0);
}
/* the kinds that also read r', r'' (issue 20) */
typedef int (*step3_fn)(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u);

static int step_pid_ff(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u)
{
    return assg_pid_ff_step(&c->u.pid_ff, r, rd, rdd, y, u, 0);
}
static int step_assg_ff(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u)
{
    return assg_ff_step(&c->u.assg_ff, r, rd, rdd, y, u, 0);
}
static int step_adrc(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u)
{
    return assg_adrc_step(&c->u.adrc, r, rd, rdd, y, u, 0);
}
static int step_smithpid(ecu_ctl_t *c, assg_real_t r, assg_real_t y, assg_real_t *u)
{
    return assg_smithpid_step(&c->u.smith, r, y, u, 0);
}
__attribute__((noinline)) static int step3_null(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd,
                                                assg_real_t y, assg_real_t *u)
{
    (void)c;
    (void)r;
    (void)rd;
    (void)rdd;
    (void)y;
    *u = ASSG_R(0.0);
    return 0;
}
__attribute__((noinline)) static int step_null(ecu_ctl_t *c, assg_real_t r, assg_real_t y, assg_real_t *u)
{
    (void)c;
    (void)r;
    (void)y;
    *u = ASSG_R(0.0);
    return 0;
}

static volatile assg_real_t sink;

/* ---- the parts of an ASSG step (each from a fresh instance, as the controllers) ---- */
static assg_ctrl_cfg_t assg_cfg;
static assg_sgp_t part_sgp;
static assg_aspid_t part_aspid;
static assg_gm11_t part_gm;

static int part_step(uint32_t part, uint32_t k, assg_real_t *u)
{
    assg_real_t yh, rh, du;
    switch (part) {
    case 0: /* the smart grey predictor: both GM(1,1) fits and predictions, the fuzzy step size */
        return assg_sgp_step(&part_sgp, tab_r[k], tab_y[k], &yh, &rh, u, 0);
    case 1: /* the adaptive sliding-mode PID alone */
        return assg_aspid_step(&part_aspid, tab_r[k], tab_y[k], u, 0);
    case 3: /* one GM(1,1) push alone */
        (void)assg_gm11_push(&part_gm, tab_y[k]);
        *u = tab_y[k];
        return 0;
    case 4: /* one GM(1,1) push and fit (eqs. 25-29) */
        (void)assg_gm11_push(&part_gm, tab_y[k]);
        (void)assg_gm11_fit(&part_gm);
        *u = tab_y[k];
        return 0;
    case 5: /* one fuzzy evaluation (the APS of Table 1) */
        (void)assg_fuzzy_eval(&assg_fuzzy_aps, part_sgp.delta_c, assg_mul(assg_sub(tab_r[k], tab_y[k], &part_sgp.sat), part_sgp.inv_e_scale, &part_sgp.sat),
                              ASSG_R(0.25), u, &part_sgp.sat);
        return 0;
    default: /* one GM(1,1): push, fit (eqs. 25-29), one prediction (eqs. 30-31) */
        (void)assg_gm11_push(&part_gm, tab_y[k]);
        (void)assg_gm11_fit(&part_gm);
        du = ASSG_R(0.0);
        (void)assg_gm11_predict(&part_gm, ASSG_R(2.0), &du);
        *u = du;
        return 0;
    }
}

static uint32_t run_parts(uint32_t part, uint32_t n)
{
    uint32_t k, a, b;
    assg_real_t u = ASSG_R(0.0);
    (void)assg_sgp_init(&part_sgp, &assg_cfg.sgp);
    (void)assg_aspid_init(&part_aspid, &assg_cfg.aspid);
    (void)assg_gm11_init(&part_gm, &assg_cfg.sgp.gm1);
    a = timer_now();
    for (k = 0; k < n; k++) {
        (void)part_step(part, k, &u);
    }
    b = timer_now();
    sink = u;
    return elapsed_instr(a, b);
}

/* instructions of n steps from a fresh instance */
static uint32_t run_steps(uint32_t kind, step_fn fn, uint32_t n)
{
    uint32_t k, a, b;
    assg_real_t u = ASSG_R(0.0);
    (void)ecu_ctl_init(&ctl, kind, &params);
    a = timer_now();
    for (k = 0; k < n; k++) {
        (void)fn(&ctl, tab_r[k], tab_y[k], &u);
    }
    b = timer_now();
    sink = u;
    return elapsed_instr(a, b);
}

/* the same with r', r'' */
static uint32_t run_steps3(uint32_t kind, step3_fn fn, uint32_t n)
{
    uint32_t k, a, b;
    assg_real_t u = ASSG_R(0.0);
    (void)ecu_ctl_init(&ctl, kind, &params);
    a = timer_now();
    for (k = 0; k < n; k++) {
        (void)fn(&ctl, tab_r[k], tab_rd[k], tab_rdd[k], tab_y[k], &u);
    }
    b = timer_now();
    sink = u;
    return elapsed_instr(a, b);
}

static uint32_t per_step3_x10(uint32_t kind, step3_fn fn, uint32_t null_x10)
{
    const uint32_t c1 = run_steps3(kind, fn, BENCH_N);
    const uint32_t c2 = run_steps3(kind, fn, 2u * BENCH_N);
    const uint32_t raw = ((c2 - c1) * 10u + BENCH_N / 2u) / BENCH_N;
    return (raw > null_x10) ? raw - null_x10 : 0u;
}

/* per step, x10, rounded: (count(2N) - count(N) - null) / N */
static uint32_t per_step_x10(uint32_t kind, step_fn fn, uint32_t null_x10)
{
    const uint32_t c1 = run_steps(kind, fn, BENCH_N);
    const uint32_t c2 = run_steps(kind, fn, 2u * BENCH_N);
    const uint32_t raw = ((c2 - c1) * 10u + BENCH_N / 2u) / BENCH_N;
    return (raw > null_x10) ? raw - null_x10 : 0u;
}

static void put_x10(uint32_t v)
{
    char d[2];
    sh_put_u32(v / 10u);
    d[0] = (char)('0' + (int)(v % 10u));
    d[1] = '\0';
    sh_puts(".");
    sh_puts(d);
}

static const char *build_name(void)
{
    return ASSG_FIXED ? "fixed" : "float";
}

static const char *core_name(void)
{
#if defined(__ARM_ARCH_6M__)
    return "cortex-m0plus";
#else
    return "cortex-m4";
#endif
}

/* the whole control task: ticks [t0, t0 + n) of the ASSG record */
static uint32_t run_app_ticks(uint32_t t0, uint32_t n)
{
    ecu_scn_driver_t drv;
    uint32_t k, a = 0u, b = 0u;
    (void)ecu_replay_hal(&rp, &hal);
    (void)ecu_app_init(&app, &hal);
    (void)ecu_scn_driver_init(&drv, &ecu_scn_builtin, rp.controller);
    for (k = 0; k < t0 + n && k < rp.n; k++) {
        rp.k = k;
        if (k == t0) {
            a = timer_now();
        }
        (void)ecu_scn_drive(&drv, &app);
        (void)ecu_app_tick(&app);
        rp.now_us += rp.dt_us;
        ecu_scn_ticked(&drv);
    }
    b = timer_now();
    return elapsed_instr(a, b);
}

/* one result line: "bench CORE BUILD NAME instructions_per_step V" */
static void put_bench(const char *name, uint32_t v_x10)
{
    sh_puts("bench ");
    sh_puts(core_name());
    sh_puts(" ");
    sh_puts(build_name());
    sh_puts(" ");
    sh_puts(name);
    sh_puts(" instructions_per_step ");
    put_x10(v_x10);
    sh_puts("\n");
}

/* issue 20's controllers: the feedforward kinds and ADRC on the record's r and its differences
 * (r' = (r(k) - r(k-1)) / dt, r'' likewise, inside the bounds: the reference is smooth); the
 * Smith predictor at a delay of 10 periods (the study's 10 ms; its step costs O(d), and d = 0 is
 * the PID) */
static void bench_issue20(uint32_t null_x10)
{
    static const char *const names3[3] = { "pid_ff", "assg_ff", "adrc" };
    static const step3_fn fns3[3] = { step_pid_ff, step_assg_ff, step_adrc };
    static const uint32_t kinds3[3] = { ECU_CTL_PID_FF, ECU_CTL_ASSG_FF, ECU_CTL_ADRC };
    uint32_t i, k, null3_x10;
    for (k = 0; k < 2u * BENCH_N; k++) {
        assg_sat_t sat = 0;
        const assg_real_t d = (k > 0u) ? assg_sub(tab_r[k], tab_r[k - 1u], &sat) : ASSG_R(0.0);
        tab_rd[k] = assg_scale(d, 1000000u, rp.dt_us, &sat);
        tab_rdd[k] = (k > 0u) ? assg_scale(assg_sub(tab_rd[k], tab_rd[k - 1u], &sat), 1000000u, rp.dt_us, &sat)
                              : ASSG_R(0.0);
    }
    null3_x10 = per_step3_x10(ECU_CTL_PID_FF, step3_null, 0u);
    for (i = 0; i < 3u; i++) {
        put_bench(names3[i], per_step3_x10(kinds3[i], fns3[i], null3_x10));
    }
    {
        const uint32_t d0 = params.smithpid.delay_periods;
        params.smithpid.delay_periods = 10u;
        put_bench("smithpid_d10", per_step_x10(ECU_CTL_SMITHPID, step_smithpid, null_x10));
        params.smithpid.delay_periods = d0;
    }
}

int main(void)
{
    static const char *const names[4] = { "pid", "fpid", "smcpid", "assg" };
    static const step_fn fns[4] = { step_pid, step_fpid, step_smcpid, step_assg };
    uint32_t i, k, a, b, null_x10, calib;
    int found = -1;
    for (i = 0; pil_records[i].data != 0; i++) {
        if (ecu_replay_open_inputs(&rp, pil_records[i].data, pil_records[i].len) == ECU_OK &&
            rp.controller == ECU_CTL_ASSG) {
            found = (int)i;
            break;
        }
    }
    if (found < 0 || rp.n < rp.run_tick + 2u * BENCH_N) {
        sh_puts("bench: the ASSG record is missing or too short\n");
        return 2;
    }
    for (k = 0; k < 2u * BENCH_N; k++) {
        assg_real_t u;
        (void)ecu_replay_sample(&rp, rp.run_tick + k, &tab_y[k], &tab_r[k], &u);
    }
    (void)ecu_params_defaults(&params);
    timer_start();
    /* calibration: 2 instructions per iteration */
    {
        register uint32_t n __asm__("r3") = 10000u;
        a = timer_now();
#if defined(__ARM_ARCH_6M__)
        __asm__ volatile("1: sub r3, #1\n\tbne 1b" : "+r"(n)); /* gcc's Thumb-1 inline asm: divided syntax */
#else
        __asm__ volatile("1: subs r3, #1\n\tbne 1b" : "+r"(n));
#endif
        b = timer_now();
        calib = elapsed_instr(a, b);
    }
    sh_puts("bench calibration: 20000 instructions measured as ");
    sh_put_u32(calib);
    sh_puts("\n");
    if (calib < 19900u || calib > 20100u) {
        sh_puts("bench: the counter does not count instructions: run QEMU with -icount shift=0\n");
        return 3;
    }
    null_x10 = per_step_x10(ECU_CTL_PID, step_null, 0u);
    sh_puts("bench loop overhead x10: ");
    sh_put_u32(null_x10);
    sh_puts("\n");
    for (i = 0; i < 4u; i++) {
        const uint32_t v = per_step_x10(i, fns[i], null_x10);
        sh_puts("bench ");
        sh_puts(core_name());
        sh_puts(" ");
        sh_puts(build_name());
        sh_puts(" ");
        sh_puts(names[i]);
        sh_puts(" instructions_per_step ");
        put_x10(v);
        sh_puts("\n");
    }
    bench_issue20(null_x10);
    {
        static const char *const parts[6] = { "assg.sgp", "assg.aspid", "assg.gm11_fit_predict", "assg.gm11_push", "assg.gm11_push_fit", "assg.fuzzy_eval" };
        (void)ecu_ctl_assg_cfg(&params.assg, params.task.period_us, &assg_cfg);
        for (i = 0; i < 6u; i++) {
            const uint32_t c1 = run_parts(i, BENCH_N), c2 = run_parts(i, 2u * BENCH_N);
            const uint32_t raw = ((c2 - c1) * 10u + BENCH_N / 2u) / BENCH_N;
            sh_puts("bench ");
            sh_puts(core_name());
            sh_puts(" ");
            sh_puts(build_name());
            sh_puts(" ");
            sh_puts(parts[i]);
            sh_puts(" instructions_per_step ");
            put_x10(raw > null_x10 ? raw - null_x10 : 0u);
            sh_puts("\n");
        }
    }
    {
        const uint32_t t0 = rp.run_tick + BENCH_N;
        const uint32_t c1 = run_app_ticks(t0, BENCH_N);
        const uint32_t c2 = run_app_ticks(t0, 2u * BENCH_N);
        sh_puts("bench ");
        sh_puts(core_name());
        sh_puts(" ");
        sh_puts(build_name());
        sh_puts(" app_tick_assg instructions_per_step ");
        put_x10(((c2 - c1) * 10u + BENCH_N / 2u) / BENCH_N);
        sh_puts("\n");
    }
    return 0;
}
