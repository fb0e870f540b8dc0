/*
 * The build-neutral interface between the controller fuzz targets (fuzz_ctl.c)
 * and the adapter of one number build (fuzz_ctl_api.c).  Everything crosses it
 * as double, so the fixed build's target can drive a float shadow of the same
 * controller (the float build's adapter and library with every global symbol
 * renamed to f32_*, mk/can.mk) and compare the two.
 */
#ifndef FUZZ_CTL_H
#define FUZZ_CTL_H

#include <stdint.h>

/* the controllers (macros: the targets select theirs with the preprocessor) */
#define FZ_PID 0
#define FZ_FPID 1
#define FZ_SMCPID 2
#define FZ_ASPID 3
#define FZ_ASSG 4
#define FZ_ADRC 5
#define FZ_SMITHPID 6
#define FZ_PID_FF 7   /* PID + feedforward: the PID's fields and k_v, k_a, rd_max, rdd_max */
#define FZ_ASSG_FF 8  /* ASSG + feedforward */

/* a configuration of any of the nine controllers (the fields a controller does not have are ignored) */
typedef struct {
    uint32_t dt_us;
    double u_min, u_max, y_min, y_max, d_tau, w;
    double kp, ki, kd, i_min, i_max;                 /* PID, FPID (nominal), SMCPID, ASPID (nominal) */
    double e_scale, de_scale, dk[3];                 /* FPID */
    double c1, c0, k_max, beta, ilim;                /* SMCPID, ASPID */
    double eta[3], kmin[3], kmax[3], s_dead, leak;   /* ASPID */
    unsigned law;                                    /* ASPID: 0 eq. 21, 1 sigma-modification */
    double sigma[3];                                 /* ASPID, law 1 */
    uint8_t n1, n2;                                  /* ASSG: the GM windows */
    double level1, level2, delta_min, delta_max, delta_init, k_sg, comp_limit, preview, pred_weight;
    double sgp_e_scale, sgp_de_scale, r_scale, dr_scale, de_tau;
    double omega_o, omega_c, b0;                     /* ADRC (its rd, rdd: the adapter derives them from r) */
    double kv, tau_m, t_f;                           /* SMITHPID (and the PID fields above) */
    uint32_t delay;
    double rd_max, rdd_max;                          /* ADRC, PID_FF, ASSG_FF: the bounds of r', r'' */
    double k_v, k_a;                                 /* PID_FF, ASSG_FF: the feedforward (its r', r'' are the
                                                        adapter's differences of r: fuzz_ctl_api.c) */
} fz_cfg_t;

/* what one step gave */
typedef struct {
    int status;
    double u;
    int sat_dir;          /* the loop's saturation memory after the step */
    uint32_t sat;         /* the number-format saturations counted so far */
    int adapted;          /* ASPID, ASSG: the adaptation law ran this step (its dead-zone decision) */
} fz_out_t;

/* init the adapter's one instance of controller ctl; returns the init's status */
int fz_init(int ctl, const fz_cfg_t *c);
/*
 * One step with the invariant of docs/controller.md checked (abort() on a
 * violation, with a message): an input inside the declared ranges gives
 * ASSG_OK with a finite command in [u_min, u_max] and every gain inside its
 * bounds; an input outside them is refused with the safe output and the
 * instance byte for byte unchanged.
 */
void fz_step(double r, double y, fz_out_t *o);
/* the real value the build makes of x (to put inputs on the grid both builds represent) */
double fz_real(double x);

/* the float shadow of the fixed build's target (the same functions, renamed) */
int f32_fz_init(int ctl, const fz_cfg_t *c);
void f32_fz_step(double r, double y, fz_out_t *o);

#endif /* FUZZ_CTL_H */
