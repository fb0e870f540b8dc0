/**
 * \file ecu_ref.h
 * \brief Reference generator of the ECU: hold, step, ramp, the paper's
 *        sinusoid and trapezoid, and streamed set-points, followed by a
 *        velocity and acceleration limiter.
 *
 * Each tick the selected shape gives s(k); the limiter gives the reference
 * r(k) that the controller sees:
 *  - if s(k) is reachable from the limiter's state within the limits,
 *    i.e. |s(k) - r(k-1)| / dt <= v_max and |(s(k) - r(k-1)) / dt - v(k-1)| <= a_max dt,
 *    then r(k) = s(k) exactly (a feasible shape passes unchanged, bit for bit);
 *  - else the limiter moves towards s with the braking law of a_max,
 *    v_des = v_s + sgn(e) min(sqrt(2 a_max |e| + (a_max dt / 2)^2) - a_max dt / 2, |e| / dt),
 *    where v_s is the shape's own speed and e = s(k-1) - r(k-1) the gap left if the
 *    output moved at the shape's speed (the square root is the discrete stopping
 *    distance of a_max, the linear term closes a small gap in one tick);
 *    the change of v is clamped to a_max dt and v to v_max, then r += v dt.
 * So |r(k) - r(k-1)| <= v_max dt and, in a shaped move, the change of the velocity
 * per tick is at most a_max dt, by construction; a step target is approached with an
 * overshoot below a_max dt^2 / 4 (tests/firmware/test_ref.c).  A limit of 0 turns
 * that limit off (a_max = 0 and v_max = 0: a raw step).
 *
 * Which moves a_max shapes: every move of HOLD, STEP and RAMP, whose targets are
 * levels; for the shapes that are trajectories already (the sinusoid, the trapezoid
 * and a stream of set-points) only the catch-up after a jump that v_max cannot cover
 * in one tick (a start away from the output, a streamed set-point far from the last),
 * until the output has caught up.  Their own speed steps (the sinusoid starts at
 * 314 mm/s, the trapezoid turns at 200 mm/s) pass unchanged, as the paper and the SIL
 * define them, so the virtual ECU reproduces the SIL with the default limits.
 *
 * The stroke window: the shape's value is clamped to
 * [ECU_REF_MARGIN_MM, ECU_STROKE_MM - ECU_REF_MARGIN_MM] before the limiter, so the
 * reference never asks for the end stops (a level of 499 mm holds at 495 mm); a tick
 * in which the window clamps the shape counts in limited_ticks.
 *
 * The shapes' times count in ticks from the start of the shape, so the phase
 * of a long sinusoid does not drift: the phase is a 48-bit fraction of a turn
 * (64-bit accumulator), the sine is ecu_sin_q30 (error < 4e-9).
 * Plain data, static memory, no hidden state: the instance is owned by the app.
 */
#ifndef ECU_REF_H
#define ECU_REF_H

#include <stdint.h>

#include "assg/scalar.h"
#include "ecu_params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ECU_STROKE_MM, the stroke of the actuator, is in ecu_params.h (the parameter checks use
 * it); levels outside [0, ECU_STROKE_MM] are refused (ecu_ref_level_ok). */
/**
 * Distance [mm] the reference keeps from each end of the stroke.  With the default
 * limits (ref.v_max_mm_s 1000, ref.a_max_mm_s2 1000) a step to the window's edge
 * overshoots it by at most 0.84 mm on the plant of the virtual ECU (ASSG; PID,
 * FPID, SMCPID 0.62-0.68 mm), and the scenario's 150 N load pulses move a held piston
 * by at most 0.3 mm: 1.2 mm together.  5 mm is four times that, for a slower plant and
 * for a_max up to 5000 mm/s^2 (3.6 mm overshoot); it keeps the piston off the
 * penalty end stops at 0 and 500 mm and inside the sensor window of the monitors
 * (mon.pos_min_mm, mon.pos_max_mm: -10 and 510 mm).  A raw step (a_max = 0) overshoots
 * by up to 22 mm (a 50 mm step at 1000 mm/s) and can still reach them.
 */
#define ECU_REF_MARGIN_MM 5.0

/** \brief Streamed set-point, as the protocol layer leaves it in the inbox. */
typedef struct {
    assg_real_t setpoint_mm;   /*!< latest set-point */
    uint32_t seq;              /*!< incremented by the writer with every new set-point */
} ecu_ref_stream_t;

/** \brief Reference generator instance. */
typedef struct {
    uint32_t mode;             /*!< ecu_ref_mode_t of the running shape */
    uint32_t period_us;        /*!< tick period */
    uint32_t n;                /*!< ticks since the shape started */
    /* shape parameters, converted at ecu_ref_start */
    assg_real_t start;         /*!< r when the shape started */
    assg_real_t level;         /*!< hold level, step or ramp target */
    assg_real_t ramp_rate;     /*!< ramp speed [mm/s] */
    uint8_t ramp_done;         /*!< the ramp reached its target */
    uint64_t phase;            /*!< sine phase at tick 0, 2^48 = one turn */
    uint64_t phase_inc;        /*!< phase increment per tick */
    assg_real_t sine_offset, sine_amp;
    assg_real_t trap_low, trap_high;
    uint32_t trap_start, trap_rise, trap_hold_high, trap_fall, trap_cycle; /*!< in ticks */
    uint32_t stream_seq;       /*!< last set-point sequence number seen */
    uint32_t stream_age;       /*!< ticks since the last new set-point */
    uint32_t stream_timeout;   /*!< ticks */
    uint8_t stream_have;       /*!< a set-point arrived since the shape started */
    uint8_t stream_stale;      /*!< the set-point is older than the timeout */
    /* limiter */
    assg_real_t v_max;         /*!< [mm/s], 0: off */
    assg_real_t a_max;         /*!< [mm/s^2], 0: off */
    assg_real_t a_dt;          /*!< a_max dt [mm/s] */
    assg_real_t lo, hi;        /*!< stroke window of the shape value [mm] */
    assg_real_t r;             /*!< output r(k-1) */
    assg_real_t v;             /*!< output velocity [mm/s] */
    int64_t rem;               /*!< remainder of v dt (fixed build: exact integration) */
    assg_real_t s_prev;        /*!< s(k-1) */
    uint8_t s_prev_valid;      /*!< s_prev belongs to the running shape */
    uint8_t limited;           /*!< the limiter changed the shape in the last step (a catch-up is under way) */
    uint8_t ready;             /*!< set by ecu_ref_init */
    uint32_t limited_ticks;    /*!< steps in which the limiter acted (diagnostics) */
    uint32_t stale_events;     /*!< streamed set-point timeouts (diagnostics) */
} ecu_ref_t;

/**
 * \brief Start at rest, holding \p r0.
 * \return ECU_OK, ECU_ERR_NULL, ECU_ERR_ARG (period 0)
 */
int ecu_ref_init(ecu_ref_t *g, uint32_t period_us, assg_real_t r0);

/**
 * \brief Start shape \p mode from the present output and velocity (the
 *        limiter carries r and v over, so a change of shape never jumps).
 * \param cfg   the reference page (shape parameters and limits)
 * \param level optional level for HOLD, STEP and RAMP (NULL: HOLD holds the
 *              present output, STEP and RAMP use the page's targets)
 * \param stream the present inbox state; STREAM starts at its set-point if one was ever
 *               received (seq != 0), else it holds the present output; may be NULL
 * \return ECU_OK, ECU_ERR_NULL, ECU_ERR_STATE (not initialised), ECU_ERR_ARG (mode)
 */
int ecu_ref_start(ecu_ref_t *g, const ecu_page_ref_t *cfg, uint32_t mode, const assg_real_t *level,
                  const ecu_ref_stream_t *stream);

/**
 * \brief Jump to r0 at rest, holding it (used while the loop is not running,
 *        where the reference follows the measurement).
 */
int ecu_ref_track(ecu_ref_t *g, assg_real_t r0);

/**
 * \brief One tick: the shape's value, limited.
 * \param stream inbox state, used by the STREAM shape (may be NULL otherwise)
 * \param r      the reference of this tick
 */
int ecu_ref_step(ecu_ref_t *g, const ecu_ref_stream_t *stream, assg_real_t *r);

/** \brief The unlimited shape value at tick n of the running shape (for tests and telemetry). */
int ecu_ref_shape_at(const ecu_ref_t *g, uint32_t n, assg_real_t *s);

/**
 * \brief Whether a commanded level (HOLD, STEP or RAMP level, streamed set-point) lies
 *        within the stroke [0, ECU_STROKE_MM] (and is finite).
 * \return 1 if it does, else 0 (the inbox refuses it with ECU_ERR_RANGE)
 */
int ecu_ref_level_ok(assg_real_t level);

#ifdef __cplusplus
}
#endif

#endif /* ECU_REF_H */
