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
 * The fixed build's targets also run the float build (its adapter and library
 * renamed to f32_*) on the same data and check the agreement of the two
 * commands within the tolerance derived below (agree_t), on configurations
 * without a derivative filter, until the first discrete decision that differs
 * between the builds (a status, the clipping, the ASPID's dead zone) or a
 * saturation of the fixed build; ASSG where its predictor is a pass-through.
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
/* the agreement check: the fixed targets of the paper's controllers and ASPID (ids 0..4); the targets of
 * the baselines beyond the paper (adrc, smithpid, pid_ff, assg_ff) check each build's invariant only */
#define FZ_AGREE (ASSG_FIXED && FUZZ_CTL <= FZ_ASSG)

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
        c->eta[i] = ((u8(r) & 1u) != 0u) ? 0.0 : ldexp(1.0, -(int)(3u + u8(r) % 25u)); /* 2^-3..2^-27: exact in Q4.27 */
    }
    c->s_dead = mag(r, 6);
    c->leak = lin(r, 0.0, 0.5);
    c->law = u8(r) & 1u;
    for (i = 0; i < 3; i++) { /* law 1: sigma in [2^-27, 1/2] */
        c->sigma[i] = (c->law == 0u) ? 0.0 : ldexp(1.0, -(int)(1u + u8(r) % 27u));
    }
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
#if ASSG_FIXED && FUZZ_CTL == FZ_FPID
    if ((u8(r) & 1u) != 0u) { /* half of the inputs: scales whose inverses both builds hold exactly */
        c->e_scale = ldexp(1.0, (int)(u8(r) % 11u));
        c->de_scale = ldexp(1.0, (int)(u8(r) % 13u));
    }
#endif
#if ASSG_FIXED && FUZZ_CTL == FZ_ASSG
    if ((u8(r) & 3u) != 0u) { /* 3/4 of the inputs: the predictor a pass-through, compared with the float build */
        c->preview = 0.0;
        c->pred_weight = 0.0;
        c->comp_limit = 0.0;
    }
#endif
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
/*
 * The agreement check of the fixed targets.  Fixed and float build run the same configuration on the
 * same inputs (r, y on the 2^-8 grid, so e = r - y is exact in both); the fuzzer drives r and y
 * directly (no plant), so the builds' differences do not feed back through a loop and every bound
 * below is a sum of the roundings of both builds, accumulated over the steps compared:
 *
 *   fixed: each Q16.16 operation rounds by at most 1/2 LSB (LSB = 2^-16), the integrators (Q32.32)
 *          take e dt with dt in Q4.27, 1/dt and 1/beta are rounded to Q16.16;
 *   float: each binary32 operation rounds by at most 2^-24 relative; a term of a sum of a few
 *          operations is taken with 2^-21 relative.
 *
 * PID and SMC-PID: tol_k = a + k b + c (agree_init).  FPID: the same with the gains at kp0 + dkp_max
 * (their upper bound), plus the difference of the fuzzy gains (fpid_gain_err), which the fuzzy map
 * propagates with its Lipschitz constant.  ASPID: the SMC-PID's tolerance with the gains at their
 * upper bounds, plus the accumulated bound dk[i] on the difference of the adapted gains (aspid_tol).
 * ASSG: compared on the configurations where its smart grey predictor is a pass-through in both
 * builds (preview = 0: rhat = r; pred_weight = 0: yhat = y; comp_limit = 0: du = 0), where ASSG is
 * the ASPID of (r, y) exactly, with the ASPID's tolerance.  With the predictor active the GM(1,1)
 * fit (a least-squares exponential over n samples, then exp(a delta)) is not Lipschitz in any
 * useful sense: a difference of one LSB in the window moves a near-singular fit by an unbounded
 * amount, so no derived tolerance exists; there the fuzzer checks each build's invariant only.
 *
 * Comparison stops for good (g->on = 0) at the first discrete decision that differs between the
 * builds, or that the bound does not cover: a status (one refused what the other accepted), the
 * output clipping (sat_dir: the anti-windup decision of the next step), the ASPID's adaptation
 * decision (dead zone |S| > s_dead and no clipping), or any saturation of the fixed build.  The
 * clamps in between (a gain into [k_min, k_max], the integrators into their limits, a fuzzy input
 * into [-1, 1], a gain at >= 0) are 1-Lipschitz and need no stop.
 */
typedef struct {
    int on;
    unsigned k;            /* steps compared */
    double a, b, c;        /* tol_k = a + k b + c (+ the gains' part, below) */
    double eb, deb, ed;    /* |e|, |de| bounds and the bound on the difference of de */
#if FUZZ_CTL == FZ_PID || FUZZ_CTL == FZ_FPID
    double kp, ki, kd, il; /* the float roundings' part at this step's |e|, |de|, |I|: 2^-21 (kp |e| + |I| + kd |de|) */
    double imax, dts, iabs; /* the bound on |I|: min(max(-i_min, i_max), sum ki |e| dt) */
    double w, inv_dt, pdsig, pde; /* w r - y and de of the previous step, exact (from r, y) */
    double pmag, pfde, pxde; /* |w r| + |y|, the bounds on the float and fixed de's errors, previous step */
#endif
#if FUZZ_CTL == FZ_FPID
    double dinv[2];        /* the difference of 1/e_scale, 1/de_scale between the builds */
    double inv_des, dt, dkm[3], k0[3];
    double isum;           /* the integrator's part of the fuzzy ki's difference so far */
#elif FUZZ_CTL == FZ_ASPID || FUZZ_CTL == FZ_ASSG
    double dk[3];          /* the bound on |k_fixed - k_float| of each adapted gain so far */
    double xb[3];          /* |e|, |int e|, |de| bounds: the gradient's regressors */
    double sb, es0, ibeta; /* |S| bound, the difference of S without int(e), the integrator's per-step bound */
    double eta[3], kmax[3];
#endif
} agree_t;

/* the SMC-PID part (eq. 9, 15-16, 22) with the gains kp, ki, kd: a, b, c of tol_k = a + k b + c */
#if FUZZ_CTL != FZ_PID && FUZZ_CTL != FZ_FPID
static void smc_tol(agree_t *g, const fz_cfg_t *c, double kp, double ki, double kd)
{
    const double lsb = 1.0 / 65536.0;
    /* int(e): per step e dt with dt in Q4.27 and the roundings (fixed), binary32 sums (float);
     * S = de + c1 e + c0 int(e); u_sw = k_max sat(S / beta) is k_max / beta Lipschitz in S,
     * plus |S| times the rounding of 1/beta */
    const double sb = g->deb + c->c1 * g->eb + c->c0 * c->ilim;
    const double es0 = g->ed + 4.0 * lsb, lip = c->k_max / c->beta;
    g->a = 8.0 * lsb + ki * lsb + kd * g->ed + lip * es0 + c->k_max * sb * lsb;
    g->b = (g->eb * 0x1p-27 + c->ilim * 0x1p-24 + 0x1p-30) * (ki + lip * c->c0);
    g->c = 0x1p-21 * (kp * g->eb + ki * c->ilim + kd * g->deb + c->k_max + lip * sb);
}
#endif

#if FUZZ_CTL == FZ_FPID
/* |1/s (fixed) - 1/s (float)|: the fixed quotient is within 1 LSB of 1/s, exact when 1/s is a Q16.16
 * value; the float one is 1/s rounded to binary32 (computed here as the library does) */
static double inv_err(double s)
{
    const double x = 1.0 / s, fx = fz_real(x), fl = (double)(1.0f / (float)s);
    return ((fx == x) ? 0.0 : 1.0 / 65536.0) + fabs(fl - x);
}
#endif

static void agree_init(agree_t *g, const fz_cfg_t *c)
{
    const double lsb = 1.0 / 65536.0, inv_dt = 1e6 / (double)c->dt_us;
    const double span = c->y_max - c->y_min;
    const double yb = fmax(fabs(c->y_min), fabs(c->y_max)), rb = yb + span;
    const double eb = rb + yb, ds = 2.0 * (c->w * rb + yb), deb = ds * inv_dt;
    /* the derivative: w r (0.5 LSB) in two samples and 1/dt (0.5 LSB) give, after the difference
     * times 1/dt and its rounding, |de_fixed - de| <= 2 LSB / dt + 2^-17 |d dsig| + 2 LSB */
    const double ed = 2.0 * lsb * inv_dt + ds * lsb + 2.0 * lsb;
    memset(g, 0, sizeof *g);
    g->on = (c->d_tau == 0.0);
    g->eb = eb;
    g->deb = deb;
    g->ed = ed;
#if FUZZ_CTL == FZ_PID || FUZZ_CTL == FZ_FPID
    {
        const double il = c->i_max - c->i_min;
        double kp = c->kp, ki = c->ki, kd = c->kd;
#if FUZZ_CTL == FZ_FPID
        kp += c->dk[0];
        ki += c->dk[1];
        kd += c->dk[2];
        g->dinv[0] = inv_err(c->e_scale);
        g->dinv[1] = inv_err(c->de_scale);
        g->inv_des = 1.0 / c->de_scale;
        g->dt = (double)c->dt_us * 1e-6;
        g->dkm[0] = c->dk[0];
        g->dkm[1] = c->dk[1];
        g->dkm[2] = c->dk[2];
        g->k0[0] = c->kp;
        g->k0[1] = c->ki;
        g->k0[2] = c->kd;
#endif
        /* kd de, the roundings of P, I, D and the sum; the integrator's roundings per step (fixed:
         * round(ki e) and dt in Q4.27; float: binary32 sums); float: 2^-21 of every term, taken at
         * each step's |e| and |de| (agree_step) */
        g->a = 8.0 * lsb; /* + kd times the fixed de's error, at each step (agree_step) */
        g->b = 2.0 * lsb * (double)c->dt_us * 1e-6 + ki * eb * 0x1p-26 + il * 0x1p-22;
        g->c = 0.0; /* formed at each step from its |e| and |de| (agree_step) */
        g->kp = kp;
        g->ki = ki;
        g->kd = kd;
        g->imax = fmax(-c->i_min, c->i_max);
        g->dts = (double)c->dt_us * 1e-6;
        g->il = il;
        g->w = c->w;
        g->inv_dt = inv_dt;
    }
#elif FUZZ_CTL == FZ_SMCPID
    smc_tol(g, c, c->kp, c->ki, c->kd);
#else
    {
        int i;
        for (i = 0; i < 3; i++) {
            g->eta[i] = c->eta[i];
            g->kmax[i] = c->kmax[i];
        }
        smc_tol(g, c, c->kmax[0], c->kmax[1], c->kmax[2]);
        g->xb[0] = eb;
        g->xb[1] = c->ilim;
        g->xb[2] = deb;
        g->sb = deb + c->c1 * eb + c->c0 * c->ilim;
        g->es0 = ed + 4.0 * lsb + 0x1p-21 * g->sb;
        g->ibeta = eb * 0x1p-27 + c->ilim * 0x1p-24 + 0x1p-30;
    }
#if FUZZ_CTL == FZ_ASSG
    /* compared only where the predictor is a pass-through in both builds (see the head of the comment) */
    g->on = g->on && c->preview == 0.0 && c->pred_weight == 0.0 && c->comp_limit == 0.0;
#endif
#endif
}

#if FUZZ_CTL == FZ_ASPID || FUZZ_CTL == FZ_ASSG
/*
 * The adapted gains (eq. 21, aspid.c): k <- clamp(k + eta S x - leak (k - k0)), and under law 1 on every
 * step k <- clamp(k - sigma (k - k0)).  With S, x of the
 * two builds within dS, dx of each other (|S| <= sb, |x| <= xb):
 *   |d(eta S x)| <= eta (dS xb + sb dx + dS dx + 2^-21 sb xb)   (the float product's rounding),
 * the leak and the clamp do not increase a difference (|1 - leak| <= 1; clamp 1-Lipschitz), and the
 * gain's own rounding per update is at most 2^-22 |k| (float: k + d and the leak term, 2^-24 each)
 * + 2^-31 (fixed: the Q32.32 products).  dS at step k: es0 (de, the roundings) + c0 k ibeta (int e).
 * The gains used at step k are those after k - 1 updates: the command's part sum dk_i xb_i.
 */
static double aspid_gain_part(const agree_t *g)
{
    return g->dk[0] * g->xb[0] + g->dk[1] * g->xb[1] + g->dk[2] * g->xb[2];
}

static void aspid_gain_update(agree_t *g, const fz_cfg_t *c)
{
    const double ds = g->es0 + c->c0 * (double)g->k * g->ibeta;
    const double dx[3] = { 0.0, (double)g->k * g->ibeta, g->ed };   /* e is exact in both builds */
    int i;
    for (i = 0; i < 3; i++) {
        g->dk[i] += g->eta[i] * (ds * g->xb[i] + g->sb * dx[i] + ds * dx[i] + 0x1p-21 * g->sb * g->xb[i]) +
                    0x1p-22 * g->kmax[i] + 0x1p-31;
    }
}
#endif

#if FUZZ_CTL == FZ_FPID
/*
 * The fuzzy gains k = max(k0 + F(x1, x2), 0), x1 = e / e_scale, x2 = de(k-1) / de_scale, both clamped
 * to [-1, 1].  F (docs/fuzzy.md) = sum w_j c_j / H over the four rules of the cell, w_j = min(mu1, mu2),
 * each mu piecewise linear in x with slope (7 - 1) / 2 = 3, and H = sum w_j >= 1 (min(a, c) + min(a, d)
 * >= a for c + d = 1), |c_j - F| <= 2 dk: |dF| <= 4 * 3 * (|dx1| + |dx2|) * 2 dk, L = 24 dk, the same in
 * every cell and continuous across them.  At this step's exact e and the previous step's exact de the
 * inputs of the builds differ by
 *   dx1 <= |e| d(1/e_scale) + 1/2 LSB + 2^-24,  dx2 <= |de| d(1/de_scale) + d(de) / de_scale + 1/2 LSB + 2^-24
 * (the products' roundings: 1/2 LSB fixed, 2^-24 |x| float with |x| <= 1 where it matters; d(de) the
 * two builds' de errors of the previous step), d(1/s) = |1/s (fixed) - 1/s (float)| (inv_err), each at
 * most 2 after the clamp.  F's own roundings: the fixed memberships rounded to 2^-17 move F by at most
 * 4 2^-17 2 dk / H = 2^-14 dk, the four products w c, the sum and the division by 3 LSB, the centres
 * dk (j - 3) / 3 by 1 LSB; float 2^-20 dk; k0 + F: 1/2 LSB and 2^-24 k (6 LSB in all for the LSBs).
 */
static double fpid_gain_err(const agree_t *g, int i, double e, double pde_err)
{
    const double lsb = 1.0 / 65536.0;
    const double dx1 = fmin(2.0, fabs(e) * g->dinv[0] + 0.5 * lsb + 0x1p-24);
    const double dx2 = fmin(2.0, fabs(g->pde) * g->dinv[1] + pde_err * g->inv_des + 0.5 * lsb + 0x1p-24);
    return 24.0 * g->dkm[i] * (dx1 + dx2) + g->dkm[i] * (0x1p-14 + 0x1p-20) + 6.0 * lsb +
           0x1p-24 * (g->k0[i] + g->dkm[i]);
}
#endif

static void agree_step(agree_t *g, const fz_cfg_t *c, const fz_out_t *x, const fz_out_t *f, double r, double y)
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
#if FUZZ_CTL == FZ_ASPID || FUZZ_CTL == FZ_ASSG
    tol += aspid_gain_part(g);
#elif FUZZ_CTL == FZ_PID || FUZZ_CTL == FZ_FPID
    {
        const double lsb = 1.0 / 65536.0;
        /* this step's exact e and de (no filter: de is the difference quotient, 0 on the first step) */
        const double e = r - y, dsig = g->w * r - y, de = (g->k == 1u) ? 0.0 : (dsig - g->pdsig) * g->inv_dt;
        /* the float de: w r - y rounded (2^-23 of |w r| + |y|) in both samples, times 1/dt, rounded */
        const double wry = fabs(g->w * r) + fabs(y);
        const double fde = (g->k == 1u) ? 0.0 : 0x1p-22 * (wry + g->pmag) * g->inv_dt + 0x1p-22 * fabs(de);
        /* the fixed de: w r - y is exact (w and r on the 2^-8 grid: w r on the 2^-16 grid), so only
         * 1/dt (1/2 LSB) times the difference and the product's rounding (1/2 LSB) remain */
        const double xde = (g->k == 1u) ? 0.0 : fabs(dsig - g->pdsig) * 0.5 * lsb + 0.5 * lsb;
        /* |I| <= min(its limits, sum ki |e| dt so far) */
        g->iabs = fmin(g->imax, g->iabs + g->ki * fabs(e) * g->dts);
        tol += 0x1p-21 * (g->kp * fabs(e) + g->iabs) + g->kd * (xde + fde + 0x1p-21 * fabs(de));
#if FUZZ_CTL == FZ_FPID
        {
            /* the fuzzy gains' difference: kp e and kd de in the sum, ki e dt in the integrator */
            const double pde_err = (g->k <= 2u) ? 0.0 : g->pxde + g->pfde;
            g->isum += fpid_gain_err(g, 1, e, pde_err) * fabs(e) * g->dt;
            tol += fpid_gain_err(g, 0, e, pde_err) * fabs(e) + fpid_gain_err(g, 2, e, pde_err) * fabs(de) + g->isum;
        }
#endif
        g->pdsig = dsig;
        g->pde = de;
        g->pmag = wry;
        g->pfde = fde;
        g->pxde = xde;
    }
#endif
    FZ_COUNT(st_compared++);
    FZ_COUNT(st_ratio = fmax(st_ratio, fabs(x->u - f->u) / tol));
    if (!(fabs(x->u - f->u) <= tol)) {
        fprintf(stderr, "fuzz_ctl: fixed %.9g and float %.9g differ by %.3g > %.3g at step %u (r %.9g, y %.9g)\n",
                x->u, f->u, fabs(x->u - f->u), tol, g->k, r, y);
        fprintf(stderr, "fuzz_ctl: dt %u us, u %g..%g, y %g..%g, w %g, k %g %g %g, c1 %g c0 %g k_max %g beta %g "
                "ilim %g, eta %g %g %g, kmax %g %g %g, law %u, sigma %g %g %g, leak %g, s_dead %g\n",
                (unsigned)c->dt_us, c->u_min, c->u_max, c->y_min, c->y_max, c->w, c->kp, c->ki, c->kd, c->c1, c->c0,
                c->k_max, c->beta, c->ilim, c->eta[0], c->eta[1], c->eta[2], c->kmax[0], c->kmax[1], c->kmax[2],
                c->law, c->sigma[0], c->sigma[1], c->sigma[2], c->leak, c->s_dead);
        abort();
    }
#if FUZZ_CTL == FZ_ASPID || FUZZ_CTL == FZ_ASSG
    if (x->adapted != f->adapted) {
        g->on = 0; /* the dead-zone decision differs: the gains part from here on */
        return;
    }
    if (x->adapted) {
        aspid_gain_update(g, c);
    }
    if (c->law != 0u) {
        /* law 1 on every step: k - sigma (k - k0), contracting a difference (|1 - sigma| <= 1), the
         * clamp 1-Lipschitz; the roundings as for an update */
        int i;
        for (i = 0; i < 3; i++) {
            g->dk[i] += 0x1p-22 * g->kmax[i] + 0x1p-31;
        }
    }
#endif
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
                agree_step(&g, &c, &o, &f, r, y);
            }
#endif
        }
    }
    return 0;
}
