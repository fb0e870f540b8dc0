/*
 * libFuzzer targets of the controller library's API (issue 24), one per
 * controller and number build: compiled with -DFUZZ_CTL=FZ_PID (FZ_FPID,
 * FZ_SMCPID, FZ_ASPID, FZ_ASSG, FZ_ADRC, FZ_SMITHPID, FZ_PID_FF, FZ_ASSG_FF) and ASSG_FIXED 0 or 1
 * (mk/can.mk); a short run
 * in `make test` (fuzz-short), a long one in `make fuzz`.
 *
 * An input is a configuration, drawn from its bytes so that the init accepts
 * most of them (values on the 2^-8 grid, which both builds represent exactly;
 * a flag byte lets the float build's targets draw huge values, which its init
 * must refuse with ASSG_ERR_OVERFLOW), then a sequence of input segments until
 * the bytes run out (at most FZ_STEPS steps): steps, ramps, jumps between two
 * values, the ends of the declared ranges and just beyond them, and values
 * drawn anew each sample.  Every step goes through fz_step (fuzz_ctl_api.c),
 * which checks the invariant of docs/controller.md.
 *
 * The fixed build's targets of PID and SMC-PID also run the float build
 * (its adapter and library renamed to f32_*) on the same data and check the
 * agreement of the two commands within the tolerance derived below, on
 * configurations without a derivative filter, while both builds accept the
 * input, the fixed build counted no saturation and both builds clipped alike
 * (after a different clipping the anti-windup decisions differ and the
 * integrators may part).
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_ctl.h"

#ifndef FUZZ_CTL
#error "compile with -DFUZZ_CTL=FZ_PID (FZ_FPID, FZ_SMCPID, FZ_ASPID, FZ_ASSG, FZ_ADRC, FZ_SMITHPID, FZ_PID_FF, FZ_ASSG_FF)"
#endif
#ifndef ASSG_FIXED
#define ASSG_FIXED 0
#endif
#define FZ_AGREE (ASSG_FIXED && (FUZZ_CTL == FZ_PID || FUZZ_CTL == FZ_SMCPID))

#define FZ_STEPS 4096u

/* -DFZ_STATS: counts printed at exit (what a run exercised; not in the targets of make) */
#ifdef FZ_STATS
static unsigned long st_inputs, st_accepted, st_steps, st_ok, st_compared;
static double st_ratio;
__attribute__((destructor)) static void fz_stats(void)
{
    fprintf(stderr, "fz_stats: inputs %lu, configurations accepted %lu, steps %lu (%lu ok), compared %lu, "
            "largest |fixed - float| / tol %.3g\n", st_inputs, st_accepted, st_steps, st_ok, st_compared, st_ratio);
}
#define FZ_COUNT(x) ((void)(x))
#else
#define FZ_COUNT(x) ((void)0)
#endif

typedef struct {
    const uint8_t *p;
    size_t n;
} rd_t;

static unsigned u8(rd_t *r)
{
    if (r->n == 0u) {
        return 0u;
    }
    r->n--;
    return *r->p++;
}

static unsigned u16(rd_t *r)
{
    const unsigned hi = u8(r);
    return (hi << 8) | u8(r);
}

static double grid(double x)
{
    return floor(x * 256.0 + 0.5) / 256.0;
}

/* lo .. hi on the 2^-8 grid */
static double lin(rd_t *r, double lo, double hi)
{
    return grid(lo + (hi - lo) * (double)u16(r) / 65535.0);
}

/* 0, or a magnitude 2^e (1 + m/256) with e in [-8, emax], on the grid (at least 2^-8 unless 0) */
static double mag(rd_t *r, int emax)
{
    const unsigned b = u8(r), m = u8(r);
    double x;
    if (b == 0u) {
        return 0.0;
    }
    x = ldexp(1.0 + (double)m / 256.0, -8 + (int)(b % (unsigned)(emax + 9)));
    x = grid(x);
    return (x < 1.0 / 256.0) ? 1.0 / 256.0 : x;
}

/* a positive magnitude */
static double pmag(rd_t *r, int emax)
{
    const double x = mag(r, emax);
    return (x > 0.0) ? x : 1.0 / 256.0;
}

static int wild; /* float targets: huge values allowed (init must refuse what can overflow) */

static double big(rd_t *r, int emax)
{
    if (wild && (u8(r) & 7u) == 0u) {
        return ldexp(1.0 + (double)u8(r) / 256.0, 60 + (int)(u8(r) % 68u)); /* 2^60 .. 2^127 */
    }
    return mag(r, emax);
}

static void draw_cfg(rd_t *r, fz_cfg_t *c)
{
    static const uint32_t dts[8] = { 31u, 100u, 250u, 500u, 1000u, 2000u, 10000u, 10000000u };
    int i;
    memset(c, 0, sizeof *c);
    wild = !ASSG_FIXED && (u8(r) & 0x0Fu) == 0u;
    c->dt_us = ((u8(r) & 1u) != 0u) ? dts[u8(r) & 7u] : 31u + u16(r) * 3u;
    c->y_min = lin(r, -2000.0, 1000.0);
    c->y_max = c->y_min + pmag(r, 13);                 /* span up to 16 384 */
    c->u_max = pmag(r, 13);
    c->u_min = ((u8(r) & 1u) != 0u) ? -c->u_max : -mag(r, 13);
    c->d_tau = ((u8(r) & 3u) == 0u) ? 0.0 : mag(r, 0) / 16.0;
    c->d_tau = grid(c->d_tau);
    c->w = ((u8(r) & 1u) != 0u) ? (double)(u8(r) & 1u) : lin(r, 0.0, 1.0);
    if (wild && (u8(r) & 3u) == 0u) {
        c->y_max = ldexp(1.0, 100 + (int)(u8(r) % 27u));
    }
    c->kp = big(r, 12);
    c->ki = big(r, 10);
    c->kd = big(r, 4);
    c->i_max = big(r, 12);
    c->i_min = -mag(r, 12);
    c->e_scale = pmag(r, 10);
    c->de_scale = pmag(r, 12);
    for (i = 0; i < 3; i++) {
        c->dk[i] = big(r, 8);
    }
    c->c1 = pmag(r, 8);
    c->c0 = pmag(r, 10);
    c->k_max = big(r, 10);
    c->beta = pmag(r, 8);
    c->ilim = pmag(r, 8);
    for (i = 0; i < 3; i++) {
        const double k = (i == 0) ? c->kp : ((i == 1) ? c->ki : c->kd);
        c->kmin[i] = grid(fmax(0.0, k - mag(r, 8)));
        c->kmax[i] = k + big(r, 8);
        c->eta[i] = ((u8(r) & 1u) != 0u) ? 0.0 : ldexp(1.0, -(int)(3u + u8(r) % 28u));
    }
    c->s_dead = mag(r, 6);
    c->leak = lin(r, 0.0, 0.5);
    c->n1 = (uint8_t)(4u + u8(r) % 13u);
    c->n2 = (uint8_t)(4u + u8(r) % 13u);
    c->level1 = pmag(r, 10);
    c->level2 = pmag(r, 10);
    c->delta_min = lin(r, 0.125, 8.0);
    c->delta_max = grid(fmin(32.0, c->delta_min + pmag(r, 5)));
    c->delta_init = lin(r, c->delta_min, c->delta_max);
    c->k_sg = lin(r, -8.0, 8.0);
    c->comp_limit = mag(r, 8);
    c->preview = lin(r, 0.0, 1.0);
    c->pred_weight = lin(r, 0.0, 1.0);
    c->sgp_e_scale = pmag(r, 8);
    c->sgp_de_scale = pmag(r, 10);
    c->r_scale = pmag(r, 4);
    c->dr_scale = pmag(r, 8);
    c->de_tau = grid(mag(r, 0) / 64.0);
#if FUZZ_CTL == FZ_ADRC || FUZZ_CTL == FZ_SMITHPID
    /* drawn last and only here, so that the other targets read their corpora as before */
    c->omega_o = pmag(r, 14);                          /* omega T beyond 1 is refused */
    c->omega_c = pmag(r, 12);
    c->b0 = big(r, 14);
    c->rd_max = mag(r, 14);
    c->rdd_max = mag(r, 14);
    c->kv = big(r, 8);
    c->tau_m = grid(mag(r, 0) / 8.0);
    c->t_f = grid(mag(r, 0) / 8.0);
    c->delay = u8(r) % 40u;                            /* beyond ASSG_SMITHPID_DELAY_MAX (32) is refused */
#endif
#if FUZZ_CTL == FZ_PID_FF || FUZZ_CTL == FZ_ASSG_FF
    /* the feedforward (only its targets draw it: the other targets read the same bytes as before) */
    c->k_v = big(r, 4);
    c->k_a = big(r, 0) / 64.0;
    c->rd_max = pmag(r, 13);
    c->rdd_max = pmag(r, 14);
#endif
}

/* a value for r or y: mostly inside the range, now and then at an end or beyond it */
static double draw_in(rd_t *r, double lo, double hi)
{
    const unsigned k = u8(r);
    const double span = hi - lo;
    switch (k & 7u) {
    case 0:
        return lo;
    case 1:
        return hi;
    case 2:
        return grid(lo - 1.0 / 256.0);
    case 3:
        return grid(hi + 1.0 / 256.0);
    case 4:
        return ((k & 8u) != 0u) ? 32767.0 : -32768.0;       /* the fixed build's extremes */
    case 5:
        return wild ? (((k & 8u) != 0u) ? 1e36 : -1e36) : lin(r, lo - 0.25 * span, hi + 0.25 * span);
    default:
        return lin(r, lo, hi);
    }
}

#if FZ_AGREE
/* the agreement check of the fixed targets (see the head of the file) */
typedef struct {
    int on;
    unsigned k;            /* steps compared */
    double a, b, c;        /* tol_k = a + k b + c (derived in agree_init) */
} agree_t;

static void agree_init(agree_t *g, const fz_cfg_t *c)
{
    const double lsb = 1.0 / 65536.0, inv_dt = 1e6 / (double)c->dt_us;
    const double span = c->y_max - c->y_min;
    const double yb = fmax(fabs(c->y_min), fabs(c->y_max)), rb = yb + span;
    const double eb = rb + yb, ds = 2.0 * (c->w * rb + yb), deb = ds * inv_dt;
    /* the derivative: w r (0.5 LSB) in two samples and 1/dt (0.5 LSB) give, after the difference
     * times 1/dt and its rounding, |de_fixed - de| <= 2 LSB / dt + 2^-17 |d dsig| + 2 LSB */
    const double ed = 2.0 * lsb * inv_dt + ds * lsb + 2.0 * lsb;
    g->on = (c->d_tau == 0.0);
    g->k = 0u;
#if FUZZ_CTL == FZ_PID
    {
        const double il = c->i_max - c->i_min;
        /* kd de, the roundings of P, I, D and the sum; the integrator's roundings per step (fixed:
         * round(ki e) and dt in Q4.27; float: binary32 sums); float: 2^-21 of every term */
        g->a = 8.0 * lsb + c->kd * ed;
        g->b = 2.0 * lsb * (double)c->dt_us * 1e-6 + c->ki * eb * 0x1p-26 + il * 0x1p-22;
        g->c = 0x1p-21 * (c->kp * eb + il + c->kd * deb);
    }
#else
    {
        /* int(e): per step e dt with dt in Q4.27 and the roundings (fixed), binary32 sums (float);
         * S = de + c1 e + c0 int(e); u_sw = k_max sat(S / beta) is k_max / beta Lipschitz in S,
         * plus |S| times the rounding of 1/beta */
        const double sb = deb + c->c1 * eb + c->c0 * c->ilim;
        const double es0 = ed + 4.0 * lsb, lip = c->k_max / c->beta;
        g->a = 8.0 * lsb + c->ki * lsb + c->kd * ed + lip * es0 + c->k_max * sb * lsb;
        g->b = (eb * 0x1p-27 + c->ilim * 0x1p-24 + 0x1p-30) * (c->ki + lip * c->c0);
        g->c = 0x1p-21 * (c->kp * eb + c->ki * c->ilim + c->kd * deb + c->k_max + lip * sb);
    }
#endif
}

static void agree_step(agree_t *g, const fz_out_t *x, const fz_out_t *f, double r, double y)
{
    double tol;
    if (!g->on) {
        return;
    }
    if (x->status != f->status || fabs(r) >= 32768.0 || fabs(y) >= 32768.0) {
        /* one build accepted what the other refused, or an input only the float build represents:
         * the states part (unless both refused it) */
        g->on = (x->status != 0 && f->status != 0);
        return;
    }
    if (x->status != 0) {
        return; /* both refused: the states did not move */
    }
    if (x->sat != 0u || x->sat_dir != f->sat_dir) {
        g->on = 0; /* the fixed build saturated, or the builds clipped differently: they may part */
        return;
    }
    g->k++;
    tol = g->a + (double)g->k * g->b + g->c;
    FZ_COUNT(st_compared++);
    FZ_COUNT(st_ratio = fmax(st_ratio, fabs(x->u - f->u) / tol));
    if (!(fabs(x->u - f->u) <= tol)) {
        fprintf(stderr, "fuzz_ctl: fixed %.9g and float %.9g differ by %.3g > %.3g at step %u (r %.9g, y %.9g)\n",
                x->u, f->u, fabs(x->u - f->u), tol, g->k, r, y);
        abort();
    }
}
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    rd_t rd;
    fz_cfg_t c;
    unsigned steps = 0u;
    double r_lo, r_hi, span;
#if FZ_AGREE
    agree_t g;
    int shadow;
#endif
    rd.p = data;
    rd.n = size;
    draw_cfg(&rd, &c);
    FZ_COUNT(st_inputs++);
    if (fz_init(FUZZ_CTL, &c) != 0) {
        return 0; /* refused: nothing to step (the init's own checks ran) */
    }
    FZ_COUNT(st_accepted++);
#if FZ_AGREE
    shadow = (f32_fz_init(FUZZ_CTL, &c) == 0);
    agree_init(&g, &c);
    g.on = g.on && shadow;
#endif
    span = c.y_max - c.y_min;
    r_lo = c.y_min - span;
    r_hi = c.y_max + span;
    while (rd.n > 0u && steps < FZ_STEPS) {
        const unsigned kind = u8(&rd) % 5u, len = 1u + u8(&rd) % 64u;
        const double ra = draw_in(&rd, r_lo, r_hi), rb = draw_in(&rd, r_lo, r_hi);
        const double ya = draw_in(&rd, c.y_min, c.y_max), yb = draw_in(&rd, c.y_min, c.y_max);
        unsigned j;
        for (j = 0u; j < len && steps < FZ_STEPS; j++, steps++) {
            double r, y;
            fz_out_t o;
            switch (kind) {
            case 0: /* a step to (ra, ya) */
                r = ra;
                y = ya;
                break;
            case 1: /* a ramp from (ra, ya) to (rb, yb) */
                r = grid(ra + (rb - ra) * (double)j / (double)len);
                y = grid(ya + (yb - ya) * (double)j / (double)len);
                break;
            case 2: /* jumps between the two */
                r = ((j & 1u) != 0u) ? rb : ra;
                y = ((j & 1u) != 0u) ? yb : ya;
                break;
            case 3: /* the ends of the ranges */
                r = ((j & 1u) != 0u) ? r_hi : r_lo;
                y = ((j & 2u) != 0u) ? c.y_max : c.y_min;
                break;
            default: /* drawn anew */
                r = draw_in(&rd, r_lo, r_hi);
                y = draw_in(&rd, c.y_min, c.y_max);
                break;
            }
            fz_step(r, y, &o);
            FZ_COUNT(st_steps++);
            FZ_COUNT(st_ok += (o.status == 0));
#if FZ_AGREE
            if (shadow) {
                fz_out_t f;
                f32_fz_step(r, y, &f);
                agree_step(&g, &o, &f, r, y);
            }
#endif
        }
    }
    return 0;
}
