/* Status code names (status.h). */
#include "assg/status.h"

const char *assg_status_str(int status)
{
    switch (status) {
    case ASSG_OK:            return "ok";
    case ASSG_ERR_NULL:      return "null pointer";
    case ASSG_ERR_CONFIG:    return "invalid configuration";
    case ASSG_ERR_NONFINITE: return "non-finite input";
    case ASSG_ERR_RANGE:     return "input out of range";
    case ASSG_ERR_STATE:     return "not initialised";
    case ASSG_ERR_SINGULAR:  return "singular normal matrix";
    case ASSG_ERR_NOT_READY: return "window not full";
    case ASSG_ERR_ARG:       return "argument out of domain";
    case ASSG_ERR_OVERFLOW:  return "configuration can overflow the number format";
    default:                 return "unknown status";
    }
}
