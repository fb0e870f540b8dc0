/*
 * eha_openloop: run the EHA plant open loop from a motor-speed profile and
 * print CSV to stdout (used by tests/python/test_plant_crosscheck.py).
 *
 *   eha_openloop [--params FILE] [--set SECTION.KEY=VALUE]... [--dt S]
 *                [--y0 M | --state Y,V,PH,PR,OMEGA | --equilibrium-load N]
 *                (--profile FILE | --const T_END OMEGA) [--load N] [--t-end S]
 *                [--every N] [--bench REPEAT]
 *
 * Profile file: one row per line, "t_s omega_cmd_rad_s [f_load_n [f_dist_n]]",
 * '#' starts a comment.  Rows are sorted by time; the command of control step
 * k (interval [k dt, (k+1) dt)) is the last row with t_s <= k dt, held for the
 * whole step (zero-order hold).  The run ends at the last row's time unless
 * --t-end is given.  Pressures in --state are absolute Pa.
 *
 * --bench REPEAT runs the whole profile REPEAT times without output and prints
 * the CPU time and the real-time factor to stderr.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sim/eha_params_ini.h"
#include "sim/eha_plant.h"

typedef struct {
    double t, w, f, d;
} row_t;

typedef struct {
    row_t *rows;
    size_t n, cap;
} profile_t;

static void usage(void)
{
    fprintf(stderr,
            "usage: eha_openloop [--params FILE] [--set SECTION.KEY=VALUE]... [--dt S]\n"
            "                    [--y0 M | --state Y,V,PH,PR,OMEGA | --equilibrium-load N]\n"
            "                    (--profile FILE | --const T_END OMEGA) [--load N] [--t-end S]\n"
            "                    [--every N] [--bench REPEAT]\n");
}

static int parse_double(const char *s, double *out)
{
    char *end = NULL;
    if (s == NULL) {
        return 0;
    }
    errno = 0;
    *out = strtod(s, &end);
    return end != s && *end == '\0' && errno == 0;
}

static int push_row(profile_t *pr, row_t r)
{
    if (pr->n == pr->cap) {
        size_t cap = pr->cap ? 2 * pr->cap : 256;
        row_t *nr = (row_t *)realloc(pr->rows, cap * sizeof(row_t));
        if (nr == NULL) {
            return -1;
        }
        pr->rows = nr;
        pr->cap = cap;
    }
    pr->rows[pr->n++] = r;
    return 0;
}

static int load_profile(const char *path, profile_t *pr)
{
    char line[512];
    int lineno = 0;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(stderr, "%s: cannot open: %s\n", path, strerror(errno));
        return -1;
    }
    while (fgets(line, sizeof(line), f) != NULL) {
        char *hash = strchr(line, '#');
        char *c = line;
        double v[4] = { 0.0, 0.0, 0.0, 0.0 };
        int nv = 0;
        row_t r;
        ++lineno;
        if (hash != NULL) {
            *hash = '\0';
        }
        for (;;) {
            char *end = NULL;
            while (*c == ' ' || *c == '\t' || *c == ',' || *c == '\r' || *c == '\n') {
                ++c;
            }
            if (*c == '\0') {
                break;
            }
            if (nv == 4) {
                nv = -1;
                break;
            }
            v[nv] = strtod(c, &end);
            if (end == c || (*end != '\0' && *end != ' ' && *end != '\t' && *end != ',' &&
                             *end != '\r' && *end != '\n')) {
                nv = -1;
                break;
            }
            ++nv;
            c = end;
        }
        if (nv < 0) {
            fprintf(stderr, "%s:%d: expected 't omega [f_load [f_dist]]'\n", path, lineno);
            fclose(f);
            return -1;
        }
        if (nv == 0) {
            continue;
        }
        if (nv < 2 || (pr->n > 0 && v[0] < pr->rows[pr->n - 1].t)) {
            fprintf(stderr, "%s:%d: need at least t and omega, times ascending\n", path, lineno);
            fclose(f);
            return -1;
        }
        r.t = v[0];
        r.w = v[1];
        r.f = v[2];
        r.d = v[3];
        if (push_row(pr, r) != 0) {
            fclose(f);
            return -1;
        }
    }
    fclose(f);
    if (pr->n == 0) {
        fprintf(stderr, "%s: empty profile\n", path);
        return -1;
    }
    return 0;
}

static void print_header(void)
{
    printf("t_s,y_m,v_m_s,p_head_pa,p_rod_pa,omega_rad_s,omega_cmd_rad_s,f_load_n,f_dist_n,"
           "q_v1_m3_s,q_v2_m3_s,q_v3_m3_s,q_v4_m3_s,q_pump_m3_s,power_hyd_w,energy_hyd_j,"
           "vol_v1_m3,vol_v2_m3,vol_v3_m3,vol_v4_m3,vol_pump_m3,vol_cyl_leak_m3,"
           "vol_head_m3,vol_rod_m3,pocv_x_head,pocv_x_rod,endstop,flags\n");
}

static void print_row(const eha_state_t *s, double f, double d)
{
    printf("%.9f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
           "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
           "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%u\n",
           s->t_s, s->y_m, s->v_m_s, s->p_head_pa, s->p_rod_pa, s->omega_rad_s,
           s->omega_cmd_rad_s, f, d, s->q_valve_m3_s[0], s->q_valve_m3_s[1], s->q_valve_m3_s[2],
           s->q_valve_m3_s[3], s->q_pump_m3_s, s->power_hyd_w, s->acc.energy_hyd_j,
           s->acc.vol_valve_m3[0], s->acc.vol_valve_m3[1], s->acc.vol_valve_m3[2],
           s->acc.vol_valve_m3[3], s->acc.vol_pump_m3, s->acc.vol_cyl_leak_m3, s->vol_head_m3,
           s->vol_rod_m3, s->pocv_opening[0], s->pocv_opening[1], s->endstop, s->flags);
}

/* what the command line asks for */
typedef struct {
    double dt, y0, t_end, eq_load, const_load;
    double st[5];
    int have_state, have_eq, have_const, every, repeat;
    const char *profile;
} opts_t;

/* the options that take one number (a NULL for any other) */
static double *double_opt(opts_t *o, const char *a)
{
    if (strcmp(a, "--dt") == 0) return &o->dt;
    if (strcmp(a, "--y0") == 0) return &o->y0;
    if (strcmp(a, "--t-end") == 0) return &o->t_end;
    if (strcmp(a, "--load") == 0) return &o->const_load;
    if (strcmp(a, "--equilibrium-load") == 0) return &o->eq_load;
    return NULL;
}

/* a whole decimal integer of int range */
static int parse_int(const char *s, int *out)
{
    char *end = NULL;
    long v;
    if (s == NULL) {
        return 0;
    }
    errno = 0;
    v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno != 0 || v < -2147483647L || v > 2147483647L) {
        return 0;
    }
    *out = (int)v;
    return 1;
}

/* --state Y,V,PH,PR,OMEGA */
static int parse_state(const char *s, double st[5])
{
    int j;
    for (j = 0; j < 5; ++j) {
        char *end = NULL;
        errno = 0;
        st[j] = strtod(s, &end);
        if (end == s || errno != 0 || *end != (j < 4 ? ',' : '\0')) {
            return 0;
        }
        s = end + 1;
    }
    return 1;
}

/* --set SECTION.KEY=VALUE */
static int set_param(eha_params_t *p, const char *nx)
{
    char buf[256], err[512], *dot, *eq;
    size_t len = strlen(nx);
    if (len >= sizeof(buf)) {
        fprintf(stderr, "--set: too long\n");
        return 2;
    }
    memcpy(buf, nx, len + 1u);
    dot = strchr(buf, '.');
    eq = strchr(buf, '=');
    if (dot == NULL || eq == NULL || eq < dot) {
        fprintf(stderr, "--set: expected SECTION.KEY=VALUE, got '%s'\n", nx);
        return 2;
    }
    *dot = '\0';
    *eq = '\0';
    if (eha_params_set(p, buf, dot + 1, eq + 1, err, sizeof(err)) != EHA_OK) {
        fprintf(stderr, "--set: %s\n", err);
        return 2;
    }
    return 0;
}

/* --const T_END OMEGA: two rows of the profile */
static int const_profile(const char *t_end, const char *omega, profile_t *pr)
{
    double te, w;
    row_t r;
    if (!parse_double(t_end, &te) || !parse_double(omega, &w)) {
        usage();
        return 2;
    }
    r.t = 0.0;
    r.w = w;
    r.f = 0.0;
    r.d = 0.0;
    if (push_row(pr, r) != 0) {
        return 2;
    }
    r.t = te;
    if (push_row(pr, r) != 0) {
        return 2;
    }
    return 0;
}

/* the command line into o, p and pr: 0, or the exit status */
static int parse_args(int argc, char **argv, opts_t *o, eha_params_t *p, profile_t *pr)
{
    char err[512];
    int i;
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *nx = (i + 1 < argc) ? argv[i + 1] : NULL;
        double *num = double_opt(o, a);
        int rc = 0;
        if (num != NULL && parse_double(nx, num)) {
            o->have_eq |= (num == &o->eq_load);
            ++i;
        } else if (strcmp(a, "--params") == 0 && nx) {
            if (eha_params_load_ini(nx, p, err, sizeof(err)) != EHA_OK) {
                fprintf(stderr, "%s\n", err);
                return 2;
            }
            ++i;
        } else if (strcmp(a, "--set") == 0 && nx) {
            rc = set_param(p, nx);
            ++i;
        } else if (strcmp(a, "--state") == 0 && nx) {
            double st[5];
            if (!parse_state(nx, st)) {
                fprintf(stderr, "--state: expected Y,V,PH,PR,OMEGA\n");
                return 2;
            }
            memcpy(o->st, st, sizeof st);
            o->have_state = 1;
            ++i;
        } else if (strcmp(a, "--profile") == 0 && nx) {
            o->profile = nx;
            ++i;
        } else if (strcmp(a, "--const") == 0 && i + 2 < argc) {
            rc = const_profile(argv[i + 1], argv[i + 2], pr);
            o->have_const = 1;
            i += 2;
        } else if ((strcmp(a, "--every") == 0 && parse_int(nx, &o->every)) ||
                   (strcmp(a, "--bench") == 0 && parse_int(nx, &o->repeat))) {
            ++i;
        } else {
            usage();
            return 2;
        }
        if (rc != 0) {
            return rc;
        }
    }
    return 0;
}

/* the plant at its initial state: the position, then --equilibrium-load, then --state */
static int init_plant(eha_plant_t *plant, const eha_params_t *p, const opts_t *o)
{
    int rc = eha_plant_init(plant, p, (o->y0 < 0.0) ? 0.0 : (o->y0 > p->stroke_m ? p->stroke_m : o->y0));
    if (rc != EHA_OK) {
        char m[256];
        (void)eha_params_check_msg(p, m, sizeof(m));
        fprintf(stderr, "eha_plant_init: %s (%s)\n", eha_status_str(rc), m);
        return 1;
    }
    if (o->have_eq) {
        double ph, prr;
        rc = eha_plant_equilibrium(p, o->eq_load, &ph, &prr);
        if (rc == EHA_OK) {
            rc = eha_plant_set_state(plant, o->y0, 0.0, ph, prr, 0.0);
        }
        if (rc != EHA_OK) {
            fprintf(stderr, "equilibrium: %s\n", eha_status_str(rc));
            return 1;
        }
    }
    if (o->have_state) {
        rc = eha_plant_set_state(plant, o->st[0], o->st[1], o->st[2], o->st[3], o->st[4]);
        if (rc != EHA_OK) {
            fprintf(stderr, "--state: %s\n", eha_status_str(rc));
            return 1;
        }
    }
    return 0;
}

/* nsteps control steps along the profile (zero-order hold), a row every o->every steps */
static int run_steps(eha_plant_t *plant, const profile_t *pr, const opts_t *o, long nsteps)
{
    size_t r = 0;
    long k;
    for (k = 0; k < nsteps; ++k) {
        const double tk = (double)k * o->dt;
        int rc;
        while (r + 1 < pr->n && pr->rows[r + 1].t <= tk + 1e-9 * o->dt) {
            ++r;
        }
        rc = eha_plant_step(plant, pr->rows[r].w, pr->rows[r].f, pr->rows[r].d, o->dt);
        if (rc != EHA_OK) {
            fprintf(stderr, "step %ld: %s\n", k, eha_status_str(rc));
            return 1;
        }
        if (o->repeat == 0 && ((k + 1) % o->every == 0 || k + 1 == nsteps)) {
            print_row(eha_plant_state(plant), pr->rows[r].f, pr->rows[r].d);
        }
    }
    return 0;
}

/* the runs: once with the CSV, or o->repeat times for --bench */
static int run(const eha_params_t *p, const profile_t *pr, const opts_t *o, double t_end)
{
    eha_plant_t plant;
    const long nsteps = (long)(t_end / o->dt + 0.5);
    int rep, status = 0;
    for (rep = 0; rep < (o->repeat > 0 ? o->repeat : 1); ++rep) {
        clock_t c0;
        if (init_plant(&plant, p, o) != 0) {
            return 1;
        }
        if (o->repeat == 0) {
            print_header();
            print_row(eha_plant_state(&plant), pr->rows[0].f, pr->rows[0].d);
        }
        c0 = clock();
        status = run_steps(&plant, pr, o, nsteps);
        if (o->repeat > 0 && rep + 1 == o->repeat) {
            const double cpu = (double)(clock() - c0) / (double)CLOCKS_PER_SEC;
            const eha_state_t *s = eha_plant_state(&plant);
            fprintf(stderr,
                    "bench: %.3f s simulated in %.3f ms CPU (last of %d runs): %.0fx real time; "
                    "%lu sub-steps, %lu redos, %.1f ns per sub-step\n",
                    t_end, 1e3 * cpu, o->repeat, cpu > 0.0 ? t_end / cpu : 0.0,
                    (unsigned long)s->substeps, (unsigned long)s->redos,
                    s->substeps ? 1e9 * cpu / (double)s->substeps : 0.0);
        }
        if (status != 0) {
            break;
        }
    }
    return status;
}

static int openloop(int argc, char **argv, profile_t *pr)
{
    eha_params_t p;
    opts_t o = { 1e-3, 0.25, -1.0, 0.0, 0.0, { 0.0, 0.0, 0.0, 0.0, 0.0 }, 0, 0, 0, 1, 0, NULL };
    int rc;

    (void)eha_params_default(&p);
    rc = parse_args(argc, argv, &o, &p, pr);
    if (rc != 0) {
        return rc;
    }
    if ((o.profile == NULL) == (o.have_const == 0) || o.every < 1 || !(o.dt > 0.0)) {
        usage();
        return 2;
    }
    if (o.profile != NULL && load_profile(o.profile, pr) != 0) {
        return 2;
    }
    if (o.have_const) {
        pr->rows[0].f = o.const_load;
        pr->rows[1].f = o.const_load;
    }
    if (o.t_end < 0.0) {
        o.t_end = pr->rows[pr->n - 1].t;
    }
    return run(&p, pr, &o, o.t_end);
}

int main(int argc, char **argv)
{
    profile_t pr = { NULL, 0, 0 };
    const int status = openloop(argc, argv, &pr);
    free(pr.rows);
    return status;
}
