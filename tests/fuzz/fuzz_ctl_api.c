/*
 * The adapter of one number build for the controller fuzz targets (fuzz_ctl.h):
 * builds the library's configurations from doubles, runs a step and checks the
 * invariant of docs/controller.md ("Input bounds and the envelope") on it.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "assg/assg.h"
#include "assg_test_cfg.h"
#include "fuzz_ctl.h"

static int kind = -1;
static union {
    assg_pid_t pid;
    assg_fpid_t fpid;
    assg_smcpid_t smc;
    assg_aspid_t aspid;
    assg_ctrl_t assg;
} inst, before;
static assg_real_t u_lo, u_hi, y_lo, y_hi, r_lo, r_hi; /* the loop's limits and the declared input ranges */
static assg_real_t kbound[3][2];                       /* the gains' bounds (ASPID, ASSG; FPID: [0, k0 + dk]) */
static assg_real_t comp;                               /* ASSG: |du| <= comp_limit */

static void fail(const char *what, double r, double y, double u, int st)
{
    fprintf(stderr, "fuzz_ctl (%s, controller %d): %s: r %.9g y %.9g u %.9g status %d\n",
            ASSG_FIXED ? "fixed" : "float", kind, what, r, y, u, st);
    abort();
}

static assg_real_t rv(double x)
{
    assg_sat_t s = 0;
    return assg_from_double(x, &s);
}

static assg_coef_t cv(double x)
{
    assg_sat_t s = 0;
    return assg_c_from_double(x, &s);
}

double fz_real(double x)
{
    return assg_to_double(rv(x));
}

static assg_loop_cfg_t loop_cfg(const fz_cfg_t *c)
{
    assg_loop_cfg_t l;
    memset(&l, 0, sizeof l);
    l.dt_us = c->dt_us;
    l.u_min = rv(c->u_min);
    l.u_max = rv(c->u_max);
    l.y_min = rv(c->y_min);
    l.y_max = rv(c->y_max);
    l.d_tau = rv(c->d_tau);
    l.d_ref_weight = rv(c->w);
    return l;
}

static assg_smcpid_cfg_t smc_cfg(const fz_cfg_t *c)
{
    assg_smcpid_cfg_t s;
    memset(&s, 0, sizeof s);
    s.loop = loop_cfg(c);
    s.kp = rv(c->kp);
    s.ki = rv(c->ki);
    s.kd = rv(c->kd);
    s.c1 = rv(c->c1);
    s.c0 = rv(c->c0);
    s.k_max = rv(c->k_max);
    s.beta = rv(c->beta);
    s.integ_limit = rv(c->ilim);
    return s;
}

static assg_aspid_cfg_t aspid_cfg(const fz_cfg_t *c)
{
    assg_aspid_cfg_t a;
    memset(&a, 0, sizeof a);
    a.smc = smc_cfg(c);
    a.eta_p = cv(c->eta[0]);
    a.eta_i = cv(c->eta[1]);
    a.eta_d = cv(c->eta[2]);
    a.kp_min = rv(c->kmin[0]);
    a.kp_max = rv(c->kmax[0]);
    a.ki_min = rv(c->kmin[1]);
    a.ki_max = rv(c->kmax[1]);
    a.kd_min = rv(c->kmin[2]);
    a.kd_max = rv(c->kmax[2]);
    a.s_dead = rv(c->s_dead);
    a.leak = cv(c->leak);
    a.law = (uint8_t)c->law;
    a.sigma_p = cv(c->sigma[0]);
    a.sigma_i = cv(c->sigma[1]);
    a.sigma_d = cv(c->sigma[2]);
    for (int i = 0; i < 3; i++) {
        kbound[i][0] = rv(c->kmin[i]);
        kbound[i][1] = rv(c->kmax[i]);
    }
    return a;
}

static void set_ranges(const assg_loop_cfg_t *l)
{
    u_lo = l->u_min;
    u_hi = l->u_max;
    y_lo = l->y_min;
    y_hi = l->y_max;
    /* the extended range [y_min - span, y_max + span] as the build forms it (ctl_common.c) */
#if ASSG_FIXED
    {
        const double span = assg_to_double(l->y_max) - assg_to_double(l->y_min);
        r_lo = rv(assg_to_double(l->y_min) - span); /* exact, saturated to the format */
        r_hi = rv(assg_to_double(l->y_max) + span);
    }
#else
    {
        const float span = l->y_max - l->y_min;
        r_lo = l->y_min - span;
        r_hi = l->y_max + span;
    }
#endif
}

int fz_init(int ctl, const fz_cfg_t *c)
{
    int st = ASSG_ERR_ARG;
    kind = ctl;
    memset(&inst, 0, sizeof inst);
    switch (ctl) {
    case FZ_PID: {
        assg_pid_cfg_t p;
        memset(&p, 0, sizeof p);
        p.loop = loop_cfg(c);
        p.kp = rv(c->kp);
        p.ki = rv(c->ki);
        p.kd = rv(c->kd);
        p.i_min = rv(c->i_min);
        p.i_max = rv(c->i_max);
        set_ranges(&p.loop);
        st = assg_pid_init(&inst.pid, &p);
        break;
    }
    case FZ_FPID: {
        assg_fpid_cfg_t f;
        memset(&f, 0, sizeof f);
        f.pid.loop = loop_cfg(c);
        f.pid.kp = rv(c->kp);
        f.pid.ki = rv(c->ki);
        f.pid.kd = rv(c->kd);
        f.pid.i_min = rv(c->i_min);
        f.pid.i_max = rv(c->i_max);
        f.e_scale = rv(c->e_scale);
        f.de_scale = rv(c->de_scale);
        f.dkp_max = rv(c->dk[0]);
        f.dki_max = rv(c->dk[1]);
        f.dkd_max = rv(c->dk[2]);
        set_ranges(&f.pid.loop);
        /* k0 + dk_max, plus the roundings of the centres max (j - 3) / 3, of the weighted mean and of
         * the sum k0 + dk: 2^-20 relative and 4 LSB */
        kbound[0][1] = rv((assg_to_double(f.pid.kp) + assg_to_double(f.dkp_max)) * (1.0 + 0x1p-20) + 4.0 * ASSG_REAL_LSB);
        kbound[1][1] = rv((assg_to_double(f.pid.ki) + assg_to_double(f.dki_max)) * (1.0 + 0x1p-20) + 4.0 * ASSG_REAL_LSB);
        kbound[2][1] = rv((assg_to_double(f.pid.kd) + assg_to_double(f.dkd_max)) * (1.0 + 0x1p-20) + 4.0 * ASSG_REAL_LSB);
        st = assg_fpid_init(&inst.fpid, &f);
        break;
    }
    case FZ_SMCPID: {
        const assg_smcpid_cfg_t s = smc_cfg(c);
        set_ranges(&s.loop);
        st = assg_smcpid_init(&inst.smc, &s);
        break;
    }
    case FZ_ASPID: {
        const assg_aspid_cfg_t a = aspid_cfg(c);
        set_ranges(&a.smc.loop);
        st = assg_aspid_init(&inst.aspid, &a);
        break;
    }
    case FZ_ASSG: {
        assg_ctrl_cfg_t a = assg_test_ctrl_cfg();
        a.aspid = aspid_cfg(c);
        a.sgp.dt_us = c->dt_us;
        a.sgp.gm1.n = c->n1;
        a.sgp.gm1.level = rv(c->level1);
        a.sgp.gm2.n = c->n2;
        a.sgp.gm2.level = rv(c->level2);
        a.sgp.delta_min = rv(c->delta_min);
        a.sgp.delta_max = rv(c->delta_max);
        a.sgp.delta_init = rv(c->delta_init);
        a.sgp.k_sg = rv(c->k_sg);
        a.sgp.comp_limit = rv(c->comp_limit);
        a.sgp.preview = rv(c->preview);
        a.sgp.pred_weight = rv(c->pred_weight);
        a.sgp.e_scale = rv(c->sgp_e_scale);
        a.sgp.de_scale = rv(c->sgp_de_scale);
        a.sgp.r_scale = rv(c->r_scale);
        a.sgp.dr_scale = rv(c->dr_scale);
        a.sgp.de_tau = rv(c->de_tau);
        comp = a.sgp.comp_limit;
        set_ranges(&a.aspid.smc.loop);
        st = assg_ctrl_init(&inst.assg, &a);
        break;
    }
    default:
        break;
    }
    if (st != ASSG_OK) {
        kind = -1;
    }
    return st;
}

/* the instance byte for byte (padding included: a refused step must not write anything) */
static int same_bytes(const void *a, const void *b, size_t n)
{
    const unsigned char *x = (const unsigned char *)a, *y = (const unsigned char *)b;
    size_t i;
    for (i = 0; i < n; i++) {
        if (x[i] != y[i]) {
            return 0;
        }
    }
    return 1;
}

/* the direction of a saturation memory, -1, 0 or +1 */
static int dir(int8_t d)
{
    return (d > 0) ? 1 : ((d < 0) ? -1 : 0);
}

/* gain k (accumulator format) inside [lo, hi] */
static int acc_in(assg_acc_t k, assg_real_t lo, assg_real_t hi)
{
    return !assg_acc_lt(k, assg_acc_from_real(lo)) && !assg_acc_lt(assg_acc_from_real(hi), k);
}

static void check_aspid(const assg_aspid_t *a, double r, double y, double u)
{
    if (!acc_in(a->smc.kp, kbound[0][0], kbound[0][1]) || !acc_in(a->smc.ki, kbound[1][0], kbound[1][1]) ||
        !acc_in(a->smc.kd, kbound[2][0], kbound[2][1])) {
        fail("an adapted gain left its bounds", r, y, u, 0);
    }
}

void fz_step(double rd, double yd, fz_out_t *o)
{
    const assg_real_t r = rv(rd), y = rv(yd);
    const int in_range = (y >= y_lo && y <= y_hi && r >= r_lo && r <= r_hi) ? 1 : 0;
    assg_real_t u = ASSG_R(12345.0);
    assg_ctrl_info_t ci;
    assg_fpid_info_t fi;
    assg_aspid_info_t ai;
    int st = ASSG_ERR_STATE;
    int sd = 0, adapted = 0;
    assg_sat_t sat = 0;
    memcpy(&before, &inst, sizeof inst);
    switch (kind) {
    case FZ_PID:
        st = assg_pid_step(&inst.pid, r, y, &u, NULL);
        sd = dir(inst.pid.loop.sat_dir);
        sat = inst.pid.loop.sat;
        break;
    case FZ_FPID:
        st = assg_fpid_step(&inst.fpid, r, y, &u, &fi);
        if (st == ASSG_OK && (fi.kp < ASSG_R(0.0) || fi.ki < ASSG_R(0.0) || fi.kd < ASSG_R(0.0) ||
                              fi.kp > kbound[0][1] || fi.ki > kbound[1][1] || fi.kd > kbound[2][1])) {
            fail("a fuzzy gain left [0, k0 + dk_max]", rd, yd, assg_to_double(u), st);
        }
        sd = dir(inst.fpid.pid.loop.sat_dir);
        sat = inst.fpid.pid.loop.sat;
        break;
    case FZ_SMCPID:
        st = assg_smcpid_step(&inst.smc, r, y, &u, NULL);
        sd = dir(inst.smc.loop.sat_dir);
        sat = inst.smc.loop.sat;
        break;
    case FZ_ASPID:
        st = assg_aspid_step(&inst.aspid, r, y, &u, &ai);
        check_aspid(&inst.aspid, rd, yd, assg_to_double(u));
        adapted = (st == ASSG_OK) ? ai.adapted : 0;
        sd = dir(inst.aspid.smc.loop.sat_dir);
        sat = inst.aspid.smc.loop.sat;
        break;
    case FZ_ASSG:
        st = assg_ctrl_step(&inst.assg, r, y, &u, &ci);
        check_aspid(&inst.assg.aspid, rd, yd, assg_to_double(u));
        if (st == ASSG_OK) {
            if (!assg_is_finite(ci.sgp.y_hat) || ci.sgp.y_hat < r_lo || ci.sgp.y_hat > r_hi) {
                fail("the forecast left the extended range", rd, yd, assg_to_double(ci.sgp.y_hat), st);
            }
            if (!(ci.sgp.du >= -comp && ci.sgp.du <= comp)) {
                fail("the compensation left +-comp_limit", rd, yd, assg_to_double(ci.sgp.du), st);
            }
        }
        adapted = (st == ASSG_OK) ? ci.aspid.adapted : 0;
        sd = dir(inst.assg.aspid.smc.loop.sat_dir);
        (void)assg_ctrl_saturations(&inst.assg, &sat);
        break;
    default:
        fail("no instance", rd, yd, 0.0, st);
        break;
    }
    if (in_range) {
        if (st != ASSG_OK) {
            fail("an input inside the declared ranges was refused", rd, yd, assg_to_double(u), st);
        }
        if (!assg_is_finite(u) || u < u_lo || u > u_hi) {
            fail("the command is not finite or outside [u_min, u_max]", rd, yd, assg_to_double(u), st);
        }
    } else {
        if (st != ASSG_ERR_RANGE) {
            fail("an input outside the declared ranges was not refused with ASSG_ERR_RANGE", rd, yd,
                 assg_to_double(u), st);
        }
        if (u != assg_clamp(ASSG_R(0.0), u_lo, u_hi)) {
            fail("a refused input did not give the safe output", rd, yd, assg_to_double(u), st);
        }
        if (!same_bytes(&before, &inst, sizeof inst)) {
            fail("a refused input changed the instance", rd, yd, assg_to_double(u), st);
        }
    }
    o->status = st;
    o->u = assg_to_double(u);
    o->sat_dir = sd;
    o->sat = sat;
    o->adapted = adapted;
}
