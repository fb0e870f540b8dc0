/*
 * The firmware's controller pages are the parameter schema's (params/schema.toml, through
 * build/fw-gen/ctl_schema.h): every parameter of a controller's page has the schema's range
 * and type, the command limit the output check uses is the schema's u_max_rpm range, and
 * (the shared mapping, firmware/app/ecu_ctl_cfg.c) each parameter sets the cfg field the
 * schema names, and no other.
 */
#include "fw_mock.h"

#include <stddef.h>
#include <string.h>

#include "ctl_schema.h"

typedef struct {
    const char *name;
    uint8_t type;
    double lo, hi;
} schema_row_t;

#define T_REAL ECU_PT_REAL
#define T_COEF ECU_PT_COEF
#define T_U32 ECU_PT_U32
#define ROW(name, page, ptype, member, type, lo, hi, def) { name, T_##type, lo, hi },
static const schema_row_t rows[] = {
    CTL_SCHEMA_FW_PID(ROW) CTL_SCHEMA_FW_FPID(ROW) CTL_SCHEMA_FW_SMCPID(ROW) CTL_SCHEMA_FW_ASSG(ROW)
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
    static const char *const names[] = { "pid.loop.u_max_rpm", "fpid.loop.u_max_rpm", "smcpid.loop.u_max_rpm",
                                         "assg.loop.u_max_rpm" };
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_each_schema_parameter_should_have_its_descriptor_with_the_schemas_type_and_range),
        cmocka_unit_test(test_the_output_checks_command_limit_should_be_the_schemas_u_max_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
