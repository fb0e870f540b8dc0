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
    assg_adrc_t adrc;
    assg_smithpid_t smith;
    assg_pid_ff_t pidff;
    assg_ff_t assgff;
} inst, before;
static assg_real_t u_lo, u_hi, y_lo, y_hi, r_lo, r_hi; /* the loop's limits and the declared input ranges */
static assg_real_t kbound[3][2];                       /* the gains' bounds (ASPID, ASSG; FPID: [0, k0 + dk]) */
static assg_real_t comp;                               /* ASSG: |du| <= comp_limit */
/* ADRC: the reference's derivatives, formed here from the r sequence (differences over dt, clipped
 * to 1.25 times their bounds, so that some lie beyond them and must be refused) */
static double a_dt, a_rd_bound, a_rdd_bound, a_r_prev, a_rd_prev;
/* PID_FF, ASSG_FF: r' and r'' are the differences of the r the target steps with, (r(k) - r(k-1)) / dt
 * and the same of r' (0 at the first step): ramps give derivatives inside the bounds, steps and jumps
 * beyond them, which the step must refuse like any other input */
static assg_real_t d_max[2];                           /* rd_max, rdd_max as the build has them */
static double r_prev, rd_prev, inv_dt;
static unsigned n_stepped;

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

static assg_pid_cfg_t pid_cfg(const fz_cfg_t *c)
{
    assg_pid_cfg_t p;
    memset(&p, 0, sizeof p);
    p.loop = loop_cfg(c);
    p.kp = rv(c->kp);
    p.ki = rv(c->ki);
    p.kd = rv(c->kd);
    p.i_min = rv(c->i_min);
    p.i_max = rv(c->i_max);
    return p;
}

static assg_ctrl_cfg_t assg_cfg(const fz_cfg_t *c)
{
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
    return a;
}

static assg_feedforward_cfg_t ff_cfg(const fz_cfg_t *c)
{
    assg_feedforward_cfg_t f;
    memset(&f, 0, sizeof f);
    f.k_v = rv(c->k_v);
    f.k_a = rv(c->k_a);
    f.rd_max = rv(c->rd_max);
    f.rdd_max = rv(c->rdd_max);
    d_max[0] = f.rd_max;
    d_max[1] = f.rdd_max;
    return f;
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
    r_prev = rd_prev = 0.0;
    n_stepped = 0u;
    inv_dt = 1e6 / (double)((c->dt_us > 0u) ? c->dt_us : 1u);
    switch (ctl) {
    case FZ_PID: {
        const assg_pid_cfg_t p = pid_cfg(c);
        set_ranges(&p.loop);
        st = assg_pid_init(&inst.pid, &p);
        break;
    }
    case FZ_PID_FF: {
        assg_pid_ff_cfg_t p;
        p.pid = pid_cfg(c);
        p.ff = ff_cfg(c);
        set_ranges(&p.pid.loop);
        st = assg_pid_ff_init(&inst.pidff, &p);
        break;
    }
    case FZ_ASSG_FF: {
        assg_ff_cfg_t a;
        a.assg = assg_cfg(c);
        a.ff = ff_cfg(c);
        set_ranges(&a.assg.aspid.smc.loop);
        st = assg_ff_init(&inst.assgff, &a);
        break;
    }
    case FZ_FPID: {
        assg_fpid_cfg_t f;
        memset(&f, 0, sizeof f);
        f.pid = pid_cfg(c);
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
        const assg_ctrl_cfg_t a = assg_cfg(c);
        set_ranges(&a.aspid.smc.loop);
        st = assg_ctrl_init(&inst.assg, &a);
        break;
    }
    case FZ_ADRC: {
        assg_adrc_cfg_t a;
        memset(&a, 0, sizeof a);
        a.loop = loop_cfg(c);
        a.omega_o = rv(c->omega_o);
        a.omega_c = rv(c->omega_c);
        a.b0 = rv(c->b0);
        a.rd_max = rv(c->rd_max);
        a.rdd_max = rv(c->rdd_max);
        set_ranges(&a.loop);
        a_dt = (double)c->dt_us * 1e-6;
        a_rd_bound = assg_to_double(a.rd_max);
        a_rdd_bound = assg_to_double(a.rdd_max);
        a_r_prev = 0.0;
        a_rd_prev = 0.0;
        st = assg_adrc_init(&inst.adrc, &a);
        break;
    }
    case FZ_SMITHPID: {
        assg_smithpid_cfg_t p;
        memset(&p, 0, sizeof p);
        p.pid = pid_cfg(c);
        p.kv = rv(c->kv);
        p.tau_m = rv(c->tau_m);
        p.t_f = rv(c->t_f);
        p.delay = c->delay;
        set_ranges(&p.pid.loop);
        st = assg_smithpid_init(&inst.smith, &p);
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

static double clip(double x, double b)
{
    return (x > b) ? b : ((x < -b) ? -b : x);
}

/* the forecast and the compensation of an ASSG step inside their bounds */
static void check_sgp(const assg_sgp_info_t *si, double r, double y, int st)
{
    if (st == ASSG_OK) {
        if (!assg_is_finite(si->y_hat) || si->y_hat < r_lo || si->y_hat > r_hi) {
            fail("the forecast left the extended range", r, y, assg_to_double(si->y_hat), st);
        }
        if (!(si->du >= -comp && si->du <= comp)) {
            fail("the compensation left +-comp_limit", r, y, assg_to_double(si->du), st);
        }
    }
}

/* the feedforward term within its bound k_v rd_max + k_a rdd_max <= ASSG_FF_U_MAX */
static void check_ff(assg_real_t u_ff, double r, double y, int st)
{
    if (st == ASSG_OK && !(assg_to_double(u_ff) >= -ASSG_FF_U_MAX && assg_to_double(u_ff) <= ASSG_FF_U_MAX)) {
        fail("the feedforward left +-ASSG_FF_U_MAX", r, y, assg_to_double(u_ff), st);
    }
}

void fz_step(double rd, double yd, fz_out_t *o)
{
    const assg_real_t r = rv(rd), y = rv(yd);
    /* ADRC's reference derivatives (see fz_init) */
    const double drd = clip((rd - a_r_prev) / a_dt, 1.25 * a_rd_bound), ddrd = clip((drd - a_rd_prev) / a_dt, 1.25 * a_rdd_bound);
    const assg_real_t dr = rv(drd), ddr = rv(ddrd);
    const int d_in = (kind != FZ_ADRC) || (assg_to_double(dr) >= -a_rd_bound && assg_to_double(dr) <= a_rd_bound &&
                                           assg_to_double(ddr) >= -a_rdd_bound && assg_to_double(ddr) <= a_rdd_bound);
    /* the feedforward targets' r' and r'' (see d_max) */
    const double d1 = (n_stepped > 0u) ? (rd - r_prev) * inv_dt : 0.0;
    const double d2 = (n_stepped > 1u) ? (d1 - rd_prev) * inv_dt : 0.0;
    const assg_real_t r1 = rv(d1), r2 = rv(d2);
    const int ff = (kind == FZ_PID_FF || kind == FZ_ASSG_FF);
    const int in_range = (y >= y_lo && y <= y_hi && r >= r_lo && r <= r_hi &&
                          d_in && (!ff || (r1 >= -d_max[0] && r1 <= d_max[0] && r2 >= -d_max[1] && r2 <= d_max[1]))) ? 1 : 0;
    assg_real_t u = ASSG_R(12345.0);
    assg_ctrl_info_t ci;
    assg_fpid_info_t fi;
    assg_pid_ff_info_t pfi;
    assg_ff_info_t afi;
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
        check_sgp(&ci.sgp, rd, yd, st);
        adapted = (st == ASSG_OK) ? ci.aspid.adapted : 0;
        sd = dir(inst.assg.aspid.smc.loop.sat_dir);
        (void)assg_ctrl_saturations(&inst.assg, &sat);
        break;
    case FZ_ADRC:
        st = assg_adrc_step(&inst.adrc, r, dr, ddr, y, &u, NULL);
        a_r_prev = rd;
        a_rd_prev = drd;
        sd = dir(inst.adrc.loop.sat_dir);
        sat = inst.adrc.loop.sat;
        break;
    case FZ_SMITHPID:
        st = assg_smithpid_step(&inst.smith, r, y, &u, NULL);
        sd = dir(inst.smith.pid.loop.sat_dir);
        sat = inst.smith.pid.loop.sat;
        break;
    case FZ_PID_FF:
        st = assg_pid_ff_step(&inst.pidff, r, r1, r2, y, &u, &pfi);
        check_ff(pfi.u_ff, rd, yd, st);
        sd = dir(inst.pidff.pid.loop.sat_dir);
        sat = inst.pidff.pid.loop.sat;
        break;
    case FZ_ASSG_FF:
        st = assg_ff_step(&inst.assgff, r, r1, r2, y, &u, &afi);
        check_aspid(&inst.assgff.assg.aspid, rd, yd, assg_to_double(u));
        check_sgp(&afi.assg.sgp, rd, yd, st);
        check_ff(afi.u_ff, rd, yd, st);
        sd = dir(inst.assgff.assg.aspid.smc.loop.sat_dir);
        (void)assg_ff_saturations(&inst.assgff, &sat);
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
    rd_prev = d1;
    r_prev = rd;
    n_stepped++;
    o->status = st;
    o->u = assg_to_double(u);
    o->sat_dir = sd;
    o->sat = sat;
    o->adapted = adapted;
}
