/**
 * \file status.h
 * \brief Status codes returned by every public function of lib/assg.
 *
 * 0 means success, negative values are errors.  A function that returns an
 * error has left its instance in a defined state, and where it produces a
 * control output that output is the documented safe value.
 */
#ifndef ASSG_STATUS_H
#define ASSG_STATUS_H

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    ASSG_OK            =  0, /*!< success */
    ASSG_ERR_NULL      = -1, /*!< a required pointer argument was NULL */
    ASSG_ERR_CONFIG    = -2, /*!< the configuration was rejected (see the module's init) */
    ASSG_ERR_NONFINITE = -3, /*!< an input was NaN or infinite */
    ASSG_ERR_RANGE     = -4, /*!< an input was outside its configured range */
    ASSG_ERR_STATE     = -5, /*!< the instance was not initialised */
    ASSG_ERR_SINGULAR  = -6, /*!< a least-squares problem had a singular normal matrix */
    ASSG_ERR_NOT_READY = -7, /*!< a rolling window is not full yet */
    ASSG_ERR_ARG       = -8, /*!< a scalar argument was out of its domain */
    ASSG_ERR_OVERFLOW  = -9  /*!< the configuration was rejected: for some accepted input a step could
                                  overflow the number format (float build: the envelope, docs/controller.md) */
} assg_status_t;

/** \brief Short, constant, human-readable name of a status code. */
const char *assg_status_str(int status);

#ifdef __cplusplus
}
#endif

#endif /* ASSG_STATUS_H */
