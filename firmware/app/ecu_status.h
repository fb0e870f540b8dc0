/**
 * \file ecu_status.h
 * \brief Status codes of the ECU application (0 OK, negative errors), and
 *        the fault codes that FAULT latches.
 */
#ifndef ECU_STATUS_H
#define ECU_STATUS_H

#ifdef __cplusplus
extern "C" {
#endif

/** \brief Return value of every public ecu_* function. */
typedef enum {
    ECU_OK = 0,                /*!< success */
    ECU_ERR_NULL = -1,         /*!< a required pointer was NULL */
    ECU_ERR_ARG = -2,          /*!< an argument was outside its domain (unknown id, kind, mode, ...) */
    ECU_ERR_RANGE = -3,        /*!< a parameter value was outside its documented range */
    ECU_ERR_REJECTED = -4,     /*!< a parameter write failed a cross-check or the library's
                                    validation; the old value is still in place */
    ECU_ERR_STATE = -5,        /*!< not initialised, or not allowed in the current mode */
    ECU_ERR_HAL = -6,          /*!< a HAL function failed */
    ECU_ERR_NV = -7            /*!< the non-volatile store is too small or failed */
} ecu_status_t;

/**
 * \brief Why the application entered FAULT (latched until an explicit reset).
 *
 * Codes below 0x100 are plant or sensor faults: the control loop itself still
 * runs, commands zero and feeds the watchdog.  Codes from 0x100 are faults of
 * the loop itself (it cannot keep its period, cannot drive the actuator, or
 * its state is corrupt): the watchdog is no longer fed, so it resets the MCU.
 */
typedef enum {
    ECU_FAULT_NONE = 0x000,
    ECU_FAULT_SENSOR_READ = 0x001,      /*!< the HAL reported a failed or invalid sample */
    ECU_FAULT_SENSOR_NONFINITE = 0x002, /*!< the sample was NaN or infinite (float build) */
    ECU_FAULT_SENSOR_RANGE = 0x003,     /*!< the sample was outside [mon.pos_min_mm, mon.pos_max_mm] */
    ECU_FAULT_SENSOR_RATE = 0x004,      /*!< the sample moved faster than mon.rate_max_mm_s allows */
    ECU_FAULT_SENSOR_STUCK = 0x005,     /*!< the sample did not change for mon.stuck_ms while the
                                             command was at least mon.stuck_u_min_rpm */
    ECU_FAULT_FOLLOWING = 0x006,        /*!< |reference - position| > mon.follow_max_mm for mon.follow_ms */
    ECU_FAULT_CONTROLLER = 0x007,       /*!< the controller's step returned an error */
    ECU_FAULT_WATCHDOG_RESET = 0x008,   /*!< the last reset was caused by the watchdog */
    ECU_FAULT_MASTER_TIMEOUT = 0x009,   /*!< RUN without a valid master frame for can.master_timeout_ms */
    ECU_FAULT_COMMAND_INVALID = 0x00A,  /*!< the output check: a command that is not finite or beyond the
                                             limit (the controller's, or at the HAL the largest u_max_rpm)
                                             was stopped before the HAL; the HAL got the last valid one */
    ECU_FAULT_CRASH_RESET = 0x00B,      /*!< the last reset followed a fault exception (HardFault, MemManage,
                                             BusFault, UsageFault, an unexpected interrupt) */
    ECU_FAULT_STACK_OVERFLOW = 0x00C,   /*!< the last reset followed a stack overflow (caught by its guard) */
    ECU_FAULT_CLOCK = 0x00D,            /*!< the clock is outside CAN's tolerance (internal oscillator), or the
                                             last reset followed a crystal failure: the node stays off the bus */
    ECU_FAULT_SOFTWARE_RESET = 0x00E,   /*!< the last reset was a software request the port did not explain */
    ECU_FAULT_OTHER_RESET = 0x00F,      /*!< the last reset was not a power-on: brown-out, reset pin, low-power,
                                             or a cause the HAL could not read */
    ECU_FAULT_OVERRUN = 0x100,          /*!< mon.overrun_limit consecutive task overruns */
    ECU_FAULT_ACTUATOR = 0x101,         /*!< the HAL could not set the motor command */
    ECU_FAULT_TIME = 0x102,             /*!< the HAL time base failed */
    ECU_FAULT_INTERNAL = 0x103          /*!< the application's state failed its integrity check */
} ecu_fault_t;

/** First fault code that stops the watchdog feed (a fault of the loop itself). */
#define ECU_FAULT_LOOP_FIRST 0x100

/** \brief Modes of the application's state machine (ecu_app.h). */
typedef enum {
    ECU_MODE_INIT = 0,
    ECU_MODE_IDLE = 1,
    ECU_MODE_RUN = 2,
    ECU_MODE_FAULT = 3
} ecu_mode_t;

/** \brief Requests (bits of ecu_app_request). */
#define ECU_REQ_ENABLE  0x01u  /*!< IDLE -> RUN */
#define ECU_REQ_DISABLE 0x02u  /*!< RUN -> IDLE */
#define ECU_REQ_RESET   0x04u  /*!< FAULT -> INIT */
#define ECU_REQ_SAVE    0x08u  /*!< write the parameter set to the store (not in RUN; waits until the
                                    motor command has been 0 for ECU_SAVE_HOLD_US) */
#define ECU_REQ_ALL     0x0Fu

/** \brief Short constant name of a status code. */
const char *ecu_status_str(int status);
/** \brief Short constant name of a fault code. */
const char *ecu_fault_str(unsigned fault);

#ifdef __cplusplus
}
#endif

#endif /* ECU_STATUS_H */
