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
 *  - else a discrete time-optimal tracker of the moving target (Han's tracking
 *    differentiator fhan, ecu_ref.c) drives the error e = r - s and its rate to zero with
 *    the authority R = a_max - a_s that the shape's own peak acceleration a_s leaves
 *    (a_s = A (2 pi f)^2 for the sinusoid, 0 for the other shapes), braking along 15/16 of
 *    it; the change of v per tick is clamped to a_max dt and v to v_max.
 * So |r(k) - r(k-1)| <= v_max dt and, while the output differs from the shape, the change
 * of the velocity per tick is at most a_max dt.  A limit of 0 turns that limit off
 * (a_max = 0 and v_max = 0: a raw step).
 *
 * The envelope: at the start of a shape the limiter takes the range of the shape's values
 * ([offset - A, offset + A], [low, high], the start and the target of a ramp, the level of
 * a step, every set-point of a stream), widened by the output and the point where it stops
 * from its present speed at a_max.  The output never leaves that envelope (to
 * min(a_max dt^2 / 4, ECU_REF_ENV_TOL_MM): 0.0005 mm at 2000 mm/s^2 and 1 ms), and once it
 * can stop inside the shape's range it never leaves the range again; it stops in front
 * of the envelope's bounds along a braking curve of 15/16 a_max.  A level move (HOLD,
 * STEP, RAMP) therefore never overshoots its target; a ramp brakes before its end.
 *
 * Joining: a feasible shape (ecu_params_sine_ok) is joined, and from then on followed
 * exactly, within T = |D0| / R' + T_move(|E0| + D0^2 / (2 R'), V, R') + 10 ms, where E0 and
 * D0 are the distance and the speed difference between the output and the shape at the
 * start, R' = 15/16 R, V = v_max - the shape's own peak speed, and T_move(d, V, a) the
 * rest-to-rest time, 2 sqrt(d / a) or d / V + V / a; a step takes T_move(d, v_max,
 * 15/16 a_max) + 3 ms (tests/firmware/test_ref.c checks both over random shapes).  The
 * default sinusoid (250 +- 100 mm, 0.5 Hz, a_s = 987 mm/s^2 of the default 2000) started
 * at 253.5 mm joins in 0.375 s and stays within 150-350 mm.
 *
 * Which moves a_max shapes: every move of HOLD, STEP and RAMP, whose targets are
 * levels; for the shapes that are trajectories already (the sinusoid, the trapezoid
 * and a stream of set-points) only the catch-up after a jump that v_max cannot cover
 * in one tick (a start away from the output, a streamed set-point far from the last),
 * until the output has caught up.  Their own speed steps (the sinusoid starts at
 * 314 mm/s, the trapezoid turns at 200 mm/s) pass unchanged, as the paper and the SIL
 * define them, so the virtual ECU reproduces the SIL with the default limits.
 *
 * A stream starts at the present output and follows only set-points that arrive after
 * its start (the sequence number changes): a set-point stored before, however recent,
 * never moves the output.
 *
 * The stroke window: the shape's value is clamped to
 * [ECU_REF_MARGIN_MM, ECU_STROKE_MM - ECU_REF_MARGIN_MM] before the limiter, so the
 * reference never asks for the end stops (a level of 499 mm holds at 495 mm); a tick
 * in which the window clamps the shape counts in limited_ticks.
 *
 * The identification shape (ECU_REF_IDENT): a linear chirp around the working point,
 *   s(t) = offset + A sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)))   for 0 <= t < T, then offset,
 * the instantaneous frequency rising from f0 to f1 over T (ref.ident_*).  Its phase is
 * n inc0 + dinc n^2 / 2 in the sinusoid's 48-bit turns (inc0 = f0 dt 2^48, dinc = (f1 - f0)
 * dt^2 / T 2^48, both rounded), so a long sweep does not drift either.  It is a trajectory
 * (its start speed A 2 pi f0 passes unchanged, as the sinusoid's); its peak acceleration
 * A (2 pi f1)^2 + A 2 pi (f1 - f0) / T is the shape's own (ecu_params_ident_ok refuses a chirp
 * that needs more than ECU_REF_SHARE_PCT of a limit); its range [offset - A, offset + A]
 * must lie in the reference window like the other shapes' (ecu_params_validate).  After the
 * sweep the shape is a level, the working point (at most A away): that move is a level move,
 * shaped by a_max like a HOLD's, and the sweep's last speed is braked, not dropped in one tick.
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
/* ECU_REF_MARGIN_MM and ECU_REF_SHARE_PCT are in ecu_params.h (the parameter checks use them). */


/**
 * The envelope's tolerance [mm]: the output stays within the shape's range (widened by
 * the start point) to min(a_max dt^2 / 4, ECU_REF_ENV_TOL_MM): 0.0005 mm at the default
 * 2000 mm/s^2 and 1 ms.
 */
#define ECU_REF_ENV_TOL_MM 0.5

/**
 * Bandwidth of the tracking differentiator of a streamed set-point [rad/s] (ecu_ref_derivatives):
 * the filter's derivative lags the set-points' by 2 / omega = 16 ms.
 */
#define ECU_REF_TD_OMEGA 125.0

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
    assg_real_t sine_freq;     /*!< [Hz] (IDENT: f0) */
    assg_real_t chirp_df;      /*!< IDENT: f1 - f0 [Hz] */
    assg_real_t chirp_rate;    /*!< IDENT: (f1 - f0) / T [Hz/s] */
    uint64_t chirp_dinc;       /*!< IDENT: change of phase_inc per tick, (f1 - f0) dt^2 / T 2^48 */
    uint32_t chirp_ticks;      /*!< IDENT: the sweep's length T in ticks */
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
    assg_real_t v_prev;        /*!< the output velocity one tick before (ecu_ref_derivatives) */
    assg_acc_t td_e, td_z;     /*!< the stream's tracking differentiator: its lag r - x [mm], velocity / omega [mm] */
    assg_real_t td_r;          /*!< the output it saw last [mm] */
    assg_real_t td_rd, td_rdd; /*!< its estimates of r' [mm/s] and r'' [mm/s^2] */
    assg_coef_t td_h;          /*!< omega dt */
    uint8_t td_on;             /*!< 1: the stream's differentiator runs (ecu_ref_use_derivatives; 1 after init) */
    int64_t rem;               /*!< remainder of v dt (fixed build: exact integration) */
    assg_real_t a_half;        /*!< a_max dt / 2 */
    int32_t a2;                /*!< 2 a_max in whole mm/s^2, rounded down (0: off) */
    assg_real_t a_wall, wall_half; /*!< the envelope's braking curve: 15/16 a_max, and its dt / 2 */
    assg_real_t r_acc;         /*!< the tracker's braking curve: 15/16 R, R = a_max - the shape's own peak acceleration */
    assg_real_t r_dt, r_half;  /*!< R dt, R dt / 2 */
    assg_real_t s_prev;        /*!< s(k-1) (at the start: extrapolated from the shape's own start speed) */
    assg_real_t vs_prev;       /*!< the shape's speed (s(k-1) - s(k-2)) / dt */
    assg_real_t shape_lo, shape_hi; /*!< range of the running shape's values, in the stroke window */
    assg_real_t env_lo, env_hi;/*!< envelope: env_lo - env_tol <= r <= env_hi + env_tol; shrinks to the shape's range */
    assg_real_t env_tol;       /*!< a_max dt^2 / 4: the discrete braking curve's last step */
    uint8_t limited;           /*!< the limiter changed the shape in the last step (a catch-up is under way) */
    uint8_t ready;             /*!< set by ecu_ref_init */
    uint32_t limited_ticks;    /*!< steps in which the limiter acted (diagnostics) */
    uint32_t shape_limited_ticks; /*!< the same, since the running shape started */
    assg_real_t shape_worst;   /*!< largest |r - s| in those steps [mm] */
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
 * \param stream the present inbox state; STREAM holds the present output until a set-point
 *               arrives after the start (its seq differs from this one); may be NULL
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

/**
 * \brief The first two derivatives of the reference the last ecu_ref_step returned, for a
 *        feedforward (lib/assg feedforward.h): from the generator, not from differencing.
 *
 *  - a sinusoid or a trapezoid that the output follows exactly: the shape's own derivatives
 *    at that tick, analytically (A w cos, -A w^2 sin; the chirp's A w(t) cos and
 *    -A w(t)^2 sin + A 2 pi (f1 - f0) / T cos, w(t) = 2 pi (f0 + (f1 - f0) t / T), 0 after
 *    the sweep; the slope of the ramp, 0 on the holds,
 *    r'' = 0 on the trapezoid, whose corners are impulses of r''); 0 where the stroke window
 *    clamps the shape;
 *  - while the limiter acts (a catch-up, and every move of HOLD, STEP and RAMP): the limited
 *    motion's own velocity v(k) (r(k) = r(k-1) + v(k) dt) and its change (v(k) - v(k-1)) / dt,
 *    which the limiter bounds by a_max;
 *  - a stream of set-points (STREAM): a documented filtered differentiator, because the
 *    set-points arrive as a staircase (each one jumps, often more slowly than the loop):
 *    the critically damped linear tracking differentiator of bandwidth omega = ECU_REF_TD_OMEGA,
 *      x' = omega z,  z' = omega ((r - x) - 2 z),   r'_est = omega z,  r''_est = omega^2 ((r - x) - 2 z),
 *    i.e. r'_est = s omega^2 / (s + omega)^2 r (the derivative through two first-order lags of
 *    1 / omega): no error on a ramp in steady state, a delay of 2 / omega = 16 ms on a slow
 *    signal, and white set-point noise of sigma per tick gives sigma sqrt(omega^3 dt / 4) on r'
 *    (22 sigma per second at 1 ms, where the raw difference gives sqrt(2) sigma / dt = 1414
 *    sigma per second).  Discretised per tick with h = omega dt (semi-implicit Euler):
 *      z += h ((r - x) - 2 z);  x += h z.
 *    It starts at the output with its velocity (no bump) when the stream starts.
 * Range: r'' saturates at the format's range (32768 mm/s^2 in the fixed build).
 * \return ECU_OK, ECU_ERR_NULL, ECU_ERR_STATE (not initialised; a STREAM while its differentiator
 *         is off, ecu_ref_use_derivatives: 0 and 0)
 */
int ecu_ref_derivatives(const ecu_ref_t *g, assg_real_t *rd, assg_real_t *rdd);

/**
 * \brief Whether the stream's tracking differentiator runs (\p on = 1, the state after
 *        ecu_ref_init) or not (0): it costs its update in every tick of a STREAM, which a controller
 *        that does not read r', r'' need not pay (the application turns it on for the kinds of
 *        ecu_ctl_uses_derivatives).  Turned on, it starts again at the present output with its
 *        velocity (no bump), as at the start of a stream.  While it is off, ecu_ref_derivatives of a
 *        STREAM gives 0, 0 and ECU_ERR_STATE; the other shapes' derivatives need no state.
 * \return ECU_OK, ECU_ERR_NULL, ECU_ERR_STATE (not initialised), ECU_ERR_ARG (\p on not 0 or 1)
 */
int ecu_ref_use_derivatives(ecu_ref_t *g, int on);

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
