/*
 * assg_trace: run assg_ctrl_step on a stream of (reference, measurement)
 * samples and print every internal value the public API exposes, one CSV
 * row per step.  Open loop on the measurement: the command is printed, not
 * fed back, so a reference model fed the same stream sees the same inputs.
 *
 *   assg_trace --params FILE [--period-us N] [--set section.key=value ...] < IN > OUT
 *
 * IN: one sample per line, "r y" in the SIL's units (mm), blank lines and
 *     lines starting with '#' ignored.  A line that does not parse is an
 *     error naming its line number (exit 2).
 * OUT: first a line "#cfg {...}" with the configuration as the library holds
 *      it (after the conversion into this build's number formats, printed
 *      exactly as doubles), then a CSV header and one row per sample.
 *      Library values are converted to double exactly (fixed build: raw /
 *      2^16 or raw / 2^27), printed with 17 significant digits.
 *
 * The parameters come from the SIL's own loader (host_sim/sil/ctl_params.c),
 * so the file format and its checks are those of assg_sil.  Built once per
 * number build by mk/model.mk: assg_trace (float) and assg_trace-fixed.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "assg/assg.h"
#include "ctl_params.h"

static double real_d(assg_real_t x)
{
    return assg_to_double(x);
}

static double coef_d(assg_coef_t x)
{
    return assg_c_to_double(x);
}

/* A sample into this build's format: round to nearest; a value the format cannot hold is refused. */
static int to_real(double x, assg_real_t *out)
{
    assg_sat_t sat = 0;
    *out = assg_from_double(x, &sat);
    return (sat == 0u) ? 0 : -1;
}

static void print_cfg(const assg_ctrl_cfg_t *c)
{
    const assg_aspid_cfg_t *a = &c->aspid;
    const assg_smcpid_cfg_t *m = &a->smc;
    const assg_sgp_cfg_t *g = &c->sgp;
    printf("#cfg {\"build\": \"%s\", \"dt_us\": %lu, \"u_min\": %.17g, \"u_max\": %.17g, \"y_min\": %.17g, "
           "\"y_max\": %.17g, \"d_tau\": %.17g, \"d_ref_weight\": %.17g, ",
           ASSG_FIXED ? "fixed" : "float", (unsigned long)m->loop.dt_us, real_d(m->loop.u_min),
           real_d(m->loop.u_max), real_d(m->loop.y_min), real_d(m->loop.y_max), real_d(m->loop.d_tau),
           real_d(m->loop.d_ref_weight));
    printf("\"kp\": %.17g, \"ki\": %.17g, \"kd\": %.17g, \"c1\": %.17g, \"c0\": %.17g, \"k_max\": %.17g, "
           "\"beta\": %.17g, \"integ_limit\": %.17g, ",
           real_d(m->kp), real_d(m->ki), real_d(m->kd), real_d(m->c1), real_d(m->c0), real_d(m->k_max),
           real_d(m->beta), real_d(m->integ_limit));
    printf("\"eta_p\": %.17g, \"eta_i\": %.17g, \"eta_d\": %.17g, \"kp_min\": %.17g, \"kp_max\": %.17g, "
           "\"ki_min\": %.17g, \"ki_max\": %.17g, \"kd_min\": %.17g, \"kd_max\": %.17g, \"s_dead\": %.17g, "
           "\"leak\": %.17g, ",
           coef_d(a->eta_p), coef_d(a->eta_i), coef_d(a->eta_d), real_d(a->kp_min), real_d(a->kp_max),
           real_d(a->ki_min), real_d(a->ki_max), real_d(a->kd_min), real_d(a->kd_max), real_d(a->s_dead),
           coef_d(a->leak));
    printf("\"gm1_n\": %u, \"gm1_level\": %.17g, \"gm2_n\": %u, \"gm2_level\": %.17g, \"delta_min\": %.17g, "
           "\"delta_max\": %.17g, \"delta_init\": %.17g, \"gamma_c\": [%.17g, %.17g, %.17g, %.17g], ",
           (unsigned)g->gm1.n, real_d(g->gm1.level), (unsigned)g->gm2.n, real_d(g->gm2.level),
           real_d(g->delta_min), real_d(g->delta_max), real_d(g->delta_init), real_d(g->gamma_c[0]),
           real_d(g->gamma_c[1]), real_d(g->gamma_c[2]), real_d(g->gamma_c[3]));
    printf("\"e_scale\": %.17g, \"de_scale\": %.17g, \"r_scale\": %.17g, \"dr_scale\": %.17g, \"de_tau\": %.17g, "
           "\"k_sg\": %.17g, \"comp_limit\": %.17g, \"preview\": %.17g, \"pred_weight\": %.17g, \"ramp\": %u}\n",
           real_d(g->e_scale), real_d(g->de_scale), real_d(g->r_scale), real_d(g->dr_scale), real_d(g->de_tau),
           real_d(g->k_sg), real_d(g->comp_limit), real_d(g->preview), real_d(g->pred_weight), (unsigned)ASSG_SGP_RAMP);
}

static const char header[] =
    "k,status,r,y,u,e,de,ie,s,u_pid,u_sw,u_add,u_raw,kp,ki,kd,kp_next,ki_next,kd_next,adapted,sat_dir,"
    "delta,delta_as,gamma,y_hat,r_hat,resid,resid_hat,du,gm1_status,gm2_status";

static void print_row(unsigned long k, int st, double r, double y, assg_real_t u, const assg_ctrl_info_t *i)
{
    const assg_smcpid_info_t *m = &i->aspid.smc;
    const assg_sgp_info_t *g = &i->sgp;
    printf("%lu,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,", k, st, r, y, real_d(u),
           real_d(m->e), real_d(m->de), real_d(m->ie), real_d(m->s), real_d(m->u_pid), real_d(m->u_sw),
           real_d(m->u_add), real_d(m->u_raw));
    printf("%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%u,%d,", real_d(m->kp), real_d(m->ki), real_d(m->kd),
           real_d(i->aspid.kp_next), real_d(i->aspid.ki_next), real_d(i->aspid.kd_next), (unsigned)i->aspid.adapted,
           (int)m->sat_dir);
    printf("%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%d\n", real_d(g->delta), real_d(g->delta_as),
           real_d(g->gamma), real_d(g->y_hat), real_d(g->r_hat), real_d(g->resid), real_d(g->resid_hat),
           real_d(g->du), (int)g->gm1_status, (int)g->gm2_status);
}

/* "r y": two numbers and nothing else but blanks (strtod reports where it stopped) */
static int parse_pair(const char *line, double *r, double *y)
{
    char *end;
    *r = strtod(line, &end);
    if (end == line) {
        return -1;
    }
    line = end;
    *y = strtod(line, &end);
    if (end == line) {
        return -1;
    }
    return (strspn(end, " \t\r\n") == strlen(end)) ? 0 : -1;
}

static int usage(void)
{
    fprintf(stderr, "usage: assg_trace --params FILE [--period-us N] [--set section.key=value ...] < IN > OUT\n");
    return 2;
}

int main(int argc, char **argv)
{
    sil_ctl_params_t p;
    assg_ctrl_cfg_t cfg;
    assg_ctrl_t ctl;
    char err[512];
    char line[256];
    const char *params = NULL;
    unsigned long period_us = 1000u, lineno = 0u, k = 0u;
    int i, st;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--params") == 0 && i + 1 < argc) {
            params = argv[++i];
        } else if (strcmp(argv[i], "--period-us") == 0 && i + 1 < argc) {
            char *end = NULL;
            period_us = strtoul(argv[++i], &end, 10);
            if (end == NULL || *end != '\0' || period_us == 0u || period_us > 10000000u) {
                fprintf(stderr, "assg_trace: bad --period-us '%s'\n", argv[i]);
                return 2;
            }
        } else if (strcmp(argv[i], "--set") == 0 && i + 1 < argc) {
            i++; /* applied after the file is loaded, below */
        } else {
            return usage();
        }
    }
    if (params == NULL) {
        return usage();
    }
    if (sil_ctl_params_load(params, SIL_CTL_ASSG, &p, err, sizeof err) != 0) {
        fprintf(stderr, "assg_trace: %s\n", err);
        return 2;
    }
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--set") == 0 && i + 1 < argc) {
            if (sil_ctl_params_set(&p, argv[i + 1], err, sizeof err) != 0) {
                fprintf(stderr, "assg_trace: %s\n", err);
                return 2;
            }
            i++;
        } else if ((strcmp(argv[i], "--params") == 0 || strcmp(argv[i], "--period-us") == 0) && i + 1 < argc) {
            i++;
        }
    }
    if (sil_ctl_params_to_assg(&p, (uint32_t)period_us, &cfg, err, sizeof err) != 0) {
        fprintf(stderr, "assg_trace: %s: %s\n", params, err);
        return 2;
    }
    st = assg_ctrl_init(&ctl, &cfg);
    if (st != ASSG_OK) {
        fprintf(stderr, "assg_trace: assg_ctrl_init: status %d\n", st);
        return 2;
    }
    print_cfg(&cfg);
    printf("%s\n", header);
    while (fgets(line, (int)sizeof line, stdin) != NULL) {
        double r, y;
        assg_real_t rr, yy, u = 0;
        assg_ctrl_info_t info;
        lineno++;
        if (line[0] == '#' || strspn(line, " \t\r\n") == strlen(line)) {
            continue;
        }
        if (parse_pair(line, &r, &y) != 0 || to_real(r, &rr) != 0 || to_real(y, &yy) != 0) {
            fprintf(stderr, "assg_trace: stdin:%lu: expected two numbers \"r y\" in range, got: %s", lineno, line);
            return 2;
        }
        memset(&info, 0, sizeof info);
        st = assg_ctrl_step(&ctl, rr, yy, &u, &info);
        print_row(k, st, real_d(rr), real_d(yy), u, &info);
        k++;
    }
    {
        assg_sat_t sat = 0;
        (void)assg_ctrl_saturations(&ctl, &sat);
        printf("#end steps=%lu saturations=%lu\n", k, (unsigned long)sat);
    }
    return 0;
}
