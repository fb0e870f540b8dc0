/*
 * The ECU's reference limiter in the SIL (sil_limiter.h).
 */
#include "sil_limiter.h"

#include <stdio.h>
#include <string.h>

static assg_real_t mm(double x_m)
{
    assg_sat_t sat = 0;
    return assg_from_double(x_m * 1e3, &sat);
}

static assg_real_t num(double x)
{
    assg_sat_t sat = 0;
    return assg_from_double(x, &sat);
}

int sil_limiter_init(sil_limiter_t *l, const sil_traj_t *t, uint32_t dt_us, double start_m, char *err, size_t errlen)
{
    ecu_params_t p;
    uint32_t mode;
    memset(l, 0, sizeof *l);
    (void)ecu_params_defaults(&p);
    l->cfg = p.ref;
    l->cfg.v_max_mm_s = num(t->v_max_mm_s);
    l->cfg.a_max_mm_s2 = num(t->a_max_mm_s2);
    switch (t->shape) {
    case SIL_TRAJ_SINE:
        mode = ECU_REF_SINE;
        l->cfg.sine_offset_mm = mm(t->offset_m);
        l->cfg.sine_amplitude_mm = mm(t->amplitude_m);
        l->cfg.sine_freq_hz = num(t->frequency_hz);
        l->cfg.sine_phase_rad = num(t->phase_rad);
        if (!ecu_params_sine_ok(&l->cfg)) {
            snprintf(err, errlen, "[trajectory] limiter = ecu: the ECU refuses this sine: it needs more than %u %% of "
                     "v_max_mm_s or a_max_mm_s2", ECU_REF_SHARE_PCT);
            return -1;
        }
        break;
    case SIL_TRAJ_TRAPEZOID:
        mode = ECU_REF_TRAPEZOID;
        l->cfg.trap_low_mm = mm(t->low_m);
        l->cfg.trap_high_mm = mm(t->high_m);
        l->cfg.trap_start_s = num(t->start_s);
        l->cfg.trap_rise_s = num(t->rise_s);
        l->cfg.trap_hold_high_s = num(t->hold_high_s);
        l->cfg.trap_fall_s = num(t->fall_s);
        l->cfg.trap_hold_low_s = num(t->hold_low_s);
        break;
    case SIL_TRAJ_STEP: /* holds offset_m until start_s, then a Step to step_to_m */
    case SIL_TRAJ_HOLD:
        mode = ECU_REF_HOLD;
        break;
    default:
        snprintf(err, errlen, "[trajectory] limiter = ecu: the ECU has no multisine (sine, trapezoid, step, hold)");
        return -1;
    }
    if (ecu_ref_init(&l->ref, dt_us, mm(start_m)) != ECU_OK) {
        snprintf(err, errlen, "[trajectory] limiter = ecu: control_period_us %u refused", (unsigned)dt_us);
        return -1;
    }
    {
        const assg_real_t level = mm(t->offset_m);
        (void)ecu_ref_start(&l->ref, &l->cfg, mode, (mode == ECU_REF_HOLD) ? &level : NULL, NULL);
    }
    return 0;
}

double sil_limiter_step(sil_limiter_t *l, const sil_traj_t *t, long k, double dt_s)
{
    assg_real_t r = ASSG_R(0.0);
    if (t->shape == SIL_TRAJ_STEP && !l->stepped && (double)k * dt_s >= t->start_s) {
        const assg_real_t level = mm(t->step_to_m);
        (void)ecu_ref_start(&l->ref, &l->cfg, ECU_REF_STEP, &level, NULL);
        l->stepped = 1;
    }
    (void)ecu_ref_step(&l->ref, NULL, &r);
    return assg_to_double(r) * 1e-3;
}

void sil_limiter_derivatives(const sil_limiter_t *l, double *rd, double *rdd)
{
    assg_real_t d1 = ASSG_R(0.0), d2 = ASSG_R(0.0);
    (void)ecu_ref_derivatives(&l->ref, &d1, &d2);
    *rd = assg_to_double(d1) * 1e-3;
    *rdd = assg_to_double(d2) * 1e-3;
}
