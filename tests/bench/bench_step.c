/*
 * Cost of one controller step.  `bench_step CONTROLLER STEPS` runs STEPS
 * steps of a closed-loop-like signal (so branches are representative) and
 * prints the instance size; the benchmark script runs it under callgrind
 * with two step counts and takes the difference, so set-up cost cancels.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "assg/assg.h"
#include "assg_test_cfg.h"

static assg_loop_cfg_t loop_cfg(void)
{
    assg_loop_cfg_t l;
    memset(&l, 0, sizeof l);
    l.dt_us = 1000u;
    l.u_min = ASSG_R(-300.0);
    l.u_max = ASSG_R(300.0);
    l.y_min = ASSG_R(-20.0);
    l.y_max = ASSG_R(520.0);
    l.d_tau = ASSG_R(0.002);
    l.d_ref_weight = ASSG_R(1.0);
    return l;
}

static assg_smcpid_cfg_t smc_cfg(void)
{
    assg_smcpid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.loop = loop_cfg();
    c.kp = ASSG_R(10.0);
    c.ki = ASSG_R(5.0);
    c.kd = ASSG_R(0.05);
    c.c1 = ASSG_R(20.0);
    c.c0 = ASSG_R(100.0);
    c.k_max = ASSG_R(4.0);
    c.beta = ASSG_R(5.0);
    c.integ_limit = ASSG_R(20.0);
    return c;
}

/* the tests' ASSG (tests/support/assg_test_cfg.c) on the bench's loop and SMC-PID, whose gains lie
 * inside its adaptation bounds; the predictor's derivative filter follows the loop's */
static assg_ctrl_cfg_t assg_cfg(void)
{
    assg_ctrl_cfg_t c = assg_test_ctrl_cfg();
    c.aspid.smc = smc_cfg();
    c.sgp.de_tau = c.aspid.smc.loop.d_tau;
    return c;
}

int main(int argc, char **argv)
{
    const char *which;
    long steps, k;
    assg_real_t u = ASSG_R(0.0);
    double y = 250.0, acc = 0.0;
    int st = ASSG_OK;
    union {
        assg_pid_t pid;
        assg_fpid_t fpid;
        assg_smcpid_t smc;
        assg_aspid_t aspid;
        assg_ctrl_t assg;
    } inst;
    size_t size;
    if (argc != 3) {
        fprintf(stderr, "usage: %s pid|fpid|smcpid|aspid|assg STEPS\n", argv[0]);
        return 2;
    }
    which = argv[1];
    steps = strtol(argv[2], NULL, 10);
    if (strcmp(which, "pid") == 0) {
        assg_pid_cfg_t c;
        memset(&c, 0, sizeof c);
        c.loop = loop_cfg();
        c.kp = ASSG_R(10.0);
        c.ki = ASSG_R(5.0);
        c.kd = ASSG_R(0.05);
        c.i_min = ASSG_R(-100.0);
        c.i_max = ASSG_R(100.0);
        st = assg_pid_init(&inst.pid, &c);
        size = sizeof inst.pid;
    } else if (strcmp(which, "fpid") == 0) {
        assg_fpid_cfg_t c;
        memset(&c, 0, sizeof c);
        c.pid.loop = loop_cfg();
        c.pid.kp = ASSG_R(10.0);
        c.pid.ki = ASSG_R(5.0);
        c.pid.kd = ASSG_R(0.05);
        c.pid.i_min = ASSG_R(-100.0);
        c.pid.i_max = ASSG_R(100.0);
        c.e_scale = ASSG_R(2.0);
        c.de_scale = ASSG_R(50.0);
        c.dkp_max = ASSG_R(3.0);
        c.dki_max = ASSG_R(1.5);
        c.dkd_max = ASSG_R(0.03);
        st = assg_fpid_init(&inst.fpid, &c);
        size = sizeof inst.fpid;
    } else if (strcmp(which, "smcpid") == 0) {
        assg_smcpid_cfg_t c = smc_cfg();
        st = assg_smcpid_init(&inst.smc, &c);
        size = sizeof inst.smc;
    } else if (strcmp(which, "aspid") == 0) {
        assg_aspid_cfg_t c = assg_cfg().aspid;
        st = assg_aspid_init(&inst.aspid, &c);
        size = sizeof inst.aspid;
    } else if (strcmp(which, "assg") == 0) {
        assg_ctrl_cfg_t c = assg_cfg();
        st = assg_ctrl_init(&inst.assg, &c);
        size = sizeof inst.assg;
    } else {
        fprintf(stderr, "unknown controller '%s'\n", which);
        return 2;
    }
    if (st != ASSG_OK) {
        fprintf(stderr, "init failed: %s\n", assg_status_str(st));
        return 1;
    }
    for (k = 0; k < steps; k++) {
        /* a reference sinusoid and a crude first-order plant with a little noise */
        const double r = 250.0 + 100.0 * sin(2.0 * 3.141592653589793 * 0.5 * (double)k * 1e-3);
        const double noise = 0.002 * (double)((k * 7919) % 101 - 50) / 50.0;
        assg_real_t rr = assg_from_float((float)r, &(assg_sat_t){0});
        assg_real_t yy = assg_from_float((float)(y + noise), &(assg_sat_t){0});
        if (which[0] == 'p') {
            st = assg_pid_step(&inst.pid, rr, yy, &u, NULL);
        } else if (which[0] == 'f') {
            st = assg_fpid_step(&inst.fpid, rr, yy, &u, NULL);
        } else if (which[0] == 's') {
            st = assg_smcpid_step(&inst.smc, rr, yy, &u, NULL);
        } else if (which[1] == 's' && which[2] == 'p') {
            st = assg_aspid_step(&inst.aspid, rr, yy, &u, NULL);
        } else {
            st = assg_ctrl_step(&inst.assg, rr, yy, &u, NULL);
        }
        if (st != ASSG_OK) {
            fprintf(stderr, "step %ld failed: %s\n", k, assg_status_str(st));
            return 1;
        }
        y += 0.05 * (double)assg_to_float(u) * 1e-3 * 20.0;
        acc += (double)assg_to_float(u);
    }
    printf("{\"controller\": \"%s\", \"build\": \"%s\", \"sizeof\": %lu, \"steps\": %ld, \"checksum\": %.6g}\n",
           which, ASSG_FIXED ? "fixed" : "float", (unsigned long)size, steps, acc);
    return 0;
}
