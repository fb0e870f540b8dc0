/*
 * Tests of the plant parameter INI loader (host_sim/src/eha_params_ini.c):
 * the default file equals eha_params_default() exactly, and every kind of bad
 * file is rejected with a message naming file:line and the key.
 */
#define _POSIX_C_SOURCE 200809L /* mkstemp, fdopen */

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sim/eha_params_ini.h"
#include "sim/eha_plant.h"

/* The tests run from the repository root (make); allow running from build dirs too. */
static const char *default_ini(void)
{
    static const char *const candidates[] = { "params/eha_default.ini", "../params/eha_default.ini",
                                              "../../params/eha_default.ini",
                                              "../../../params/eha_default.ini" };
    size_t i;
    for (i = 0; i < sizeof(candidates) / sizeof(candidates[0]); ++i) {
        FILE *f = fopen(candidates[i], "r");
        if (f != NULL) {
            fclose(f);
            return candidates[i];
        }
    }
    fail_msg("params/eha_default.ini not found (run from the repository root)");
    return NULL;
}

/* Read the default file into memory. */
static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    long n;
    char *buf;
    assert_non_null(f);
    assert_int_equal(fseek(f, 0, SEEK_END), 0);
    n = ftell(f);
    assert_true(n > 0);
    rewind(f);
    buf = (char *)malloc((size_t)n + 1u);
    assert_non_null(buf);
    assert_int_equal(fread(buf, 1, (size_t)n, f), (size_t)n);
    buf[n] = '\0';
    fclose(f);
    return buf;
}

/* Write text to a fresh temporary file; returns its path (static buffer per call site). */
static void write_temp(char path[64], const char *text)
{
    int fd;
    FILE *f;
    strcpy(path, "/tmp/eha_params_test_XXXXXX");
    fd = mkstemp(path);
    assert_true(fd >= 0);
    f = fdopen(fd, "w");
    assert_non_null(f);
    assert_true(fputs(text, f) >= 0);
    assert_int_equal(fclose(f), 0);
}

static int line_is_key(const char *line, const char *key)
{
    const size_t klen = strlen(key);
    const char c = line[klen];
    return strncmp(line, key, klen) == 0 &&
           (c == ' ' || c == '=' || c == '\n' || c == '\r' || c == '\0');
}

/* `src` with its first line that starts with `key` replaced by `repl` (or
 * removed when repl is NULL); the caller frees the result. */
static char *patch_text(const char *src, const char *key, const char *repl)
{
    size_t cap = strlen(src) + (repl ? strlen(repl) : 0u) + 2u;
    char *out = (char *)calloc(cap, 1u);
    const char *line = src;
    int done = 0;
    assert_non_null(out);
    while (*line != '\0') {
        const char *nl = strchr(line, '\n');
        size_t len = nl ? (size_t)(nl - line) + 1u : strlen(line);
        if (!done && line_is_key(line, key)) {
            if (repl != NULL) {
                strcat(out, repl);
                strcat(out, "\n");
            }
            done = 1;
        } else {
            strncat(out, line, len);
        }
        line += len;
    }
    assert_true(done);
    return out;
}

/* The default file, patched. */
static char *patched(const char *key, const char *repl)
{
    char *src = slurp(default_ini());
    char *out = patch_text(src, key, repl);
    free(src);
    return out;
}

/* Line number (1-based) of the first line starting with `key` in the default file. */
static int line_of(const char *key)
{
    char *src = slurp(default_ini());
    char *line = src;
    int n = 1, found = 0;
    while (*line != '\0') {
        char *nl = strchr(line, '\n');
        if (line_is_key(line, key)) {
            found = n;
            break;
        }
        if (nl == NULL) {
            break;
        }
        line = nl + 1;
        ++n;
    }
    free(src);
    assert_true(found > 0);
    return found;
}

/* Load `text` from a temp file; expect failure `status` and a message that
 * names "<file>:<line>" and contains `needle`. */
static void expect_error(const char *text, int status, int line, const char *needle)
{
    char path[64], err[512], where[96];
    eha_params_t p, before;
    int rc;
    write_temp(path, text);
    memset(&p, 0x5a, sizeof(p));
    before = p;
    rc = eha_params_load_ini(path, &p, err, sizeof(err));
    print_message("  -> %s\n", err);
    assert_int_equal(rc, status);
    assert_true(rc != 0);
    assert_memory_equal(&p, &before, sizeof(p)); /* untouched on error */
    if (line > 0) {
        snprintf(where, sizeof(where), "%s:%d:", path, line);
    } else {
        snprintf(where, sizeof(where), "%s:", path);
    }
    assert_non_null(strstr(err, where));
    assert_non_null(strstr(err, needle));
    unlink(path);
}

/* ------------------------------------------------------------------------- */

static void test_default_ini_should_equal_the_built_in_defaults(void **state)
{
    eha_params_t file, code;
    char err[512];
    eha_plant_t pl;
    (void)state;
    memset(&file, 0, sizeof(file));
    memset(&code, 0, sizeof(code));
    assert_int_equal(eha_params_load_ini(default_ini(), &file, err, sizeof(err)), EHA_OK);
    assert_int_equal(eha_params_default(&code), EHA_OK);
    /* bit-exact, field by field (both sides multiply the printed number by the same constant) */
    assert_memory_equal(&file, &code, sizeof(file));
    assert_int_equal(eha_plant_init(&pl, &file, 0.25), EHA_OK);
}

static void test_set_should_convert_units_and_check_domains(void **state)
{
    eha_params_t p;
    char err[256];
    (void)state;
    eha_params_default(&p);
    assert_int_equal(eha_params_set(&p, "valves", "check_crack_bar", "2", err, sizeof(err)), EHA_OK);
    assert_true(p.check_crack_pa == 2.0e5);
    assert_int_equal(eha_params_set(&p, "valves", "relief_gradient_lpm_per_bar", "60", err,
                                    sizeof(err)), EHA_OK);
    assert_true(fabs(p.relief_gradient_m3_per_s_pa - 1e-8) < 1e-20);
    assert_int_equal(eha_params_set(&p, "pump", "displacement_cc_per_rev", "6.283185307179586",
                                    err, sizeof(err)), EHA_OK);
    assert_true(fabs(p.pump_displacement_m3_per_rad - 1e-6) < 1e-18);
    assert_int_equal(eha_params_set(&p, "motor", "speed_limit_rpm", "60", err, sizeof(err)), EHA_OK);
    assert_true(fabs(p.motor_speed_limit_rad_s - 2.0 * EHA_PI) < 1e-12);
    assert_int_equal(eha_params_set(&p, "mechanics", "endstop_stiffness_n_per_mm", "3", err,
                                    sizeof(err)), EHA_OK);
    assert_true(p.endstop_stiffness_n_per_m == 3000.0);
    assert_int_equal(eha_params_set(&p, "valves", "valve_set", "literal", err, sizeof(err)), EHA_OK);
    assert_int_equal(p.valve_set, EHA_VALVES_LITERAL);

    assert_int_equal(eha_params_set(&p, "valves", "valve_set", "shuttle", err, sizeof(err)),
                     EHA_ERR_NONFINITE);
    assert_non_null(strstr(err, "valve_set"));
    assert_int_equal(eha_params_set(&p, "mechanics", "mass_kg", "-3", err, sizeof(err)), EHA_ERR_RANGE);
    assert_non_null(strstr(err, "[mechanics] mass_kg"));
    assert_int_equal(eha_params_set(&p, "mechanics", "mass_kg", "10 kg", err, sizeof(err)),
                     EHA_ERR_NONFINITE);
    assert_int_equal(eha_params_set(&p, "mechanics", "mass_kg", "nan", err, sizeof(err)),
                     EHA_ERR_NONFINITE);
    assert_int_equal(eha_params_set(&p, "mechanics", "mass_kg", "1e999", err, sizeof(err)),
                     EHA_ERR_NONFINITE);
    assert_int_equal(eha_params_set(&p, "mechanics", "mass_kg", "", err, sizeof(err)),
                     EHA_ERR_NONFINITE);
    assert_int_equal(eha_params_set(&p, "mechanics", "masss_kg", "1", err, sizeof(err)), EHA_ERR_ARG);
    assert_non_null(strstr(err, "masss_kg"));
    assert_int_equal(eha_params_set(&p, "mechanicz", "mass_kg", "1", err, sizeof(err)), EHA_ERR_ARG);
    assert_int_equal(eha_params_set(&p, "fluid", "free_air_fraction_ratio", "0.5", err, sizeof(err)),
                     EHA_ERR_RANGE);
    assert_int_equal(eha_params_set(NULL, "fluid", "bulk_modulus_pa", "1", err, sizeof(err)),
                     EHA_ERR_NULL);
    assert_true(p.mass_kg == 10.0); /* unchanged by the failures */
}

static void test_check_msg_should_name_the_ini_key(void **state)
{
    eha_params_t p;
    char err[256];
    const char *sec, *key;
    (void)state;
    eha_params_default(&p);
    p.relief_crack_pa = 1.0e5;
    assert_int_equal(eha_params_check_msg(&p, err, sizeof(err)), EHA_ERR_CONFIG);
    assert_non_null(strstr(err, "[valves] relief_crack_bar"));
    assert_int_equal(eha_params_key_of(EHA_P_MASS, &sec, &key), EHA_OK);
    assert_string_equal(sec, "mechanics");
    assert_string_equal(key, "mass_kg");
    assert_int_equal(eha_params_key_of(EHA_P_COUNT, &sec, &key), EHA_ERR_ARG);
}

static void test_load_should_reject_bad_files_with_file_line_and_key(void **state)
{
    char *t;
    (void)state;

    t = patched("mass_kg", "masss_kg = 10");
    expect_error(t, EHA_ERR_ARG, line_of("mass_kg"), "[mechanics] masss_kg: unknown key");
    free(t);

    t = patched("mass_kg", "mass_kg = ten");
    expect_error(t, EHA_ERR_NONFINITE, line_of("mass_kg"), "[mechanics] mass_kg");
    free(t);

    t = patched("bulk_modulus_pa", "bulk_modulus_pa = inf");
    expect_error(t, EHA_ERR_NONFINITE, line_of("bulk_modulus_pa"), "[fluid] bulk_modulus_pa");
    free(t);

    t = patched("bulk_modulus_pa", "bulk_modulus_pa = 1e400");
    expect_error(t, EHA_ERR_NONFINITE, line_of("bulk_modulus_pa"), "[fluid] bulk_modulus_pa");
    free(t);

    t = patched("mass_kg", "mass_kg = -10");
    expect_error(t, EHA_ERR_RANGE, line_of("mass_kg"), "[mechanics] mass_kg: must be > 0");
    free(t);

    t = patched("dead_volume_head_m3", "dead_volume_head_m3 = 0");
    expect_error(t, EHA_ERR_RANGE, line_of("dead_volume_head_m3"), "[cylinder] dead_volume_head_m3");
    free(t);

    /* cross-parameter rule: reported at the relief key's line */
    t = patched("relief_crack_bar", "relief_crack_bar = 1");
    expect_error(t, EHA_ERR_CONFIG, line_of("relief_crack_bar"),
                 "[valves] relief_crack_bar: must be greater than the check crack pressure");
    free(t);

    t = patched("rod_diameter_m", "rod_diameter_m = 0.03");
    expect_error(t, EHA_ERR_CONFIG, line_of("rod_diameter_m"), "[cylinder] rod_diameter_m");
    free(t);

    t = patched("dead_volume_rod_m3", "dead_volume_rod_m3 = 1e-5");
    expect_error(t, EHA_ERR_CONFIG, line_of("dead_volume_rod_m3"), "end-stop overtravel");
    free(t);

    /* missing key: named with the line of its section's last key */
    t = patched("stribeck_velocity_m_per_s", NULL);
    expect_error(t, EHA_ERR_ARG, 0, "[mechanics] stribeck_velocity_m_per_s: missing");
    free(t);

    /* missing section */
    t = patched("[solver]", NULL);
    {
        char *u = t;
        t = patch_text(u, "substep_max_s", NULL);
        free(u);
    }
    expect_error(t, EHA_ERR_ARG, 0, "[solver] substep_max_s: missing (no section [solver])");
    free(t);

    t = patched("[motor]", "[motors]");
    expect_error(t, EHA_ERR_ARG, line_of("time_constant_s"), "[motors] time_constant_s: unknown section");
    free(t);

    t = patched("mass_kg", "mass_kg = 10\nmass_kg = 11");
    expect_error(t, EHA_ERR_ARG, line_of("mass_kg") + 1, "[mechanics] mass_kg: repeated key (first at line");
    free(t);

    /* a section given twice (docs/plant_reference.md: refused; libinih took it) */
    t = patched("[motor]", "[motor]\ntime_constant_s = 0.01\n[cylinder]");
    expect_error(t, EHA_ERR_ARG, line_of("[motor]") + 2, "[cylinder]: repeated section header (first at line");
    free(t);

    /* hex and 'key: value' (libinih took both) */
    t = patched("mass_kg", "mass_kg = 0x14");
    expect_error(t, EHA_ERR_NONFINITE, line_of("mass_kg"), "[mechanics] mass_kg: '0x14' is not a decimal number");
    free(t);
    t = patched("mass_kg", "mass_kg: 20");
    expect_error(t, EHA_ERR_ARG, line_of("mass_kg"), "'mass_kg: 20': expected 'key = value'");
    free(t);

    t = patched("valve_set", "valve_set = shuttle");
    expect_error(t, EHA_ERR_NONFINITE, line_of("valve_set"), "[valves] valve_set");
    free(t);

    t = patched("mass_kg", "this line has no equals sign");
    expect_error(t, EHA_ERR_ARG, line_of("mass_kg"), "expected 'key = value'");
    free(t);

    /* a key before any section header */
    {
        char *src = slurp(default_ini());
        char *u = (char *)malloc(strlen(src) + 32u);
        assert_non_null(u);
        strcpy(u, "mass_kg = 10\n");
        strcat(u, src);
        expect_error(u, EHA_ERR_ARG, 1, "a key before the first [section]");
        free(u);
        free(src);
    }
}

static void test_load_should_report_unreadable_files(void **state)
{
    char err[256];
    eha_params_t p;
    (void)state;
    assert_int_equal(eha_params_load_ini("/nonexistent/dir/x.ini", &p, err, sizeof(err)), EHA_ERR_ARG);
    assert_non_null(strstr(err, "/nonexistent/dir/x.ini: cannot open"));
    assert_int_equal(eha_params_load_ini(NULL, &p, err, sizeof(err)), EHA_ERR_NULL);
    assert_int_equal(eha_params_load_ini(default_ini(), NULL, err, sizeof(err)), EHA_ERR_NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_ini_should_equal_the_built_in_defaults),
        cmocka_unit_test(test_set_should_convert_units_and_check_domains),
        cmocka_unit_test(test_check_msg_should_name_the_ini_key),
        cmocka_unit_test(test_load_should_reject_bad_files_with_file_line_and_key),
        cmocka_unit_test(test_load_should_report_unreadable_files),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
