/*
 * The firmware's controller pages and the mapping to the library's configurations are
 * the parameter schema's (params/schema.toml, through build/fw-gen/ctl_schema.h):
 * - every parameter of a controller's page has its descriptor with the schema's range and
 *   type, and the command limit of the output check is the schema's u_max_rpm range;
 * - the mapping (firmware/app/ecu_ctl_cfg.c): a page member changed alone changes the cfg
 *   field the schema names for it to the member's value, and no byte outside that field
 *   (and the fields cfg_also names: u_min = -u_max);
 * - the SIL's reader (host_sim/sil/ctl_params.c, linked: FW_TEXTRA_test_param_schema), which
 *   maps through the same module: every parameter of each controller set by --set changes
 *   its schema field to the value, and nothing else, including the one without a firmware
 *   id (sgp.pred_weight).
 * Run from the repository root (make test-firmware does).
 */
#include "fw_mock.h"

#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "ctl_params.h"
#include "ctl_schema.h"

#define T_REAL ECU_PT_REAL
#define T_COEF ECU_PT_COEF
#define T_U32 ECU_PT_U32

/* ---- the descriptors ------------------------------------------------------------------ */
typedef struct {
    const char *name;
    uint8_t type;
    double lo, hi;
} schema_row_t;

#define ROW(id, name, page, ptype, member, type, lo, hi, def) { name, T_##type, lo, hi },
static const schema_row_t rows[] = {
    CTL_SCHEMA_FW_PID(ROW) CTL_SCHEMA_FW_FPID(ROW) CTL_SCHEMA_FW_SMCPID(ROW) CTL_SCHEMA_FW_ASSG(ROW)
    CTL_SCHEMA_FW2_ASSG(ROW) CTL_SCHEMA_FW_PID_FF(ROW) CTL_SCHEMA_FW_ASSG_FF(ROW) CTL_SCHEMA_FW2_ASSG_FF(ROW)
    CTL_SCHEMA_FW_ADRC(ROW) CTL_SCHEMA_FW_SMITHPID(ROW)
};
#undef ROW

static double as_double(uint8_t type, ecu_pval_t v)
{
    switch (type) {
    case ECU_PT_REAL:
        return assg_to_double(v.r);
    case ECU_PT_COEF:
        return assg_c_to_double(v.c);
    default:
        return (double)v.u;
    }
}

static void test_each_schema_parameter_should_have_its_descriptor_with_the_schemas_type_and_range(void **state)
{
    size_t i;
    (void)state;
    for (i = 0; i < sizeof rows / sizeof rows[0]; i++) {
        uint32_t id = 0u;
        const ecu_param_desc_t *d = NULL;
        assg_sat_t sat = 0;
        assert_int_equal(ecu_param_find(rows[i].name, &id), ECU_OK);
        assert_int_equal(ecu_param_desc(id, &d), ECU_OK);
        assert_int_equal(d->type, rows[i].type);
        if (rows[i].type == ECU_PT_REAL) {
            assert_true(d->lo.r == assg_from_double(rows[i].lo, &sat));
            assert_true(d->hi.r == assg_from_double(rows[i].hi, &sat));
        } else if (rows[i].type == ECU_PT_COEF) {
            assert_true(d->lo.c == assg_c_from_double(rows[i].lo, &sat));
            assert_true(d->hi.c == assg_c_from_double(rows[i].hi, &sat));
        } else {
            assert_true(d->lo.u == (uint32_t)rows[i].lo && d->hi.u == (uint32_t)rows[i].hi);
        }
        assert_true(as_double(d->type, d->lo) <= as_double(d->type, d->def));
        assert_true(as_double(d->type, d->def) <= as_double(d->type, d->hi));
    }
}

static void test_the_output_checks_command_limit_should_be_the_schemas_u_max_range(void **state)
{
    static const char *const names[] = { "pid.loop.u_max_rpm",    "fpid.loop.u_max_rpm",    "smcpid.loop.u_max_rpm",
                                         "assg.loop.u_max_rpm",   "pid_ff.loop.u_max_rpm",  "assg_ff.loop.u_max_rpm",
                                         "adrc.loop.u_max_rpm",   "smithpid.loop.u_max_rpm" };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof names / sizeof names[0]; i++) {
        uint32_t id = 0u;
        const ecu_param_desc_t *d = NULL;
        assert_int_equal(ecu_param_find(names[i], &id), ECU_OK);
        assert_int_equal(ecu_param_desc(id, &d), ECU_OK);
        assert_true(d->hi.r == ASSG_R(ECU_U_MAX_RPM_LIMIT));
    }
}

/* ---- the cfg fields ------------------------------------------------------------------- */
typedef struct {
    const char *id;
    uint8_t type;
    size_t off, len;
} cfg_field_t;

#define FIELD(id, type, ctype, field) { #id, T_##type, offsetof(ctype, field), sizeof(((ctype *)0)->field) },
#define ALSO(id, ctype, field) { #id, 0u, offsetof(ctype, field), sizeof(((ctype *)0)->field) },

typedef struct {
    const cfg_field_t *f, *also;
    size_t nf, na;
} cfg_fields_t;

static double field_value(const uint8_t *cfg, const cfg_field_t *f)
{
    if (f->type == ECU_PT_REAL) {
        assg_real_t r;
        memcpy(&r, cfg + f->off, sizeof r);
        return assg_to_double(r);
    }
    if (f->type == ECU_PT_COEF) {
        assg_coef_t c;
        memcpy(&c, cfg + f->off, sizeof c);
        return assg_c_to_double(c);
    }
    if (f->len == 1u) {
        return (double)cfg[f->off];
    }
    {
        uint32_t u;
        memcpy(&u, cfg + f->off, sizeof u);
        return (double)u;
    }
}

static int in_span(size_t byte, const char *id, const cfg_field_t *f, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (strcmp(f[i].id, id) == 0 && byte >= f[i].off && byte < f[i].off + f[i].len) {
            return 1;
        }
    }
    return 0;
}

/* cfg b differs from cfg a only inside the fields the schema gives parameter id, and the
 * parameter's own field holds value */
static void check_one(const char *id, const void *a, const void *b, size_t n, const cfg_fields_t *fs, double value)
{
    const uint8_t *pa = (const uint8_t *)a, *pb = (const uint8_t *)b;
    size_t i, found = fs->nf;
    for (i = 0; i < fs->nf; i++) {
        if (strcmp(fs->f[i].id, id) == 0) {
            found = i;
        }
    }
    if (found == fs->nf) {
        fail_msg("%s: no cfg field in the schema", id);
    }
    if (field_value(pb, &fs->f[found]) != value) {
        fail_msg("%s: its cfg field holds %.9g, not %.9g", id, field_value(pb, &fs->f[found]), value);
    }
    for (i = 0; i < n; i++) {
        if (pa[i] != pb[i] && !in_span(i, id, fs->f, fs->nf) && !in_span(i, id, fs->also, fs->na)) {
            fail_msg("%s: cfg byte %u changed, outside the schema's fields of the parameter", id, (unsigned)i);
        }
    }
}

static double bump_REAL(assg_real_t *x)
{
    *x = (*x == ASSG_R(7.0)) ? ASSG_R(8.0) : ASSG_R(7.0);
    return assg_to_double(*x);
}

static double bump_COEF(assg_coef_t *x)
{
    *x = (*x == ASSG_C(0.5)) ? ASSG_C(0.25) : ASSG_C(0.5);
    return assg_c_to_double(*x);
}

static double bump_U32(uint32_t *x)
{
    *x = (*x == 9u) ? 10u : 9u;
    return (double)*x;
}

static ecu_params_t base, q;

/* one row of CTL_SCHEMA_FW_<NAME>: that member of the page changed alone, mapped, compared
 * (PG: the page of q, MAP: the mapping, a and b: the cfg before and after) */
#define BUMP(id, name, page, ptype, member, type, lo, hi, def)    \
    q = base;                                                     \
    v = bump_##type(&PG.member);                                  \
    assert_int_equal(MAP(&PG, &b), ECU_OK);                       \
    check_one(#id, &a, &b, sizeof a, &fs, v);                     \
    n++;

#define CFG_FIELDS(NAME)                                                                              \
    static const cfg_field_t f_[] = { CTL_SCHEMA_CFG_##NAME(FIELD) };                                 \
    static const cfg_field_t also_[] = { CTL_SCHEMA_CFG_ALSO_##NAME(ALSO){ "", 0u, 0u, 0u } };       \
    const cfg_fields_t fs = { f_, also_, sizeof f_ / sizeof f_[0], sizeof also_ / sizeof also_[0] - 1u }

static void test_the_pid_page_should_set_the_schemas_cfg_fields(void **state)
{
    CFG_FIELDS(PID);
    assg_pid_cfg_t a, b;
    double v;
    size_t n = 0u;
    (void)state;
    assert_int_equal(ecu_params_defaults(&base), ECU_OK);
#define PG q.pid
#define MAP(pg, c) ecu_ctl_pid_cfg((pg), 1000u, (c))
    q = base;
    assert_int_equal(MAP(&PG, &a), ECU_OK);
    CTL_SCHEMA_FW_PID(BUMP)
#undef PG
#undef MAP
    assert_int_equal(n, fs.nf);
}

static void test_the_fpid_page_should_set_the_schemas_cfg_fields(void **state)
{
    CFG_FIELDS(FPID);
    assg_fpid_cfg_t a, b;
    double v;
    size_t n = 0u;
    (void)state;
    assert_int_equal(ecu_params_defaults(&base), ECU_OK);
#define PG q.fpid
#define MAP(pg, c) ecu_ctl_fpid_cfg((pg), 1000u, (c))
    q = base;
    assert_int_equal(MAP(&PG, &a), ECU_OK);
    CTL_SCHEMA_FW_FPID(BUMP)
#undef PG
#undef MAP
    assert_int_equal(n, fs.nf);
}

static void test_the_smcpid_page_should_set_the_schemas_cfg_fields(void **state)
{
    CFG_FIELDS(SMCPID);
    assg_smcpid_cfg_t a, b;
    double v;
    size_t n = 0u;
    (void)state;
    assert_int_equal(ecu_params_defaults(&base), ECU_OK);
#define PG q.smcpid
#define MAP(pg, c) ecu_ctl_smcpid_cfg((pg), 1000u, (c))
    q = base;
    assert_int_equal(MAP(&PG, &a), ECU_OK);
    CTL_SCHEMA_FW_SMCPID(BUMP)
#undef PG
#undef MAP
    assert_int_equal(n, fs.nf);
}

static void test_the_assg_page_should_set_the_schemas_cfg_fields(void **state)
{
    CFG_FIELDS(ASSG);
    assg_ctrl_cfg_t a, b;
    double v;
    size_t n = 0u;
    (void)state;
    assert_int_equal(ecu_params_defaults(&base), ECU_OK);
#define PG q.assg
#define MAP(pg, c) ecu_ctl_assg_cfg((pg), 1000u, (c))
    q = base;
    assert_int_equal(MAP(&PG, &a), ECU_OK);
    CTL_SCHEMA_FW_ASSG(BUMP)
    CTL_SCHEMA_FW2_ASSG(BUMP) /* adapt.law, adapt.sigma_*: ids after all others' (fw_block 2) */
#undef PG
#undef MAP
    assert_int_equal(n + 1u, fs.nf); /* and sgp.pred_weight, which has no firmware id (the SIL's test) */
}

/* the four controllers beyond the paper (issue 20): the same check, page by page */
static void test_the_pid_ff_page_should_set_the_schemas_cfg_fields(void **state)
{
    CFG_FIELDS(PID_FF);
    assg_pid_ff_cfg_t a, b;
    double v;
    size_t n = 0u;
    (void)state;
    assert_int_equal(ecu_params_defaults(&base), ECU_OK);
#define PG q.pid_ff
#define MAP(pg, c) ecu_ctl_pid_ff_cfg((pg), 1000u, (c))
    q = base;
    assert_int_equal(MAP(&PG, &a), ECU_OK);
    CTL_SCHEMA_FW_PID_FF(BUMP)
    CTL_SCHEMA_FW2_PID_FF(BUMP)
#undef PG
#undef MAP
    assert_int_equal(n, fs.nf);
}

static void test_the_assg_ff_page_should_set_the_schemas_cfg_fields(void **state)
{
    CFG_FIELDS(ASSG_FF);
    assg_ff_cfg_t a, b;
    double v;
    size_t n = 0u;
    (void)state;
    assert_int_equal(ecu_params_defaults(&base), ECU_OK);
#define PG q.assg_ff
#define MAP(pg, c) ecu_ctl_assg_ff_cfg((pg), 1000u, (c))
    q = base;
    assert_int_equal(MAP(&PG, &a), ECU_OK);
    CTL_SCHEMA_FW_ASSG_FF(BUMP)
    CTL_SCHEMA_FW2_ASSG_FF(BUMP)
#undef PG
#undef MAP
    assert_int_equal(n + 1u, fs.nf); /* and sgp.pred_weight, which has no firmware id */
}

static void test_the_adrc_page_should_set_the_schemas_cfg_fields(void **state)
{
    CFG_FIELDS(ADRC);
    assg_adrc_cfg_t a, b;
    double v;
    size_t n = 0u;
    (void)state;
    assert_int_equal(ecu_params_defaults(&base), ECU_OK);
#define PG q.adrc
#define MAP(pg, c) ecu_ctl_adrc_cfg((pg), 1000u, (c))
    q = base;
    assert_int_equal(MAP(&PG, &a), ECU_OK);
    CTL_SCHEMA_FW_ADRC(BUMP)
    CTL_SCHEMA_FW2_ADRC(BUMP)
#undef PG
#undef MAP
    assert_int_equal(n, fs.nf);
}

static void test_the_smithpid_page_should_set_the_schemas_cfg_fields(void **state)
{
    CFG_FIELDS(SMITHPID);
    assg_smithpid_cfg_t a, b;
    double v;
    size_t n = 0u;
    (void)state;
    assert_int_equal(ecu_params_defaults(&base), ECU_OK);
#define PG q.smithpid
#define MAP(pg, c) ecu_ctl_smithpid_cfg((pg), 1000u, (c))
    q = base;
    assert_int_equal(MAP(&PG, &a), ECU_OK);
    CTL_SCHEMA_FW_SMITHPID(BUMP)
    CTL_SCHEMA_FW2_SMITHPID(BUMP)
#undef PG
#undef MAP
    assert_int_equal(n, fs.nf);
}

/* ---- the SIL's reader maps through the same fields ----------------------------------- */
typedef int (*sil_map_fn)(const sil_ctl_params_t *p, uint32_t dt_us, void *cfg, char *err, size_t errlen);

static int map_pid(const sil_ctl_params_t *p, uint32_t dt, void *c, char *e, size_t n)
{
    return sil_ctl_params_to_pid(p, dt, (assg_pid_cfg_t *)c, e, n);
}
static int map_fpid(const sil_ctl_params_t *p, uint32_t dt, void *c, char *e, size_t n)
{
    return sil_ctl_params_to_fpid(p, dt, (assg_fpid_cfg_t *)c, e, n);
}
static int map_smcpid(const sil_ctl_params_t *p, uint32_t dt, void *c, char *e, size_t n)
{
    return sil_ctl_params_to_smcpid(p, dt, (assg_smcpid_cfg_t *)c, e, n);
}
static int map_assg(const sil_ctl_params_t *p, uint32_t dt, void *c, char *e, size_t n)
{
    return sil_ctl_params_to_assg(p, dt, (assg_ctrl_cfg_t *)c, e, n);
}

/* the value the cfg field holds for x */
static double held(uint8_t type, double x)
{
    assg_sat_t sat = 0;
    if (type == ECU_PT_REAL) {
        return assg_to_double(assg_from_double(x, &sat));
    }
    if (type == ECU_PT_COEF) {
        return assg_c_to_double(assg_c_from_double(x, &sat));
    }
    return x;
}

static union {
    assg_pid_cfg_t pid;
    assg_fpid_cfg_t fpid;
    assg_smcpid_cfg_t smcpid;
    assg_ctrl_cfg_t assg;
} ca, cb;

/* every parameter of the controller, nudged by --set (up, else down: a cross-field rule may
 * refuse one direction), changes only its schema fields, to the value */
static void sil_check(sil_ctl_kind_t kind, const char *file, const cfg_fields_t *fs, sil_map_fn map, size_t size)
{
    static sil_ctl_params_t p0, p;
    char err[256];
    size_t i;
    assert_int_equal(sil_ctl_params_load(file, kind, &p0, err, sizeof err), 0);
    assert_int_equal(map(&p0, 1000u, &ca, err, sizeof err), 0);
    for (i = 0; i < fs->nf; i++) {
        static char set[SIL_P_COUNT][2][96];
        int k, done = 0, j, id = -1;
        for (j = 0; j < (int)SIL_P_COUNT; j++) {
            static const char *const ids[] = {
#define SIL_X_IDNAME(id, sec, key, lo, hi, users, type) #id,
                CTL_SCHEMA_PARAMS(SIL_X_IDNAME)
#undef SIL_X_IDNAME
            };
            if (strcmp(ids[j], fs->f[i].id) == 0) {
                id = j;
            }
        }
        assert_true(id >= 0);
        for (k = 0; k < 2 && !done; k++) {
            const double x0 = p0.v[id];
            double x = (fs->f[i].type == ECU_PT_U32) ? x0 + (k == 0 ? 1.0 : -1.0)
                       : (x0 == 0.0)                ? (k == 0 ? 1e-3 : -1e-3)
                                                    : x0 * (k == 0 ? 1.01 : 0.99);
            const char *sec = NULL, *key = NULL;
#define SIL_X_SECKEY(pid, s_, k_, lo, hi, users, type) \
    if (j == SIL_P_##pid) {                             \
        sec = s_;                                       \
        key = k_;                                       \
    }
            for (j = 0; j < (int)SIL_P_COUNT; j++) {
                if (j == id) {
                    CTL_SCHEMA_PARAMS(SIL_X_SECKEY)
                }
            }
#undef SIL_X_SECKEY
            p = p0;
            (void)snprintf(set[id][k], sizeof set[id][k], "%s.%s=%.17g", sec, key, x);
            if (sil_ctl_params_set(&p, set[id][k], err, sizeof err) != 0 || map(&p, 1000u, &cb, err, sizeof err) != 0) {
                continue;
            }
            check_one(fs->f[i].id, &ca, &cb, size, fs, held(fs->f[i].type, x));
            done = 1;
        }
        if (!done) {
            fail_msg("%s: neither nudge of %s was accepted: %s", file, fs->f[i].id, err);
        }
    }
}

static void test_the_sils_reader_should_set_the_schemas_cfg_fields(void **state)
{
    (void)state;
    {
        CFG_FIELDS(PID);
        sil_check(SIL_CTL_PID, "params/ctl_pid.ini", &fs, map_pid, sizeof(assg_pid_cfg_t));
    }
    {
        CFG_FIELDS(FPID);
        sil_check(SIL_CTL_FPID, "params/ctl_fpid.ini", &fs, map_fpid, sizeof(assg_fpid_cfg_t));
    }
    {
        CFG_FIELDS(SMCPID);
        sil_check(SIL_CTL_SMCPID, "params/ctl_smcpid.ini", &fs, map_smcpid, sizeof(assg_smcpid_cfg_t));
    }
    {
        CFG_FIELDS(ASSG);
        sil_check(SIL_CTL_ASSG, "params/ctl_assg.ini", &fs, map_assg, sizeof(assg_ctrl_cfg_t));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_each_schema_parameter_should_have_its_descriptor_with_the_schemas_type_and_range),
        cmocka_unit_test(test_the_output_checks_command_limit_should_be_the_schemas_u_max_range),
        cmocka_unit_test(test_the_pid_page_should_set_the_schemas_cfg_fields),
        cmocka_unit_test(test_the_fpid_page_should_set_the_schemas_cfg_fields),
        cmocka_unit_test(test_the_smcpid_page_should_set_the_schemas_cfg_fields),
        cmocka_unit_test(test_the_assg_page_should_set_the_schemas_cfg_fields),
        cmocka_unit_test(test_the_pid_ff_page_should_set_the_schemas_cfg_fields),
        cmocka_unit_test(test_the_assg_ff_page_should_set_the_schemas_cfg_fields),
        cmocka_unit_test(test_the_adrc_page_should_set_the_schemas_cfg_fields),
        cmocka_unit_test(test_the_smithpid_page_should_set_the_schemas_cfg_fields),
        cmocka_unit_test(test_the_sils_reader_should_set_the_schemas_cfg_fields),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
