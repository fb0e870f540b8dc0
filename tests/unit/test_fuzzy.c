/* Unit tests of the fuzzy inference engine (fuzzy.h) and the shipped rule
 * bases (fuzzy_rules.h).  Run in the float and in the fixed build.
 *
 * Expected values never come from the library's own tables: the paper's
 * Tables 1-2 (copied with their source in tests/reference/README.md) and the
 * fuzzy-PID tables are written again below as strings, and
 * an independent double-precision model (membership by division, a loop
 * over all rules, min-max, height defuzzification) gives the reference.
 *
 * Tolerances (|engine - reference|), with span = max c_j - min c_j and
 * LSB = 2^-16:
 *  - float build: TOL_FLOAT_REL * span (binary32 rounding of u = (x+1)(N-1)/2
 *    and of the sums), see tol_engine();
 *  - fixed build, reference at the engine's own Q16.16 inputs and centres:
 *    TOL_FIXED_LSB (the one rounded division), plus 4 * span LSB when N - 1
 *    is odd (membership rounded to Q16.16), see tol_engine();
 *  - at the MF peaks, which Q16.16 cannot represent when N - 1 does not
 *    divide 2^17: the input error of 1/2 LSB moves u by (N-1)/4 LSB, see
 *    peak_tol_fixed();
 *  - fixed vs float: both builds are compared with the same double model at
 *    the same nominal inputs and centres (tol_nominal(): the engine bound
 *    plus, in the fixed build, input and centre quantisation), so
 *    |fixed - float| <= tol_nominal(fixed) + tol_nominal(float). */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "assg/fuzzy.h"
#include "assg/fuzzy_rules.h"

#define TOL_FLOAT_REL 1e-6
#define TOL_FIXED_LSB 1.0
#define LSB           ASSG_REAL_LSB

/* ---- number-type helpers: the scalar layer's checked conversions -------- */
static assg_real_t from_d(double x)
{
    assg_sat_t sat = 0;
    return assg_from_double(x, &sat);
}

static double to_d(assg_real_t q)
{
    return assg_to_double(q);
}

/* ---- the tables again, as printed (rows = input 1, columns = input 2) --- */
static const char *const aps_names_in[7] = {"LN", "MN", "SN", "Z", "SP", "MP", "BP"};
static const char *const aps_names_out[5] = {"ES", "S", "M", "L", "EL"};
static const char *const aps_paper[7] = {
    /*        LN MN SN Z  SP MP LB */
    /* LN */ "EL EL L  M  ES ES ES",
    /* MN */ "EL L  M  S  ES ES ES",
    /* SN */ "EL L  M  S  S  S  M",
    /* Z  */ "EL L  M  M  L  L  EL",
    /* SP */ "M  S  S  S  L  EL EL",
    /* MP */ "ES ES S  S  L  EL EL",
    /* LP */ "ES ES ES S  EL EL EL",
};
static const char *const aef_names_in[3] = {"N", "Z", "P"};
static const char *const aef_names_out[4] = {"ES", "S", "M", "L"};
static const char *const aef_paper[3] = {
    /*       N  Z  P */
    /* N */ "ES S  ES",
    /* Z */ "M  L  M",
    /* P */ "ES S  ES",
};
static const char *const fpid_names[7] = {"NB", "NM", "NS", "ZO", "PS", "PM", "PB"};
static const char *const fpid_kp_printed[7] = {
    "PB PB PM PM PS ZO ZO", "PB PB PM PS PS ZO NS", "PM PM PM PS ZO NS NS",
    "PM PM PS ZO NS NM NM", "PS PS ZO NS NS NM NM", "PS ZO NS NM NM NM NB",
    "ZO ZO NM NM NM NB NB",
};
static const char *const fpid_ki_printed[7] = {
    "NB NB NM NM NS ZO ZO", "NB NB NM NS NS ZO ZO", "NB NM NS NS ZO PS PS",
    "NM NM NS ZO PS PM PM", "NM NS ZO PS PS PM PB", "ZO ZO PS PS PM PB PB",
    "ZO ZO PS PM PM PB PB",
};
static const char *const fpid_kd_printed[7] = {
    "PS NS NB NB NB NM PS", "PS NS NB NM NM NS ZO", "ZO NS NM NM NS NS ZO",
    "ZO NS NS NS NS NS ZO", "ZO ZO ZO ZO ZO ZO ZO", "PB NS PS PS PS PS PB",
    "PB PM PM PM PS PS PB",
};

/* A table under test: the printed rows, the term names, the library object,
 * and the output centres a caller might choose (physical values). */
typedef struct {
    const char *name;
    const char *const *rows;
    const char *const *out_names;
    unsigned n_in, n_out;
    const assg_fuzzy_rulebase_t *rb;
    double centres[ASSG_FUZZY_TERMS_MAX];
} table_t;

static const table_t tables[] = {
    {"APS", aps_paper, aps_names_out, 7, 5, &assg_fuzzy_aps, {1.0, 2.0, 3.5, 5.0, 8.0}},
    {"AEF", aef_paper, aef_names_out, 3, 4, &assg_fuzzy_aef, {0.05, 0.3, 0.6, 0.9}},
    {"FPID-Kp", fpid_kp_printed, fpid_names, 7, 7, &assg_fuzzy_fpid_kp,
     {-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3}},
    {"FPID-Ki", fpid_ki_printed, fpid_names, 7, 7, &assg_fuzzy_fpid_ki,
     {-0.06, -0.04, -0.02, 0.0, 0.02, 0.04, 0.06}},
    {"FPID-Kd", fpid_kd_printed, fpid_names, 7, 7, &assg_fuzzy_fpid_kd,
     {-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0}},
};
#define N_TABLES (sizeof(tables) / sizeof(tables[0]))

/* Output term index of cell (r, c) of a printed table, by name. */
static unsigned printed_term(const char *const *rows, const char *const *names, unsigned n_out,
                             unsigned r, unsigned c)
{
    const char *s = rows[r];
    unsigned col = 0, j;
    char tok[4];
    for (;;) {
        size_t len;
        while (*s == ' ') {
            s++;
        }
        len = strcspn(s, " ");
        assert_true(len > 0 && len < sizeof(tok));
        if (col == c) {
            memcpy(tok, s, len);
            tok[len] = '\0';
            break;
        }
        s += len;
        col++;
    }
    for (j = 0; j < n_out; j++) {
        if (strcmp(tok, names[j]) == 0) {
            return j;
        }
    }
    fail_msg("unknown term %s", tok);
    return 0;
}

static double span_of(const double *c, unsigned n)
{
    double lo = c[0], hi = c[0];
    unsigned j;
    for (j = 1; j < n; j++) {
        lo = (c[j] < lo) ? c[j] : lo;
        hi = (c[j] > hi) ? c[j] : hi;
    }
    return hi - lo;
}

/* ---- independent double-precision reference ----------------------------- */
/* Triangular MF i of n on [-1, 1] with shoulders, evaluated by division. */
static double ref_mu(double x, unsigned i, unsigned n)
{
    const double step = 2.0 / (double)(n - 1u);
    const double pk = -1.0 + step * (double)i;
    double m;
    if (x < -1.0) {
        x = -1.0;
    }
    if (x > 1.0) {
        x = 1.0;
    }
    if (i == 0u && x <= pk) {
        return 1.0;
    }
    if (i == n - 1u && x >= pk) {
        return 1.0;
    }
    m = 1.0 - fabs(x - pk) / step;
    return (m > 0.0) ? m : 0.0;
}

/* Mamdani min-max over every rule, height defuzzification. */
static double ref_eval(unsigned n1, unsigned n2, unsigned n_out, const unsigned *rule,
                       const double *c, double x1, double x2)
{
    double h[ASSG_FUZZY_TERMS_MAX] = {0.0};
    double num = 0.0, den = 0.0;
    unsigned i, j;
    for (i = 0; i < n1; i++) {
        for (j = 0; j < n2; j++) {
            const double a = ref_mu(x1, i, n1), b = ref_mu(x2, j, n2);
            const double w = (a < b) ? a : b;
            const unsigned t = rule[i * n2 + j];
            h[t] = (w > h[t]) ? w : h[t];
        }
    }
    for (j = 0; j < n_out; j++) {
        num += h[j] * c[j];
        den += h[j];
    }
    return num / den;
}

static void printed_rules(const table_t *tb, unsigned *rule)
{
    unsigned r, c;
    for (r = 0; r < tb->n_in; r++) {
        for (c = 0; c < tb->n_in; c++) {
            rule[r * tb->n_in + c] = printed_term(tb->rows, tb->out_names, tb->n_out, r, c);
        }
    }
}

static void centres_of(const table_t *tb, assg_real_t *cq)
{
    unsigned j;
    for (j = 0; j < tb->n_out; j++) {
        cq[j] = from_d(tb->centres[j]);
    }
}

static double peak(unsigned i, unsigned n)
{
    return -1.0 + 2.0 * (double)i / (double)(n - 1u);
}

#if ASSG_FIXED
/* Bound at a peak in the fixed build: the quantised input moves u by up to
 * (N-1)/4 LSB, the membership rounding adds 1/2 LSB, so up to
 * ((N-1)/4 + 1/2) LSB of membership leaks to each neighbouring rule (at most
 * three of them); each leak moves y by at most leak * |c_j - c_rule| / den
 * with den >= 1 - leak; plus the rounding of y and of the centres. */
static double peak_tol_fixed(unsigned n, double span)
{
    const double leak = ((double)(n - 1u) / 4.0 + 0.5) * LSB;
    return 3.0 * leak * span / (1.0 - 3.0 * leak) + 2.0 * LSB;
}
#endif

/* Engine vs the double model at the engine's own (quantised) inputs and
 * centres.  Float: binary32 rounding of u and of the sums.  Fixed: the one
 * rounded division (1/2 LSB), and, when N - 1 is odd, the rounding of the
 * Q15.17 position fraction to a Q16.16 membership (1/2 LSB): an error e in
 * the heights moves y by at most sum |e| |c_j - y| / den <= 4 e span / (1/2). */
static double tol_engine(unsigned n1, unsigned n2, double span)
{
#if ASSG_FIXED
    const int frac_rounded = (((n1 - 1u) & 1u) != 0u) || (((n2 - 1u) & 1u) != 0u);
    return TOL_FIXED_LSB * LSB + (frac_rounded ? 4.0 * span * LSB : 0.0);
#else
    (void)n1;
    (void)n2;
    return TOL_FLOAT_REL * span;
#endif
}

/* ---- rule tables -------------------------------------------------------- */
static void test_assg_fuzzy_rulebase_check_should_accept_every_shipped_table(void **state)
{
    unsigned t;
    (void)state;
    for (t = 0; t < N_TABLES; t++) {
        assert_int_equal(assg_fuzzy_rulebase_check(tables[t].rb), ASSG_OK);
        assert_int_equal(tables[t].rb->n_in1, tables[t].n_in);
        assert_int_equal(tables[t].rb->n_in2, tables[t].n_in);
        assert_int_equal(tables[t].rb->n_out, tables[t].n_out);
    }
}

static void test_fuzzy_rules_should_equal_every_printed_cell(void **state)
{
    unsigned t, r, c;
    (void)state;
    for (t = 0; t < N_TABLES; t++) {
        const table_t *tb = &tables[t];
        for (r = 0; r < tb->n_in; r++) {
            for (c = 0; c < tb->n_in; c++) {
                const unsigned want = printed_term(tb->rows, tb->out_names, tb->n_out, r, c);
                if (tb->rb->rules[r * tb->n_in + c] != want) {
                    fail_msg("%s row %u col %u: %u, printed %u", tb->name, r, c,
                             (unsigned)tb->rb->rules[r * tb->n_in + c], want);
                }
            }
        }
    }
}

static void test_fuzzy_rules_should_hold_aps_table_1_rows_by_name(void **state)
{
    /* Table 1, row "Z": EL L M M L L EL; row "LN": EL EL L M ES ES ES;
     * row "LP" (= BP): ES ES ES S EL EL EL; column "LB" (= BP): ES ES M EL EL EL EL */
    static const uint8_t row_z[7] = {ASSG_APS_EL, ASSG_APS_L, ASSG_APS_M, ASSG_APS_M,
                                     ASSG_APS_L,  ASSG_APS_L, ASSG_APS_EL};
    static const uint8_t row_ln[7] = {ASSG_APS_EL, ASSG_APS_EL, ASSG_APS_L, ASSG_APS_M,
                                      ASSG_APS_ES, ASSG_APS_ES, ASSG_APS_ES};
    static const uint8_t row_bp[7] = {ASSG_APS_ES, ASSG_APS_ES, ASSG_APS_ES, ASSG_APS_S,
                                      ASSG_APS_EL, ASSG_APS_EL, ASSG_APS_EL};
    static const uint8_t col_bp[7] = {ASSG_APS_ES, ASSG_APS_ES, ASSG_APS_M, ASSG_APS_EL,
                                      ASSG_APS_EL, ASSG_APS_EL, ASSG_APS_EL};
    const uint8_t *r = assg_fuzzy_aps.rules;
    unsigned k;
    (void)state;
    (void)aps_names_in;
    assert_memory_equal(&r[ASSG_APS_Z * 7], row_z, 7);
    assert_memory_equal(&r[ASSG_APS_LN * 7], row_ln, 7);
    assert_memory_equal(&r[ASSG_APS_BP * 7], row_bp, 7);
    for (k = 0; k < 7; k++) {
        assert_int_equal(r[k * 7 + ASSG_APS_BP], col_bp[k]);
    }
    assert_int_equal(r[ASSG_APS_SP * 7 + ASSG_APS_LN], ASSG_APS_M);
    assert_int_equal(r[ASSG_APS_SN * 7 + ASSG_APS_SP], ASSG_APS_S);
}

static void test_fuzzy_rules_should_hold_aef_table_2_by_name(void **state)
{
    static const uint8_t want[9] = {ASSG_AEF_ES, ASSG_AEF_S, ASSG_AEF_ES, ASSG_AEF_M, ASSG_AEF_L,
                                    ASSG_AEF_M,  ASSG_AEF_ES, ASSG_AEF_S, ASSG_AEF_ES};
    (void)state;
    (void)aef_names_in;
    assert_memory_equal(assg_fuzzy_aef.rules, want, 9);
}

static void test_fuzzy_rules_should_hold_fpid_rows_by_name(void **state)
{
    const uint8_t *kp = assg_fuzzy_fpid_kp.rules;
    const uint8_t *ki = assg_fuzzy_fpid_ki.rules;
    const uint8_t *kd = assg_fuzzy_fpid_kd.rules;
    (void)state;
    /* the cell where the printed table and Liu's chap4_7a.m differ */
    assert_int_equal(kd[ASSG_FPID_PM * 7 + ASSG_FPID_NM], ASSG_FPID_NS);
    assert_int_equal(kd[ASSG_FPID_PS * 7 + ASSG_FPID_NB], ASSG_FPID_ZO);
    assert_int_equal(kp[ASSG_FPID_NM * 7 + ASSG_FPID_PB], ASSG_FPID_NS);
    assert_int_equal(kp[ASSG_FPID_ZO * 7 + ASSG_FPID_ZO], ASSG_FPID_ZO);
    assert_int_equal(ki[ASSG_FPID_PS * 7 + ASSG_FPID_PB], ASSG_FPID_PB);
    assert_int_equal(ki[ASSG_FPID_NS * 7 + ASSG_FPID_NB], ASSG_FPID_NB);
}

static void test_assg_fuzzy_rulebase_check_should_reject_invalid_rulebases(void **state)
{
    static const uint8_t ok9[81] = {0};
    static const uint8_t bad[9] = {0, 1, 2, 3, 0, 1, 2, 3, 4}; /* 4 >= n_out = 4 */
    assg_fuzzy_rulebase_t rb;
    (void)state;
    assert_int_equal(assg_fuzzy_rulebase_check(NULL), ASSG_ERR_NULL);
    rb.n_in1 = 3;
    rb.n_in2 = 3;
    rb.n_out = 4;
    rb.rules = NULL;
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_ERR_NULL);
    rb.rules = bad;
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_ERR_CONFIG);
    rb.n_out = 5;
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_OK);
    rb.rules = ok9;
    rb.n_in1 = 2;
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_ERR_CONFIG);
    rb.n_in1 = 10;
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_ERR_CONFIG);
    rb.n_in1 = 9;
    rb.n_in2 = 9;
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_OK);
    rb.n_in2 = 2;
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_ERR_CONFIG);
    rb.n_in2 = 3;
    rb.n_out = 1;
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_ERR_CONFIG);
    rb.n_out = 10;
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_ERR_CONFIG);
}

/* ---- evaluation --------------------------------------------------------- */
static void test_assg_fuzzy_eval_should_return_rule_centre_at_every_peak(void **state)
{
    unsigned t, r, c;
    (void)state;
    for (t = 0; t < N_TABLES; t++) {
        const table_t *tb = &tables[t];
        const double span = span_of(tb->centres, tb->n_out);
#if ASSG_FIXED
        const double tol = peak_tol_fixed(tb->n_in, span);
#else
        const double tol = TOL_FLOAT_REL * span;
#endif
        assg_real_t cq[ASSG_FUZZY_TERMS_MAX];
        centres_of(tb, cq);
        for (r = 0; r < tb->n_in; r++) {
            for (c = 0; c < tb->n_in; c++) {
                const unsigned term = printed_term(tb->rows, tb->out_names, tb->n_out, r, c);
                assg_real_t y = ASSG_R(-123.0);
                assg_sat_t sat = 0;
                const int st = assg_fuzzy_eval(tb->rb, cq, from_d(peak(r, tb->n_in)),
                                               from_d(peak(c, tb->n_in)), &y, &sat);
                assert_int_equal(st, ASSG_OK);
                assert_int_equal(sat, 0);
                if (fabs(to_d(y) - to_d(cq[term])) > tol) {
                    fail_msg("%s row %u col %u: y = %.9g, centre of %s = %.9g, tol %.3g",
                             tb->name, r, c, to_d(y), tb->out_names[term], to_d(cq[term]), tol);
                }
            }
        }
    }
}

/* Grid: the universe, its edges, points just inside and outside, far outside. */
static const double grid_extra[] = {-1.0,    1.0,      -1.0 + 1e-4, 1.0 - 1e-4, -1.0 - 1e-4,
                                    1.0 + 1e-4, 0.0,   1e-5,        -1e-5,      0.5,
                                    -0.5,   1.0 / 3.0, -2.0 / 3.0,  2.0,        -2.0,
                                    10.0,   -100.0};
#define N_GRID_STEP 49 /* -1.2 .. 1.2 in steps of 0.05 */
#define N_GRID      (N_GRID_STEP + (unsigned)(sizeof(grid_extra) / sizeof(grid_extra[0])))

static double grid(unsigned k)
{
    return (k < N_GRID_STEP) ? (-1.2 + 0.05 * (double)k) : grid_extra[k - N_GRID_STEP];
}

/* Fixed vs float: each build is compared with the double model at the
 * nominal (unquantised) inputs and centres.  Besides tol_engine(), the
 * fixed build sees the input quantisation (1/2 LSB of x moves u, hence the
 * memberships, by (N-1)/4 LSB; heights by as much, y by 8 times that times
 * the span) and the centre quantisation (1/2 LSB).  The float build's
 * input quantisation (binary32, 2^-24 relative) stays inside TOL_FLOAT_REL. */
static double tol_nominal(unsigned n1, unsigned n2, double span)
{
#if ASSG_FIXED
    const unsigned n = (n1 > n2) ? n1 : n2;
    return tol_engine(n1, n2, span) + 0.5 * LSB + 8.0 * ((double)(n - 1u) / 4.0) * span * LSB;
#else
    return tol_engine(n1, n2, span);
#endif
}

/* Evaluate a rule base over grid x grid and compare with the double model,
 * either at the quantised inputs/centres (nominal = 0) or at the nominal
 * ones (nominal = 1).  Returns the worst error as a fraction of the bound. */
static double sweep(const char *name, const assg_fuzzy_rulebase_t *rb, const unsigned *rule,
                    const double *centres, int nominal)
{
    const unsigned n1 = rb->n_in1, n2 = rb->n_in2, n_out = rb->n_out;
    const double span = span_of(centres, n_out);
    const double tol = nominal ? tol_nominal(n1, n2, span) : tol_engine(n1, n2, span);
    assg_real_t cq[ASSG_FUZZY_TERMS_MAX];
    double cd[ASSG_FUZZY_TERMS_MAX];
    double worst = 0.0;
    assg_sat_t sat = 0;
    unsigned a, b, j;
    for (j = 0; j < n_out; j++) {
        cq[j] = from_d(centres[j]);
        cd[j] = nominal ? centres[j] : to_d(cq[j]);
    }
    for (a = 0; a < N_GRID; a++) {
        for (b = 0; b < N_GRID; b++) {
            const assg_real_t x1 = from_d(grid(a)), x2 = from_d(grid(b));
            const double want = nominal ? ref_eval(n1, n2, n_out, rule, cd, grid(a), grid(b))
                                        : ref_eval(n1, n2, n_out, rule, cd, to_d(x1), to_d(x2));
            assg_real_t y;
            double err;
            assert_int_equal(assg_fuzzy_eval(rb, cq, x1, x2, &y, &sat), ASSG_OK);
            err = fabs(to_d(y) - want);
            if (err > tol) {
                fail_msg("%s (%g, %g): y = %.9g, ref %.9g, err %.3g > tol %.3g", name, grid(a),
                         grid(b), to_d(y), want, err, tol);
            }
            worst = (err / tol > worst) ? err / tol : worst;
        }
    }
    assert_int_equal(sat, 0);
    return worst;
}

static void test_assg_fuzzy_eval_should_match_double_reference_between_centres(void **state)
{
    unsigned t;
    double worst = 0.0;
    (void)state;
    for (t = 0; t < N_TABLES; t++) {
        unsigned rule[81];
        double w;
        printed_rules(&tables[t], rule);
        w = sweep(tables[t].name, tables[t].rb, rule, tables[t].centres, 0);
        worst = (w > worst) ? w : worst;
    }
    print_message("shipped tables vs double model: worst error %.3f of the bound\n", worst);
}

static void test_assg_fuzzy_eval_should_agree_across_builds_within_tolerance(void **state)
{
    unsigned t;
    double worst = 0.0;
    (void)state;
    for (t = 0; t < N_TABLES; t++) {
        unsigned rule[81];
        double w;
        printed_rules(&tables[t], rule);
        w = sweep(tables[t].name, tables[t].rb, rule, tables[t].centres, 1);
        worst = (w > worst) ? w : worst;
    }
    print_message("shipped tables vs double model at nominal inputs: worst %.3f of the bound\n",
                  worst);
}

/* Generic partitions N = 3..9 (odd and even), with a scrambled rule table. */
static void test_assg_fuzzy_eval_should_support_every_partition_size(void **state)
{
    static const double centres[ASSG_FUZZY_TERMS_MAX] = {-4.0, -2.5, -1.0, -0.25, 0.0,
                                                          0.5,  1.5,  3.0,  6.0};
    unsigned n1, n2, k;
    double worst = 0.0;
    (void)state;
    for (n1 = ASSG_FUZZY_IN_TERMS_MIN; n1 <= ASSG_FUZZY_TERMS_MAX; n1++) {
        for (n2 = ASSG_FUZZY_IN_TERMS_MIN; n2 <= ASSG_FUZZY_TERMS_MAX; n2++) {
            const unsigned n_out = 2u + (n1 + n2) % 8u;
            uint8_t rules8[81];
            unsigned rule[81];
            assg_fuzzy_rulebase_t rb;
            char name[32];
            double w;
            for (k = 0; k < n1 * n2; k++) {
                rule[k] = (k * 7u + k / 3u) % n_out;
                rules8[k] = (uint8_t)rule[k];
            }
            rb.n_in1 = (uint8_t)n1;
            rb.n_in2 = (uint8_t)n2;
            rb.n_out = (uint8_t)n_out;
            rb.rules = rules8;
            assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_OK);
            (void)snprintf(name, sizeof(name), "%ux%u->%u", n1, n2, n_out);
            w = sweep(name, &rb, rule, centres, 0);
            worst = (w > worst) ? w : worst;
            w = sweep(name, &rb, rule, centres, 1);
            worst = (w > worst) ? w : worst;
        }
    }
    print_message("N = 3..9 vs double model: worst error %.3f of the bound\n", worst);
}

static void test_assg_fuzzy_eval_should_clamp_inputs_outside_universe(void **state)
{
    static const double xs[] = {-1.0, -0.7, -0.2, 0.0, 0.35, 0.8, 1.0};
    const table_t *tb = &tables[0];
    assg_real_t cq[ASSG_FUZZY_TERMS_MAX];
    assg_sat_t sat = 0;
    unsigned k;
    (void)state;
    centres_of(tb, cq);
    for (k = 0; k < sizeof(xs) / sizeof(xs[0]); k++) {
        const assg_real_t x = from_d(xs[k]);
        assg_real_t y_in, y_out;
        /* beyond +1 is the same as +1 ... */
        assert_int_equal(assg_fuzzy_eval(tb->rb, cq, ASSG_R(1.0), x, &y_in, &sat), ASSG_OK);
        assert_int_equal(assg_fuzzy_eval(tb->rb, cq, ASSG_R(1.5), x, &y_out, &sat), ASSG_OK);
        assert_true(y_in == y_out);
        assert_int_equal(assg_fuzzy_eval(tb->rb, cq, ASSG_REAL_MAX, x, &y_out, &sat), ASSG_OK);
        assert_true(y_in == y_out);
        /* ... beyond -1 the same as -1, on either input */
        assert_int_equal(assg_fuzzy_eval(tb->rb, cq, x, ASSG_R(-1.0), &y_in, &sat), ASSG_OK);
        assert_int_equal(assg_fuzzy_eval(tb->rb, cq, x, ASSG_R(-3.0), &y_out, &sat), ASSG_OK);
        assert_true(y_in == y_out);
        assert_int_equal(assg_fuzzy_eval(tb->rb, cq, x, ASSG_REAL_MIN, &y_out, &sat), ASSG_OK);
        assert_true(y_in == y_out);
    }
    /* the corners are shoulders: exactly the corner rules' centres */
    {
        assg_real_t y;
        assert_int_equal(assg_fuzzy_eval(tb->rb, cq, ASSG_R(-5.0), ASSG_R(-5.0), &y, &sat), ASSG_OK);
        assert_true(y == cq[ASSG_APS_EL]); /* (LN, LN) -> EL */
        assert_int_equal(assg_fuzzy_eval(tb->rb, cq, ASSG_R(5.0), ASSG_R(-5.0), &y, &sat), ASSG_OK);
        assert_true(y == cq[ASSG_APS_ES]); /* (BP, LN) -> ES */
    }
    assert_int_equal(sat, 0);
}

#if !ASSG_FIXED /* Q16.16 has no NaN or infinity */
static void test_assg_fuzzy_eval_should_return_safe_value_for_nonfinite_inputs(void **state)
{
    const table_t *tb = &tables[0];
    assg_real_t cq[ASSG_FUZZY_TERMS_MAX];
    assg_real_t y_safe, y;
    assg_sat_t sat = 0;
    assg_fuzzy_info_t info;
    (void)state;
    centres_of(tb, cq);
    assert_int_equal(assg_fuzzy_eval(tb->rb, cq, 0.0f, 0.0f, &y_safe, &sat), ASSG_OK);
    assert_true(y_safe == cq[ASSG_APS_M]); /* (Z, Z) -> M */
    y = -1.0f;
    assert_int_equal(assg_fuzzy_eval(tb->rb, cq, NAN, 0.5f, &y, &sat), ASSG_ERR_NONFINITE);
    assert_true(y == y_safe);
    y = -1.0f;
    assert_int_equal(assg_fuzzy_eval(tb->rb, cq, 0.5f, NAN, &y, &sat), ASSG_ERR_NONFINITE);
    assert_true(y == y_safe);
    y = -1.0f;
    assert_int_equal(assg_fuzzy_eval(tb->rb, cq, INFINITY, 0.5f, &y, &sat), ASSG_ERR_NONFINITE);
    assert_true(y == y_safe);
    y = -1.0f;
    assert_int_equal(assg_fuzzy_eval(tb->rb, cq, 0.5f, -INFINITY, &y, &sat), ASSG_ERR_NONFINITE);
    assert_true(y == y_safe);
    y = -1.0f;
    assert_int_equal(assg_fuzzy_eval_info(tb->rb, cq, NAN, NAN, &y, &info, &sat),
                     ASSG_ERR_NONFINITE);
    assert_true(y == y_safe);
    assert_int_equal(info.i1[0], ASSG_APS_Z);
    assert_int_equal(info.i2[0], ASSG_APS_Z);
    assert_int_equal(sat, 0);
}
#endif

static void test_assg_fuzzy_eval_should_reject_null_pointers(void **state)
{
    const assg_fuzzy_rulebase_t nulltab = {3, 3, 4, NULL};
    assg_real_t cq[ASSG_FUZZY_TERMS_MAX] = {0};
    assg_real_t y = ASSG_R(7.0);
    assg_sat_t sat = 0;
    assg_fuzzy_info_t info;
    const assg_fuzzy_rulebase_t *rb = &assg_fuzzy_aef;
    (void)state;
    assert_int_equal(assg_fuzzy_eval(NULL, cq, 0, 0, &y, &sat), ASSG_ERR_NULL);
    assert_int_equal(assg_fuzzy_eval(&nulltab, cq, 0, 0, &y, &sat), ASSG_ERR_NULL);
    assert_int_equal(assg_fuzzy_eval(rb, NULL, 0, 0, &y, &sat), ASSG_ERR_NULL);
    assert_int_equal(assg_fuzzy_eval(rb, cq, 0, 0, NULL, &sat), ASSG_ERR_NULL);
    assert_int_equal(assg_fuzzy_eval(rb, cq, 0, 0, &y, NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_fuzzy_eval_info(rb, cq, 0, 0, &y, NULL, &sat), ASSG_ERR_NULL);
    assert_int_equal(assg_fuzzy_eval_info(NULL, cq, 0, 0, &y, &info, &sat), ASSG_ERR_NULL);
    assert_int_equal(assg_fuzzy_eval_info(rb, cq, 0, 0, &y, &info, NULL), ASSG_ERR_NULL);
    assert_true(y == ASSG_R(7.0)); /* nothing written */
    assert_int_equal(sat, 0);
}

static void test_assg_fuzzy_eval_should_reject_invalid_rulebase(void **state)
{
    static const uint8_t rules[9] = {0, 1, 0, 2, 3, 2, 0, 1, 9}; /* 9 >= n_out */
    assg_fuzzy_rulebase_t rb = {3, 3, 4, rules};
    assg_real_t cq[ASSG_FUZZY_TERMS_MAX] = {0};
    assg_real_t y = ASSG_R(7.0);
    assg_sat_t sat = 0;
    (void)state;
    /* the cell (P, P) fires only near (1, 1): eval checks the fired rules */
    assert_int_equal(assg_fuzzy_eval(&rb, cq, ASSG_R(-0.5), ASSG_R(-0.5), &y, &sat), ASSG_OK);
    assert_int_equal(assg_fuzzy_eval(&rb, cq, ASSG_R(0.5), ASSG_R(0.5), &y, &sat),
                     ASSG_ERR_CONFIG);
    assert_true(y == ASSG_R(0.0));
    assert_int_equal(assg_fuzzy_rulebase_check(&rb), ASSG_ERR_CONFIG);
    rb.rules = assg_fuzzy_aef.rules;
    rb.n_in1 = 2;
    y = ASSG_R(7.0);
    assert_int_equal(assg_fuzzy_eval(&rb, cq, 0, 0, &y, &sat), ASSG_ERR_CONFIG);
    assert_true(y == ASSG_R(0.0));
    rb.n_in1 = 10;
    assert_int_equal(assg_fuzzy_eval(&rb, cq, 0, 0, &y, &sat), ASSG_ERR_CONFIG);
    rb.n_in1 = 3;
    rb.n_in2 = 10;
    assert_int_equal(assg_fuzzy_eval(&rb, cq, 0, 0, &y, &sat), ASSG_ERR_CONFIG);
    rb.n_in2 = 3;
    rb.n_out = 1;
    assert_int_equal(assg_fuzzy_eval(&rb, cq, 0, 0, &y, &sat), ASSG_ERR_CONFIG);
    rb.n_out = 10;
    assert_int_equal(assg_fuzzy_eval(&rb, cq, 0, 0, &y, &sat), ASSG_ERR_CONFIG);
    rb.n_out = 4;
    assert_int_equal(assg_fuzzy_eval(&rb, cq, 0, 0, &y, &sat), ASSG_OK);
}

static void test_assg_fuzzy_eval_info_should_report_the_fired_rules(void **state)
{
    /* APS at x1 = -0.75 (between LN at -1 and MN at -2/3: u = 0.75, mu = 0.25 / 0.75),
     * x2 = 0.25 (between Z at 0 and SP at 1/3: u = 3.75, mu = 0.25 / 0.75) */
    const table_t *tb = &tables[0];
    assg_real_t cq[ASSG_FUZZY_TERMS_MAX];
    assg_real_t y, y2;
    assg_fuzzy_info_t info;
    assg_sat_t sat = 0;
    double num = 0.0, den = 0.0, h[5] = {0.0};
    unsigned k;
    (void)state;
    centres_of(tb, cq);
    assert_int_equal(assg_fuzzy_eval_info(tb->rb, cq, ASSG_R(-0.75), ASSG_R(0.25), &y, &info, &sat),
                     ASSG_OK);
    assert_int_equal(info.i1[0], ASSG_APS_LN);
    assert_int_equal(info.i1[1], ASSG_APS_LN);
    assert_int_equal(info.i1[2], ASSG_APS_MN);
    assert_int_equal(info.i1[3], ASSG_APS_MN);
    assert_int_equal(info.i2[0], ASSG_APS_Z);
    assert_int_equal(info.i2[1], ASSG_APS_SP);
    assert_int_equal(info.i2[2], ASSG_APS_Z);
    assert_int_equal(info.i2[3], ASSG_APS_SP);
    /* Table 1: (LN, Z) = M, (LN, SP) = ES, (MN, Z) = S, (MN, SP) = ES */
    assert_int_equal(info.term[0], ASSG_APS_M);
    assert_int_equal(info.term[1], ASSG_APS_ES);
    assert_int_equal(info.term[2], ASSG_APS_S);
    assert_int_equal(info.term[3], ASSG_APS_ES);
    assert_true(fabs(to_d(info.mu1[0]) - 0.25) <= LSB);
    assert_true(fabs(to_d(info.mu1[1]) - 0.75) <= LSB);
    assert_true(fabs(to_d(info.mu2[0]) - 0.25) <= LSB);
    assert_true(fabs(to_d(info.mu2[1]) - 0.75) <= LSB);
    assert_true(fabs(to_d(info.w[0]) - 0.25) <= LSB);
    assert_true(fabs(to_d(info.w[1]) - 0.25) <= LSB);
    assert_true(fabs(to_d(info.w[2]) - 0.25) <= LSB);
    assert_true(fabs(to_d(info.w[3]) - 0.75) <= LSB);
    /* ES fired twice (0.25 and 0.75): max aggregation keeps 0.75 */
    for (k = 0; k < 4; k++) {
        const double w = to_d(info.w[k]);
        h[info.term[k]] = (w > h[info.term[k]]) ? w : h[info.term[k]];
    }
    for (k = 0; k < 5; k++) {
        num += h[k] * to_d(cq[k]);
        den += h[k];
    }
    assert_true(fabs(den - 1.25) <= 2.0 * LSB);
    assert_true(fabs(to_d(info.height_sum) - 1.25) <= 2.0 * LSB);
    assert_true(fabs(to_d(y) - num / den) <= 2.0 * LSB);
    /* eval and eval_info give the same output */
    assert_int_equal(assg_fuzzy_eval(tb->rb, cq, ASSG_R(-0.75), ASSG_R(0.25), &y2, &sat), ASSG_OK);
    assert_true(y == y2);
    assert_int_equal(sat, 0);
}

static void test_assg_fuzzy_eval_should_keep_output_between_extreme_centres(void **state)
{
    /* centres at the ends of the Q16.16 range: no overflow, no saturation */
    assg_real_t cq[ASSG_FUZZY_TERMS_MAX];
    unsigned a, b;
    assg_sat_t sat = 0;
    (void)state;
    cq[ASSG_APS_ES] = ASSG_REAL_MIN;
    cq[ASSG_APS_S] = ASSG_R(-1000.0);
    cq[ASSG_APS_M] = ASSG_R(0.0);
    cq[ASSG_APS_L] = ASSG_R(1000.0);
    cq[ASSG_APS_EL] = ASSG_REAL_MAX;
    for (a = 0; a < N_GRID; a++) {
        for (b = 0; b < N_GRID; b++) {
            assg_real_t y;
            assert_int_equal(
                assg_fuzzy_eval(&assg_fuzzy_aps, cq, from_d(grid(a)), from_d(grid(b)), &y, &sat),
                ASSG_OK);
            assert_true(y >= ASSG_REAL_MIN && y <= ASSG_REAL_MAX);
        }
    }
    assert_int_equal(sat, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_assg_fuzzy_rulebase_check_should_accept_every_shipped_table),
        cmocka_unit_test(test_assg_fuzzy_rulebase_check_should_reject_invalid_rulebases),
        cmocka_unit_test(test_fuzzy_rules_should_equal_every_printed_cell),
        cmocka_unit_test(test_fuzzy_rules_should_hold_aps_table_1_rows_by_name),
        cmocka_unit_test(test_fuzzy_rules_should_hold_aef_table_2_by_name),
        cmocka_unit_test(test_fuzzy_rules_should_hold_fpid_rows_by_name),
        cmocka_unit_test(test_assg_fuzzy_eval_should_return_rule_centre_at_every_peak),
        cmocka_unit_test(test_assg_fuzzy_eval_should_match_double_reference_between_centres),
        cmocka_unit_test(test_assg_fuzzy_eval_should_agree_across_builds_within_tolerance),
        cmocka_unit_test(test_assg_fuzzy_eval_should_support_every_partition_size),
        cmocka_unit_test(test_assg_fuzzy_eval_should_clamp_inputs_outside_universe),
#if !ASSG_FIXED
        cmocka_unit_test(test_assg_fuzzy_eval_should_return_safe_value_for_nonfinite_inputs),
#endif
        cmocka_unit_test(test_assg_fuzzy_eval_should_reject_null_pointers),
        cmocka_unit_test(test_assg_fuzzy_eval_should_reject_invalid_rulebase),
        cmocka_unit_test(test_assg_fuzzy_eval_info_should_report_the_fired_rules),
        cmocka_unit_test(test_assg_fuzzy_eval_should_keep_output_between_extreme_centres),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
