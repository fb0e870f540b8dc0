/**
 * \file eha_plant.h
 * \brief Electro-hydrostatic actuator (EHA) plant: paper eqs (1)-(4) with the
 *        Table 3 configuration, valve network, motor servo, friction, end
 *        stops, energy and volume bookkeeping.
 *
 * Plain C99, double precision, no OS calls, no heap, no static mutable state:
 * the same object is linked into the host simulator, the Linux virtual ECU and
 * a Cortex-M image.  All quantities are SI (m, s, kg, N, Pa, m^3, rad); all
 * pressures are ABSOLUTE.  See docs/plant.md for the equations, every modelling
 * decision and the integrator's accuracy evidence.
 *
 * Sign conventions
 *  - y = 0 at full retraction, y = stroke at full extension; v = dy/dt.
 *  - "head" (H) is the piston-side chamber (area A_H), "rod" (R) the annulus
 *    (area A_R).  Positive pump flow goes from the rod chamber to the head
 *    chamber (extends the piston), as Q_PH = -Q_PR = Q_pump in eq (3).
 *  - F_load and F_dist are forces on the rod; positive values oppose
 *    extension (the "-F" of eq 1).
 *  - Valves follow eq (3): v1 tank->head check, v2 tank->rod check,
 *    v3 head->tank relief, v4 rod->tank relief.  A valve flow is positive in
 *    its nominal direction; with valve_set = POCV, v1/v2 can carry negative
 *    (chamber->tank) flow when piloted open.
 *
 * Usage
 * \code
 *   eha_params_t p;  eha_params_default(&p);
 *   eha_plant_t plant;
 *   if (eha_plant_init(&plant, &p, 0.25) != EHA_OK) { ... }
 *   for (;;) {
 *       eha_plant_step(&plant, omega_cmd, f_load, f_dist, 1e-3);
 *       const eha_state_t *s = eha_plant_state(&plant);   // s->y_m, s->p_head_pa ...
 *   }
 * \endcode
 */
#ifndef SIM_EHA_PLANT_H
#define SIM_EHA_PLANT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#ifndef EHA_STATUS_DEFINED
#define EHA_STATUS_DEFINED
/** \brief Status codes of the host_sim modules: 0 OK, negative errors. */
typedef enum {
    EHA_OK            =  0, /*!< success */
    EHA_ERR_NULL      = -1, /*!< a required pointer argument was NULL */
    EHA_ERR_CONFIG    = -2, /*!< the parameter set was rejected (eha_params_check) */
    EHA_ERR_NONFINITE = -3, /*!< an input was NaN or infinite */
    EHA_ERR_RANGE     = -4, /*!< an input was outside its allowed range */
    EHA_ERR_STATE     = -5, /*!< the instance was not initialised */
    EHA_ERR_NUMERIC   = -6, /*!< the integrator produced a non-finite or non-physical state (piston 20 % beyond the stroke, pressure above 10x the relief setting); the step was undone */
    EHA_ERR_ARG       = -8  /*!< an argument was out of its domain */
} eha_status_t;
#endif

/* ------------------------------------------------------------------------- */
/* Unit conversions used by the defaults and by the INI loader (the INI file
 * keeps Table 3's printed units; the struct is SI).  Both sides multiply the
 * printed number by the same constant, so loading the default file gives
 * bit-identical values.                                                      */
#define EHA_PI                 3.14159265358979323846
#define EHA_PA_PER_BAR         1.0e5                          /*!< 1 bar in Pa */
#define EHA_M3S_PER_LPM_BAR    (1.0e-3 / 60.0 / 1.0e5)        /*!< 1 L/min/bar in m^3/(s Pa) = 1.6667e-10 */
#define EHA_M3RAD_PER_CC_REV   (1.0e-6 / (2.0 * EHA_PI))      /*!< 1 cm^3/rev in m^3/rad */
#define EHA_RADS_PER_RPM       (2.0 * EHA_PI / 60.0)          /*!< 1 rev/min in rad/s */
#define EHA_NM_PER_N_MM        1.0e3                          /*!< 1 N/mm in N/m */

/** \brief Valve network between the chambers and the charge reservoir. */
typedef enum {
    EHA_VALVES_LITERAL = 0, /*!< the paper's set: two plain check valves in, two relief valves out */
    EHA_VALVES_POCV    = 1  /*!< the checks are pilot-operated: each is piloted open by the other chamber */
} eha_valve_set_t;

/**
 * \brief Plant parameters, SI units.  eha_params_default() gives the values of
 *        params/eha_default.ini; eha_params_check() states every constraint.
 */
typedef struct {
    /* cylinder (Table 3: HJ020) */
    double piston_diameter_m;          /*!< > 0 */
    double rod_diameter_m;             /*!< 0 < rod < piston */
    double stroke_m;                   /*!< > 0 */
    double dead_volume_head_m3;        /*!< V01: head chamber volume at y = 0 (pipes incl.), > 0 */
    double dead_volume_rod_m3;         /*!< rod chamber volume at y = stroke; paper V02 = this + A_R*stroke */
    double cyl_leakage_m3_per_s_pa;    /*!< C_i, internal head->rod leakage, >= 0 */
    /* moving mass and friction (Table 3: MECFR1TK0, MAS010RT) */
    double mass_kg;                    /*!< > 0 */
    double viscous_n_s_per_m;          /*!< >= 0 */
    double coulomb_n;                  /*!< Coulomb level, >= 0 (0 = off) */
    double stribeck_n;                 /*!< break-away level, >= coulomb_n (0 with coulomb 0 = off) */
    double stribeck_velocity_m_s;      /*!< > 0 */
    double friction_smooth_velocity_m_s; /*!< tanh regularisation of sign(v), > 0 */
    double endstop_stiffness_n_per_m;  /*!< penalty contact stiffness, > 0 */
    double endstop_damping_n_s_per_m;  /*!< contact damping, >= 0 (force never pulls) */
    double ambient_pressure_pa;        /*!< acts on the rod cross-section (A_H - A_R), > 0 */
    /* fluid */
    double bulk_modulus_pa;            /*!< beta_e of the liquid, > 0 */
    double free_air_fraction;          /*!< free-air volume fraction at ambient pressure, [0, 0.5) */
    double vapour_pressure_pa;         /*!< absolute pressure floor, 0 <= p_vap < ambient */
    /* charge reservoir */
    double charge_pressure_pa;         /*!< absolute tank/boost pressure, > vapour + check crack */
    /* valves (Table 3: RV010, CV005) */
    eha_valve_set_t valve_set;
    double check_crack_pa;             /*!< >= 0 */
    double check_gradient_m3_per_s_pa; /*!< > 0 */
    double relief_crack_pa;            /*!< > check_crack_pa */
    double relief_gradient_m3_per_s_pa;/*!< > 0 */
    double pocv_pilot_ratio;           /*!< pilot-to-seat area ratio k_p, > 0 (POCV only) */
    double pocv_opening_range_pa;      /*!< control-pressure span from crack to fully open, > 0 */
    double pocv_pilot_time_constant_s; /*!< first-order lag of the pilot opening, > 0 */
    /* pump (Table 3: PU001) */
    double pump_displacement_m3_per_rad; /*!< D, > 0 */
    double pump_leakage_m3_per_s_pa;   /*!< k_leakage, >= 0 */
    /* motor servo */
    double motor_time_constant_s;      /*!< first-order speed lag, > 0 */
    double motor_speed_limit_rad_s;    /*!< |omega| limit, > 0 */
    double motor_accel_limit_rad_s2;   /*!< |domega/dt| limit, > 0 */
    /* solver */
    double substep_max_s;              /*!< largest internal step, (0, 0.01]; error-controlled halving below it */
} eha_params_t;

/** \brief Index of a parameter, used by eha_params_check() to name the culprit. */
typedef enum {
    EHA_P_NONE = 0,
    EHA_P_PISTON_DIAMETER, EHA_P_ROD_DIAMETER, EHA_P_STROKE, EHA_P_DEAD_VOLUME_HEAD,
    EHA_P_DEAD_VOLUME_ROD, EHA_P_CYL_LEAKAGE, EHA_P_MASS, EHA_P_VISCOUS, EHA_P_COULOMB,
    EHA_P_STRIBECK, EHA_P_STRIBECK_VELOCITY, EHA_P_FRICTION_SMOOTH, EHA_P_ENDSTOP_STIFFNESS,
    EHA_P_ENDSTOP_DAMPING, EHA_P_AMBIENT_PRESSURE, EHA_P_BULK_MODULUS, EHA_P_FREE_AIR,
    EHA_P_VAPOUR_PRESSURE, EHA_P_CHARGE_PRESSURE, EHA_P_VALVE_SET, EHA_P_CHECK_CRACK,
    EHA_P_CHECK_GRADIENT, EHA_P_RELIEF_CRACK, EHA_P_RELIEF_GRADIENT, EHA_P_POCV_PILOT_RATIO,
    EHA_P_POCV_OPENING_RANGE, EHA_P_POCV_PILOT_TIME, EHA_P_PUMP_DISPLACEMENT, EHA_P_PUMP_LEAKAGE,
    EHA_P_MOTOR_TIME_CONSTANT, EHA_P_MOTOR_SPEED_LIMIT, EHA_P_MOTOR_ACCEL_LIMIT,
    EHA_P_SUBSTEP_MAX,
    EHA_P_COUNT
} eha_param_id_t;

/** \brief Integrated quantities since init (volumes m^3, energies J, times s). */
typedef struct {
    double vol_valve_m3[4];       /*!< integral of each valve flow (nominal direction positive) */
    double vol_pump_m3;           /*!< integral of Q_pump (rod -> head positive), eq (4) */
    double vol_displacement_m3;   /*!< integral of D*omega */
    double vol_pump_leak_m3;      /*!< integral of k_leakage*(pH - pR) */
    double vol_cyl_leak_m3;       /*!< integral of C_i*(pH - pR) */
    double energy_hyd_j;          /*!< integral of |(pH - pR)*Q_pump| : pump hydraulic energy */
    double energy_shaft_j;        /*!< integral of |(pH - pR)*D*omega| : hydraulic part of shaft energy */
    double energy_valve_j[4];     /*!< energy dissipated in each valve, integral of |q*dp| */
    double time_valve_open_s[4];  /*!< time each valve passed flow (|q| > 0) */
    double time_endstop_s;        /*!< time in end-stop contact */
} eha_counters_t;

/** Flags in eha_state_t.flags (sticky: OR-ed since init). */
#define EHA_FLAG_VOLUME_FLOOR 0x1u /*!< a chamber volume reached its numerical floor */
#define EHA_FLAG_CAVITATION   0x2u /*!< a chamber pressure reached the vapour-pressure floor */
#define EHA_FLAG_KINK_STEP    0x4u /*!< a sub-step ended just across a valve/stop kink of its
                                         assumed region (accepted; the flow error is at the kink) */
#define EHA_FLAG_SPEED_LIMIT  0x8u /*!< the speed command was clipped to the motor speed limit */

/** \brief Plant state and outputs after the last step. */
typedef struct {
    double t_s;                   /*!< simulated time since init */
    double y_m;                   /*!< piston position, 0 = fully retracted */
    double v_m_s;                 /*!< piston velocity */
    double p_head_pa;             /*!< absolute head-chamber pressure, >= vapour pressure */
    double p_rod_pa;              /*!< absolute rod-chamber pressure, >= vapour pressure */
    double omega_rad_s;           /*!< actual motor/pump speed */
    double omega_cmd_rad_s;       /*!< last speed command, after the speed limit */
    double vol_head_m3;           /*!< head chamber volume */
    double vol_rod_m3;            /*!< rod chamber volume */
    double q_valve_m3_s[4];       /*!< valve flows v1..v4 (see file comment) */
    double q_pump_m3_s;           /*!< Q_pump, eq (4) */
    double q_pump_leak_m3_s;      /*!< k_leakage*(pH - pR) */
    double q_cyl_leak_m3_s;       /*!< C_i*(pH - pR) */
    double power_hyd_w;           /*!< (pH - pR)*Q_pump, signed */
    double f_endstop_n;           /*!< end-stop force on the piston (+ extends) */
    double f_friction_n;          /*!< friction force opposing motion (viscous + Coulomb/Stribeck) */
    double pocv_opening[2];       /*!< pilot openings of the head/rod POCV, [0, 1] (0 when literal) */
    int    endstop;               /*!< -1 in contact below 0, +1 beyond the stroke, 0 free */
    unsigned flags;               /*!< EHA_FLAG_* */
    uint32_t substeps;            /*!< internal sub-steps since init (wraps) */
    uint32_t redos;               /*!< sub-steps repeated for a valve-set change (wraps) */
    eha_counters_t acc;           /*!< integrated quantities */
} eha_state_t;

/** \brief Private: region of each piecewise-linear element (eha_plant.c). */
typedef struct {
    signed char valve[4];  /*!< valves: closed, check branch, pilot branch */
    signed char stop;      /*!< 0 none, -1 lower stop pushing, +1 upper stop pushing */
    signed char liq[2];    /*!< 1 liquid, 0 on the vapour floor (constant-beta fluid only) */
    signed char pilot[2];  /*!< pilot target clamp: 0, ramp, 1 */
} eha_regions_t;

/** \brief Private: everything one evaluation of the right-hand side produces (eha_plant.c). */
typedef struct {
    eha_regions_t used;   /*!< regions the affine laws were taken from */
    eha_regions_t nat;    /*!< regions the state actually lies in */
    double p[2];          /*!< absolute pressures (on a forced liquid branch may dip below p_vap) */
    double beta[2];       /*!< dp/dphi */
    double vol[2];        /*!< chamber volumes */
    double ivol[2];       /*!< 1 / vol */
    double dvol_dy[2];    /*!< their y-derivatives (0 on the floor) */
    double x[2];          /*!< POCV pilot openings (states) */
    double dxs[2][2];     /*!< d(pilot target of valve c)/d(p_H, p_R) */
    double q[4];          /*!< valve flows, nominal direction positive */
    double dq[4];         /*!< d q_i / d(pressure of its own chamber) */
    double dqx[2];        /*!< d q_i / d(own pilot opening), v1 and v2 */
    double qp, qpl, qcl;  /*!< Q_pump, pump leakage, cylinder leakage */
    double disp;          /*!< D * omega */
    double fes, dfes_dy, dfes_dv; /*!< end-stop force (+ extends) and partials */
    int beyond;           /*!< -1 below 0, +1 beyond the stroke, 0 inside */
    double ffr, dffr_dv;  /*!< friction force (opposes v) and its v-derivative */
    double fp;            /*!< pressure force on the piston, eq (1) */
    double d[6];          /*!< dx/dt */
    unsigned vfloor;      /*!< 1 if a volume is on its floor */
} eha_eval_t;

/** \brief Depth of the sub-step halving: a nominal sub-step splits into at most 2^6 parts. */
#define EHA_SPLIT_LEVELS 6

/** \brief Plant instance; caller-owned, treat the members as private. */
typedef struct {
    eha_params_t p;               /*!< validated copy of the parameters */
    double a_head_m2, a_rod_m2;   /*!< derived areas */
    double v_floor_head_m3, v_floor_rod_m3; /*!< numerical volume floors */
    double air_c_pa;              /*!< free_air_fraction*(ambient - vapour) */
    double s_amb_pa;              /*!< ambient - vapour pressure */
    double inv_mass, inv_tau_pilot, inv_range; /*!< derived reciprocals */
    double phi_head, phi_rod;     /*!< integrated states: log-density ln(rho/rho_ambient) */
    double pilot[2];              /*!< integrated states: POCV pilot openings */
    double tol[6];                /*!< local error tolerance per integrated state */
    double dec_h;                 /*!< nominal sub-step of the decay table (0: stale) */
    double hlev[EHA_SPLIT_LEVELS + 1]; /*!< sub-step length per halving level */
    double dec[EHA_SPLIT_LEVELS + 1]; /*!< motor decay exp(-h/tau) per halving level */
    int lvl_hint;                 /*!< halving level the next nominal sub-step starts at */
    eha_eval_t ev[2];             /*!< evaluation buffers; ev[ev_cur] is the natural one at the state */
    int ev_cur;                   /*!< which buffer holds it */
    int ev_ok;                    /*!< 1 if it is valid (set by a step, cleared by a failed one) */
    eha_state_t s;                /*!< public state */
    uint32_t magic;               /*!< set by init */
} eha_plant_t;

/** \brief Fill \p p with the default parameters (= params/eha_default.ini). */
int eha_params_default(eha_params_t *p);

/**
 * \brief Check every constraint of a parameter set.
 * \param p      parameters
 * \param which  optional: receives the offending parameter (EHA_P_NONE if OK)
 * \param why    optional: receives a constant description of the violated rule
 * \return EHA_OK, EHA_ERR_NULL or EHA_ERR_CONFIG
 */
int eha_params_check(const eha_params_t *p, eha_param_id_t *which, const char **why);

/**
 * \brief Validate \p p and start the plant at rest at position \p y0_m with
 *        the static zero-load equilibrium pressures (eha_plant_equilibrium()).
 * \return EHA_OK, EHA_ERR_NULL, EHA_ERR_CONFIG, EHA_ERR_NONFINITE or EHA_ERR_RANGE
 *         (y0 outside [0, stroke])
 */
int eha_plant_init(eha_plant_t *plant, const eha_params_t *p, double y0_m);

/**
 * \brief Overwrite the dynamic state (counters and time are kept).
 * \return EHA_OK, EHA_ERR_NULL, EHA_ERR_STATE, EHA_ERR_NONFINITE, or EHA_ERR_RANGE
 *         (a pressure at or below vapour pressure, or |y| outside the stroke by
 *         more than 10 %)
 */
int eha_plant_set_state(eha_plant_t *plant, double y_m, double v_m_s, double p_head_pa,
                        double p_rod_pa, double omega_rad_s);

/**
 * \brief Change the parameters of a running plant (drift during a run): the
 *        mass, friction, fluid, leakage, valve, pump and motor parameters.
 *        The chamber pressures, position, velocity, motor speed, pilot
 *        openings, counters and time are kept; the log-density states are
 *        recomputed from the kept pressures under the new fluid model.
 *        The geometry (piston, rod, stroke, dead volumes), the valve set and
 *        the solver sub-step cannot change during a run.
 * \return EHA_OK, EHA_ERR_NULL, EHA_ERR_STATE, EHA_ERR_CONFIG (rejected by
 *         eha_params_check()) or EHA_ERR_ARG (a geometry, valve-set or
 *         sub-step change); on an error the plant is unchanged.
 */
int eha_plant_set_params(eha_plant_t *plant, const eha_params_t *p);

/** \brief Zero the counters (energy, volumes, times) and the flags. */
int eha_plant_reset_counters(eha_plant_t *plant);

/**
 * \brief Static equilibrium pressures that hold \p f_load_n at rest: the lower
 *        side at charge pressure, the other side from the force balance of eq (1).
 * \return EHA_OK, EHA_ERR_NULL, EHA_ERR_NONFINITE or EHA_ERR_CONFIG
 */
int eha_plant_equilibrium(const eha_params_t *p, double f_load_n, double *p_head_pa,
                          double *p_rod_pa);

/**
 * \brief Advance the plant by one control period \p dt_s with the inputs held
 *        (zero-order hold).  Internal sub-steps: ceil(dt / substep_max), each
 *        halved (up to 2^EHA_SPLIT_LEVELS parts) where its local error or its
 *        valve regions ask for it.
 * \param omega_cmd_rad_s motor speed command (clipped to the speed limit)
 * \param f_load_n        external load force (pneumatic cylinder), + opposes extension
 * \param f_dist_n        disturbance force, same sign convention
 * \param dt_s            0 < dt <= 1 s
 * \return EHA_OK, EHA_ERR_NULL, EHA_ERR_STATE, EHA_ERR_NONFINITE, EHA_ERR_RANGE,
 *         or EHA_ERR_NUMERIC (the state is left as before the call)
 */
int eha_plant_step(eha_plant_t *plant, double omega_cmd_rad_s, double f_load_n,
                   double f_dist_n, double dt_s);

/** \brief Read-only view of the state; NULL if \p plant is NULL or not initialised. */
const eha_state_t *eha_plant_state(const eha_plant_t *plant);

/** \brief Copy of the state. \return EHA_OK, EHA_ERR_NULL or EHA_ERR_STATE */
int eha_plant_get_state(const eha_plant_t *plant, eha_state_t *out);

/**
 * \brief Effective bulk modulus dp/d(ln rho) at absolute pressure \p p_pa
 *        (liquid + free air, 0 at the vapour floor); for tests and docs.
 * \return EHA_OK, EHA_ERR_NULL, EHA_ERR_STATE or EHA_ERR_NONFINITE
 */
int eha_plant_bulk_modulus(const eha_plant_t *plant, double p_pa, double *beta_pa);

/** \brief Constant name of a status code. */
const char *eha_status_str(int status);

#ifdef __cplusplus
}
#endif

#endif /* SIM_EHA_PLANT_H */
