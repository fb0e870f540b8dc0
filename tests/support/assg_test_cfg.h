/*
 * The ASSG configuration the C tests and the bench share (tests/unit,
 * tests/bench): the values in one place, in both number builds.  A test that
 * needs something else starts from these and changes its fields on top,
 * where the reader sees it.
 */
#ifndef ASSG_TEST_CFG_H
#define ASSG_TEST_CFG_H

#include "assg/assg_ctrl.h"
#include "assg/sgp.h"

/*
 * The smart grey predictor of the tests at 1 kHz: GM1 n = 8 shifted to the
 * level 100, GM2 n = 6 to the level 10, the step size delta in 1..5 from 2,
 * the paper's rule-table scalings, no derivative filter (de_tau = 0),
 * compensation within +-1, the paper's predictor (preview 1, pred_weight 1).
 */
assg_sgp_cfg_t assg_test_sgp_cfg(void);

/*
 * The ASSG controller of the tests at 1 kHz: an ASPID on a loop of
 * u in +-200, y in -10..510, d_tau = 3 ms, and the predictor of
 * assg_test_sgp_cfg() with delta up to 4, the loop's derivative filter
 * (de_tau = d_tau) and compensation within +-10.
 */
assg_ctrl_cfg_t assg_test_ctrl_cfg(void);

#endif /* ASSG_TEST_CFG_H */
