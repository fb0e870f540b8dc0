/*
 * The runner's replay mode (sil_replay.h): the plant driven by a logged motor speed command.
 */
#include "sil_replay.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/eha_params_ini.h"
#include "sim/eha_plant.h"
#include "sim/ini_lines.h"

#define RP_LINE_MAX 8192 /* characters of one CSV or stdin line */
#define RP_MAX_SETS 64   /* --set options */

typedef enum { OUT_POS = 0, OUT_VEL, OUT_PH, OUT_PR, OUT_OMEGA, OUT_COUNT } rp_out_t;
static const char *const out_names[OUT_COUNT] = { "pos_m", "vel_m_s", "p_h_bar", "p_r_bar", "omega_rpm" };

/* the log: its rows and the initial position */
typedef struct {
    double t_s[SIL_REPLAY_MAX_ROWS];
    double u_rpm[SIL_REPLAY_MAX_ROWS];
    double load_n[SIL_REPLAY_MAX_ROWS];
    long n;
    double y0_m;
    int has_y0;
} rp_log_t;

typedef struct {
    const char *log_path, *plant_path, *out_path;
    const char *sets[RP_MAX_SETS];
    int n_sets, batch;
    double y0_m;
    int has_y0;
    int outs[OUT_COUNT]; /* the output columns in order */
    int n_outs;
} rp_args_t;

int sil_replay_wanted(int argc, char *const *argv)
{
    int i;
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--replay") == 0) {
            return 1;
        }
    }
    return 0;
}

static void usage(const char *argv0)
{
    fprintf(stderr,
            "usage: %s --replay LOG.csv [--plant FILE] [--set plant.section.key=value ...] [--y0 M]\n"
            "          [--outputs COLS] [--out FILE] [--batch]\n"
            "  --replay   CSV with t_s and u_rpm columns (load_n, pos_m read when present)\n"
            "  --plant    plant parameter file (default params/eha_default.ini)\n"
            "  --set      override one plant parameter (repeatable)\n"
            "  --y0       initial position [m] (default: the first pos_m of the log)\n"
            "  --outputs  comma-separated, from pos_m,vel_m_s,p_h_bar,p_r_bar,omega_rpm (default all)\n"
            "  --out      write the CSV here (default stdout)\n"
            "  --batch    one parameter set per stdin line, one result block each\n",
            argv0);
}

/* --outputs LIST into a: 0, or -1 */
static int parse_outputs(const char *list, rp_args_t *a)
{
    const char *p = list;
    a->n_outs = 0;
    while (*p != '\0') {
        const char *end = strchr(p, ',');
        const size_t len = (end != NULL) ? (size_t)(end - p) : strlen(p);
        int k, found = -1;
        for (k = 0; k < OUT_COUNT; k++) {
            if (strlen(out_names[k]) == len && strncmp(out_names[k], p, len) == 0) {
                found = k;
            }
        }
        if (found < 0 || a->n_outs >= OUT_COUNT) {
            fprintf(stderr, "assg_sil: --outputs '%s': expected up to %d of pos_m, vel_m_s, p_h_bar, p_r_bar, "
                    "omega_rpm\n", list, OUT_COUNT);
            return -1;
        }
        a->outs[a->n_outs++] = found;
        p += len;
        if (*p == ',') {
            p++;
        }
    }
    if (a->n_outs == 0) {
        fprintf(stderr, "assg_sil: --outputs: empty list\n");
        return -1;
    }
    return 0;
}

/* the options into a: -1 to go on, or the exit status */
static int parse_args(int argc, char **argv, rp_args_t *a)
{
    int i, k;
    a->plant_path = "params/eha_default.ini";
    for (k = 0; k < OUT_COUNT; k++) {
        a->outs[k] = k;
    }
    a->n_outs = OUT_COUNT;
    for (i = 1; i < argc; i++) {
        const char *o = argv[i];
        const int has_val = (i + 1 < argc);
        if (strcmp(o, "--replay") == 0 && has_val) a->log_path = argv[++i];
        else if (strcmp(o, "--plant") == 0 && has_val) a->plant_path = argv[++i];
        else if (strcmp(o, "--out") == 0 && has_val) a->out_path = argv[++i];
        else if (strcmp(o, "--batch") == 0) a->batch = 1;
        else if (strcmp(o, "--set") == 0 && has_val) {
            if (a->n_sets >= RP_MAX_SETS) {
                fprintf(stderr, "assg_sil: at most %d --set options\n", RP_MAX_SETS);
                return 2;
            }
            a->sets[a->n_sets++] = argv[++i];
        } else if (strcmp(o, "--y0") == 0 && has_val) {
            const char *v = argv[++i];
            if (!eha_ini_number(v, &a->y0_m) || !isfinite(a->y0_m)) {
                fprintf(stderr, "assg_sil: --y0 '%s': expected a position in metres\n", v);
                return 2;
            }
            a->has_y0 = 1;
        } else if (strcmp(o, "--outputs") == 0 && has_val) {
            if (parse_outputs(argv[++i], a) != 0) {
                return 2;
            }
        } else if (strcmp(o, "-h") == 0 || strcmp(o, "--help") == 0) {
            usage(argv[0]);
            return 0;
        } else {
            fprintf(stderr, "assg_sil: --replay: unknown or incomplete option '%s'\n", o);
            usage(argv[0]);
            return 2;
        }
    }
    if (a->log_path == NULL) {
        usage(argv[0]);
        return 2;
    }
    if (a->batch && a->out_path != NULL) {
        fprintf(stderr, "assg_sil: --batch writes its blocks to stdout: no --out\n");
        return 2;
    }
    return -1;
}

/* one "plant.section.key=value" onto p: 0, or -1 with the message in err */
static int apply_set(eha_params_t *p, const char *opt, char *err, size_t errlen)
{
    char sec[64], key[128], msg[256];
    const char *dot1, *dot2, *eq;
    size_t ls, lk;
    if (strncmp(opt, "plant.", 6) != 0) {
        snprintf(err, errlen, "'%s': expected plant.section.key=value", opt);
        return -1;
    }
    dot1 = opt + 6;
    dot2 = strchr(dot1, '.');
    eq = strchr(dot1, '=');
    if (dot2 == NULL || eq == NULL || dot2 > eq) {
        snprintf(err, errlen, "'%s': expected plant.section.key=value", opt);
        return -1;
    }
    ls = (size_t)(dot2 - dot1);
    lk = (size_t)(eq - dot2 - 1);
    if (ls == 0u || lk == 0u || ls >= sizeof sec || lk >= sizeof key) {
        snprintf(err, errlen, "'%s': expected plant.section.key=value", opt);
        return -1;
    }
    memcpy(sec, dot1, ls);
    sec[ls] = '\0';
    memcpy(key, dot2 + 1, lk);
    key[lk] = '\0';
    if (eha_params_set(p, sec, key, eq + 1, msg, sizeof msg) != EHA_OK) {
        snprintf(err, errlen, "'%s': %s", opt, msg);
        return -1;
    }
    return 0;
}

/* the 0-based index of each wanted column in the header (-1: absent) */
static void header_columns(char *line, const char *const *names, int n, int *idx)
{
    int col = 0, k;
    char *p = line;
    for (k = 0; k < n; k++) {
        idx[k] = -1;
    }
    for (;;) {
        char *end = strchr(p, ',');
        size_t len;
        if (end != NULL) {
            *end = '\0';
        }
        len = strcspn(p, "\r\n");
        p[len] = '\0';
        while (*p == ' ') {
            p++;
        }
        for (k = 0; k < n; k++) {
            if (idx[k] < 0 && strcmp(p, names[k]) == 0) {
                idx[k] = col;
            }
        }
        if (end == NULL) {
            break;
        }
        p = end + 1;
        col++;
    }
}

/* field col of a CSV line as a finite decimal number: 0, or -1 */
static int csv_field(const char *line, int col, double *out)
{
    const char *p = line, *end;
    int c;
    for (c = 0; c < col; c++) {
        p = strchr(p, ',');
        if (p == NULL) {
            return -1;
        }
        p++;
    }
    while (*p == ' ') {
        p++;
    }
    end = eha_ini_scan_number(p, out);
    if (end == NULL || !isfinite(*out)) {
        return -1;
    }
    while (*end == ' ' || *end == '\r' || *end == '\n') {
        end++;
    }
    return (*end == ',' || *end == '\0') ? 0 : -1;
}

enum { COL_T = 0, COL_U, COL_LOAD, COL_POS, COL_COUNT };

/* the log file into lg: 0, or -1 with "file:line: why" on stderr */
static int read_log(const char *path, rp_log_t *lg)
{
    static const char *const names[COL_COUNT] = { "t_s", "u_rpm", "load_n", "pos_m" };
    char line[RP_LINE_MAX + 2];
    int idx[COL_COUNT];
    long lineno = 1;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(stderr, "assg_sil: %s: cannot open: %s\n", path, strerror(errno));
        return -1;
    }
    lg->n = 0;
    lg->has_y0 = 0;
    if (fgets(line, sizeof line, f) == NULL) {
        fprintf(stderr, "assg_sil: %s:1: empty file: expected a header with t_s and u_rpm\n", path);
        fclose(f);
        return -1;
    }
    header_columns(line, names, COL_COUNT, idx);
    if (idx[COL_T] < 0 || idx[COL_U] < 0) {
        fprintf(stderr, "assg_sil: %s:1: the header has no %s column (a replay needs t_s and u_rpm)\n", path,
                idx[COL_T] < 0 ? "t_s" : "u_rpm");
        fclose(f);
        return -1;
    }
    while (fgets(line, sizeof line, f) != NULL) {
        double v[COL_COUNT] = { 0.0, 0.0, 0.0, 0.0 };
        int k;
        lineno++;
        if (strchr(line, '\n') == NULL && !feof(f)) {
            fprintf(stderr, "assg_sil: %s:%ld: line longer than %d characters\n", path, lineno, RP_LINE_MAX);
            fclose(f);
            return -1;
        }
        if (line[strspn(line, " \r\n")] == '\0') {
            continue; /* a blank line (the end of the file) */
        }
        if (lg->n >= SIL_REPLAY_MAX_ROWS) {
            fprintf(stderr, "assg_sil: %s:%ld: more than %ld rows\n", path, lineno, SIL_REPLAY_MAX_ROWS);
            fclose(f);
            return -1;
        }
        for (k = 0; k < COL_COUNT; k++) {
            if (idx[k] >= 0 && (k != COL_POS || lg->n == 0) && csv_field(line, idx[k], &v[k]) != 0) {
                fprintf(stderr, "assg_sil: %s:%ld: column %s: not a finite decimal number\n", path, lineno, names[k]);
                fclose(f);
                return -1;
            }
        }
        if (lg->n > 0) {
            const double dt = v[COL_T] - lg->t_s[lg->n - 1];
            if (!(dt > 0.0) || dt > 1.0) {
                fprintf(stderr, "assg_sil: %s:%ld: t_s %.9g: the times must increase by more than 0 and at most 1 s "
                        "a row (the previous row has %.9g)\n", path, lineno, v[COL_T], lg->t_s[lg->n - 1]);
                fclose(f);
                return -1;
            }
        } else if (idx[COL_POS] >= 0) {
            lg->y0_m = v[COL_POS];
            lg->has_y0 = 1;
        }
        lg->t_s[lg->n] = v[COL_T];
        lg->u_rpm[lg->n] = v[COL_U];
        lg->load_n[lg->n] = v[COL_LOAD];
        lg->n++;
    }
    fclose(f);
    if (lg->n == 0) {
        fprintf(stderr, "assg_sil: %s: no rows after the header\n", path);
        return -1;
    }
    return 0;
}

/* the outputs of one row */
static void row_values(const eha_state_t *st, double *v)
{
    v[OUT_POS] = st->y_m;
    v[OUT_VEL] = st->v_m_s;
    v[OUT_PH] = st->p_head_pa / EHA_PA_PER_BAR;
    v[OUT_PR] = st->p_rod_pa / EHA_PA_PER_BAR;
    v[OUT_OMEGA] = st->omega_rad_s / EHA_RADS_PER_RPM;
}

/* one replay of the whole log on the plant p, each row to out (sep ',' with t_s first, or ' ' without):
 * 0, or -1 with the message in err */
static int replay(const rp_log_t *lg, const eha_params_t *p, double y0_m, const rp_args_t *a, FILE *out, char sep,
                  char *err, size_t errlen)
{
    eha_plant_t plant;
    long k;
    int st, i;
    if (!(y0_m >= 0.0 && y0_m <= p->stroke_m)) {
        snprintf(err, errlen, "the initial position %g m is outside the stroke [0, %g] m", y0_m, p->stroke_m);
        return -1;
    }
    st = eha_plant_init(&plant, p, y0_m);
    if (st == EHA_OK && lg->load_n[0] != 0.0) {
        double ph = 0.0, pr = 0.0;
        st = eha_plant_equilibrium(p, lg->load_n[0], &ph, &pr);
        if (st == EHA_OK) {
            st = eha_plant_set_state(&plant, y0_m, 0.0, ph, pr, 0.0);
        }
    }
    if (st != EHA_OK) {
        snprintf(err, errlen, "the plant refused its initial state: %s", eha_status_str(st));
        return -1;
    }
    for (k = 0; k < lg->n; k++) {
        double v[OUT_COUNT];
        row_values(eha_plant_state(&plant), v);
        if (sep == ',') {
            fprintf(out, "%.9g", lg->t_s[k]);
        }
        for (i = 0; i < a->n_outs; i++) {
            if (sep == ',' || i > 0) {
                fputc(sep, out);
            }
            fprintf(out, "%.9g", v[a->outs[i]]);
        }
        fputc('\n', out);
        if (k + 1 < lg->n) {
            st = eha_plant_step(&plant, lg->u_rpm[k] * EHA_RADS_PER_RPM, lg->load_n[k], 0.0,
                                lg->t_s[k + 1] - lg->t_s[k]);
            if (st != EHA_OK) {
                snprintf(err, errlen, "the plant step at t_s = %.9g failed: %s", lg->t_s[k], eha_status_str(st));
                return -1;
            }
        }
    }
    return 0;
}

/* the parameter sets of stdin, one block each: the exit status */
static int run_batch(const rp_log_t *lg, const eha_params_t *base, double y0_m, const rp_args_t *a)
{
    char line[RP_LINE_MAX + 2];
    static char block_err[512];
    while (fgets(line, sizeof line, stdin) != NULL) {
        eha_params_t p = *base;
        char *tok, *save = NULL;
        int bad = 0;
        if (strchr(line, '\n') == NULL && !feof(stdin)) {
            printf("error a parameter line longer than %d characters\n", RP_LINE_MAX);
            fflush(stdout);
            while (fgets(line, sizeof line, stdin) != NULL && strchr(line, '\n') == NULL) {
            }
            continue;
        }
        for (tok = strtok_r(line, " \t\r\n", &save); tok != NULL && !bad; tok = strtok_r(NULL, " \t\r\n", &save)) {
            bad = (apply_set(&p, tok, block_err, sizeof block_err) != 0);
        }
        if (!bad && eha_params_check_msg(&p, block_err, sizeof block_err) != EHA_OK) {
            bad = 1;
        }
        if (!bad) {
            /* the rows go out only once the replay succeeded: the block is either whole or one error line */
            FILE *tmp = tmpfile();
            if (tmp == NULL) {
                printf("error cannot open a temporary file: %s\n", strerror(errno));
                fflush(stdout);
                continue;
            }
            if (replay(lg, &p, y0_m, a, tmp, ' ', block_err, sizeof block_err) == 0) {
                static char buf[1 << 16];
                size_t got;
                printf("ok %ld\n", lg->n);
                rewind(tmp);
                while ((got = fread(buf, 1u, sizeof buf, tmp)) > 0u) {
                    (void)fwrite(buf, 1u, got, stdout);
                }
            } else {
                bad = 1;
            }
            fclose(tmp);
        }
        if (bad) {
            printf("error %s\n", block_err);
        }
        if (fflush(stdout) != 0) {
            return 1; /* the reader went away */
        }
    }
    return 0;
}

int sil_replay_main(int argc, char **argv)
{
    static rp_log_t lg; /* the log is large */
    static rp_args_t a;
    eha_params_t p;
    char err[512];
    double y0;
    int i, rc = parse_args(argc, argv, &a);
    if (rc >= 0) {
        return rc;
    }
    if (eha_params_load_ini(a.plant_path, &p, err, sizeof err) != EHA_OK) {
        fprintf(stderr, "assg_sil: %s\n", err);
        return 1;
    }
    for (i = 0; i < a.n_sets; i++) {
        if (apply_set(&p, a.sets[i], err, sizeof err) != 0) {
            fprintf(stderr, "assg_sil: --set %s\n", err);
            return 1;
        }
    }
    if (eha_params_check_msg(&p, err, sizeof err) != EHA_OK) {
        fprintf(stderr, "assg_sil: the plant of %s with the --set options: %s\n", a.plant_path, err);
        return 1;
    }
    if (read_log(a.log_path, &lg) != 0) {
        return 1;
    }
    if (!a.has_y0 && !lg.has_y0) {
        fprintf(stderr, "assg_sil: %s: no pos_m column for the initial position: give --y0\n", a.log_path);
        return 1;
    }
    y0 = a.has_y0 ? a.y0_m : lg.y0_m;
    if (a.batch) {
        return run_batch(&lg, &p, y0, &a);
    }
    {
        FILE *out = (a.out_path != NULL) ? fopen(a.out_path, "w") : stdout;
        int k;
        if (out == NULL) {
            fprintf(stderr, "assg_sil: cannot write %s: %s\n", a.out_path, strerror(errno));
            return 1;
        }
        fprintf(out, "t_s");
        for (k = 0; k < a.n_outs; k++) {
            fprintf(out, ",%s", out_names[a.outs[k]]);
        }
        fputc('\n', out);
        rc = replay(&lg, &p, y0, &a, out, ',', err, sizeof err);
        if (rc != 0) {
            fprintf(stderr, "assg_sil: %s: %s\n", a.log_path, err);
        }
        if (out == stdout) {
            k = (fflush(stdout) != 0);
        } else {
            k = (fclose(out) != 0);
        }
        if (k != 0) {
            fprintf(stderr, "assg_sil: error writing %s\n", a.out_path != NULL ? a.out_path : "stdout");
            return 1;
        }
        return rc != 0 ? 1 : 0;
    }
}
