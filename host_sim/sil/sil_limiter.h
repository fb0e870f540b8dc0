/*
 * The ECU's reference limiter in the SIL (scenario key [trajectory] limiter = ecu):
 * the SIL's reference goes through firmware/app/ecu_ref.c, the generator and limiter
 * the virtual ECU runs, so that a SIL run and a vECU run of the same request compare
 * reference for reference (docs/sil_reference.md, [trajectory]).
 */
#ifndef SIL_LIMITER_H
#define SIL_LIMITER_H

#include "scenario.h"

#include "ecu_ref.h"

typedef struct {
    ecu_ref_t ref;        /* the ECU's generator and limiter */
    ecu_page_ref_t cfg;   /* the reference page the ECU would have */
    int stepped;          /* a step shape has stepped (at start_s) */
} sil_limiter_t;

/* Start at start_m with the scenario's shape; 0, or -1 with a message in err (a shape the
 * ECU does not have, or a sinusoid the ECU would refuse as infeasible). */
int sil_limiter_init(sil_limiter_t *l, const sil_traj_t *t, uint32_t dt_us, double start_m, char *err, size_t errlen);

/* the limited reference of step k [m] */
double sil_limiter_step(sil_limiter_t *l, const sil_traj_t *t, long k, double dt_s);

/* r' [m/s] and r'' [m/s^2] of the reference the last sil_limiter_step returned, from the ECU's
 * generator (ecu_ref_derivatives: the shape's own where it is followed, the limiter's motion
 * where it acts) */
void sil_limiter_derivatives(const sil_limiter_t *l, double *rd, double *rdd);

#endif /* SIL_LIMITER_H */
