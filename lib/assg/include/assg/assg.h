/**
 * \file assg.h
 * \brief Umbrella header of lib/assg.
 */
#ifndef ASSG_ASSG_H
#define ASSG_ASSG_H

#include "assg/status.h"
#include "assg/scalar.h"
#include "assg/types.h"
#include "assg/pid.h"
#include "assg/fuzzy.h"
#include "assg/fuzzy_rules.h"
#include "assg/fpid.h"
#include "assg/smcpid.h"
#include "assg/aspid.h"
#include "assg/gm11.h"
#include "assg/sgp.h"
#include "assg/assg_ctrl.h"
#include "assg/adrc.h"
#include "assg/smithpid.h"
#include "assg/feedforward.h"
#include "assg/pid_ff.h"
#include "assg/assg_ff.h"
#include "assg/metrics.h"

#endif /* ASSG_ASSG_H */
