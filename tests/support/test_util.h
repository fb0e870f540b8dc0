/*
 * Helpers shared by the cmocka unit tests: conversions between the build's
 * number types and double, so that one test source checks both builds.
 */
#ifndef ASSG_TEST_UTIL_H
#define ASSG_TEST_UTIL_H

#ifndef TEST_PI
#define TEST_PI 3.14159265358979323846
#endif

#include <math.h>
#include <stdint.h>
#include "assg/scalar.h"

/* conversions through the scalar layer's checked API (saturating, round to nearest) */
static inline double tr(assg_real_t x) { return assg_to_double(x); }
static inline double tc(assg_coef_t x) { return assg_c_to_double(x); }
static inline double ta(assg_acc_t x) { return assg_acc_to_double(x); }
static inline assg_real_t R(double x)
{
    assg_sat_t sat = 0;
    return assg_from_double(x, &sat);
}
static inline assg_coef_t C(double x)
{
    assg_sat_t sat = 0;
    return assg_c_from_double(x, &sat);
}
#if ASSG_FIXED
/* one LSB of the real format */
#define REAL_LSB ASSG_REAL_LSB
#define BUILD_NAME "fixed"
#else
/* a few ulp of binary32 at magnitude 1 */
#define REAL_LSB 4e-6
#define BUILD_NAME "float"
#endif

/* The closed-loop test plant: position y' = v, motor-driven velocity
 * v' = (K u - v) / T + d, ten explicit Euler sub-steps over one period dt. */
static inline void plant2_step(double *y, double *v, double K, double T, double u, double d, double dt)
{
    int j;
    for (j = 0; j < 10; j++) {
        *v += ((K * u - *v) / T + d) * dt / 10;
        *y += *v * dt / 10;
    }
}

/* |got - want| <= tol, with a readable failure message */
#define assert_near(got, want, tol)                                                         \
    do {                                                                                    \
        const double g_ = (got), w_ = (want), t_ = (tol);                                  \
        if (!(fabs(g_ - w_) <= t_)) {                                                       \
            print_error("%s:%d: %s = %.10g, expected %.10g +- %.3g (" BUILD_NAME ")\n",     \
                        __FILE__, __LINE__, #got, g_, w_, t_);                              \
            fail();                                                                         \
        }                                                                                   \
    } while (0)

#endif /* ASSG_TEST_UTIL_H */
