/*
 * The compiled-in defaults are the SIL's parameter files: the library
 * configurations the firmware builds from its defaults equal, byte for byte,
 * those the SIL builds from params/ctl_<controller>.ini (host_sim/sil/ctl_params.c),
 * and the reference generator's stroke is the plant's (params/eha_default.ini).
 * Run from the repository root (make test-firmware does).
 */
#include "fw_mock.h"

#include <stdlib.h>
#include <string.h>

#include "ctl_params.h"
#include "sim/ini_lines.h"

static ecu_params_t pset;

static void load(sil_ctl_kind_t kind, const char *path, sil_ctl_params_t *cp)
{
    char err[256];
    int rc = sil_ctl_params_load(path, kind, cp, err, sizeof err);
    if (rc != 0) {
        print_error("%s\n", err);
    }
    assert_int_equal(rc, 0);
}

static void test_the_pid_defaults_should_equal_params_ctl_pid_ini(void **state)
{
    sil_ctl_params_t cp;
    assg_pid_cfg_t sil, fw;
    char err[256];
    (void)state;
    load(SIL_CTL_PID, "params/ctl_pid.ini", &cp);
    assert_int_equal(sil_ctl_params_to_pid(&cp, 1000u, &sil, err, sizeof err), 0);
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    assert_int_equal(ecu_ctl_pid_cfg(&pset.pid, pset.task.period_us, &fw), ECU_OK);
    assert_memory_equal(&sil, &fw, sizeof sil);
}

static void test_the_fpid_defaults_should_equal_params_ctl_fpid_ini(void **state)
{
    sil_ctl_params_t cp;
    assg_fpid_cfg_t sil, fw;
    char err[256];
    (void)state;
    load(SIL_CTL_FPID, "params/ctl_fpid.ini", &cp);
    assert_int_equal(sil_ctl_params_to_fpid(&cp, 1000u, &sil, err, sizeof err), 0);
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    assert_int_equal(ecu_ctl_fpid_cfg(&pset.fpid, pset.task.period_us, &fw), ECU_OK);
    assert_memory_equal(&sil, &fw, sizeof sil);
}

static void test_the_smcpid_defaults_should_equal_params_ctl_smcpid_ini(void **state)
{
    sil_ctl_params_t cp;
    assg_smcpid_cfg_t sil, fw;
    char err[256];
    (void)state;
    load(SIL_CTL_SMCPID, "params/ctl_smcpid.ini", &cp);
    assert_int_equal(sil_ctl_params_to_smcpid(&cp, 1000u, &sil, err, sizeof err), 0);
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    assert_int_equal(ecu_ctl_smcpid_cfg(&pset.smcpid, pset.task.period_us, &fw), ECU_OK);
    assert_memory_equal(&sil, &fw, sizeof sil);
}

static void test_the_assg_defaults_should_equal_params_ctl_assg_ini(void **state)
{
    sil_ctl_params_t cp;
    assg_ctrl_cfg_t sil, fw;
    char err[256];
    (void)state;
    load(SIL_CTL_ASSG, "params/ctl_assg.ini", &cp);
    assert_int_equal(sil_ctl_params_to_assg(&cp, 1000u, &sil, err, sizeof err), 0);
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    assert_int_equal(ecu_ctl_assg_cfg(&pset.assg, pset.task.period_us, &fw), ECU_OK);
    assert_memory_equal(&sil, &fw, sizeof sil);
}

/* [cylinder] stroke_m of the plant's parameter file, read with the project's INI reader */
static int stroke_handler(void *user, const char *section, const char *name, const char *value, int line)
{
    (void)line;
    if (strcmp(section, "cylinder") == 0 && strcmp(name, "stroke_m") == 0) {
        *(double *)user = strtod(value, NULL);
    }
    return 1;
}

static void test_the_reference_stroke_should_be_the_plants(void **state)
{
    double stroke_m = -1.0;
    (void)state;
    assert_int_equal(eha_ini_parse("params/eha_default.ini", stroke_handler, &stroke_m, NULL, NULL, 0), EHA_INI_OK);
    assert_true(stroke_m == 0.5);                         /* Table 3, HJ020: length of stroke 0.5 m */
    assert_true(ECU_STROKE_MM == stroke_m * 1000.0);
    assert_true(ECU_REF_MARGIN_MM > 0.0 && 2.0 * ECU_REF_MARGIN_MM < ECU_STROKE_MM);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_pid_defaults_should_equal_params_ctl_pid_ini),
        cmocka_unit_test(test_the_fpid_defaults_should_equal_params_ctl_fpid_ini),
        cmocka_unit_test(test_the_smcpid_defaults_should_equal_params_ctl_smcpid_ini),
        cmocka_unit_test(test_the_assg_defaults_should_equal_params_ctl_assg_ini),
        cmocka_unit_test(test_the_reference_stroke_should_be_the_plants),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
