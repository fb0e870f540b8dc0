/*
 * Adaptive sliding-mode PID (aspid.h).  Scaling: gains are assg_acc_t; the
 * update eta * (S * x) forms S * x exactly in the accumulator format and
 * multiplies it by the Q4.27 rate with a 96-bit split product, so updates far
 * below one Q16.16 LSB of the gain still accumulate.
 */
#include <stddef.h>
#include "assg/aspid.h"
#include "ctl_common.h"


#if !ASSG_FIXED
int assg__aspid_envelope(const assg_aspid_t *s, float rb, float yb, float u_add)
{
    const float k[3] = { s->kmax[0], s->kmax[1], s->kmax[2] };
    return assg__smcpid_envelope(&s->smc, k, s->eta, rb, yb, u_add);
}
#endif

int assg_aspid_init(assg_aspid_t *s, const assg_aspid_cfg_t *cfg)
{
    int st, i;
    assg_real_t lo[3], hi[3], k0[3];
    assg_coef_t sg[3], et[3];
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->magic = 0;
    st = assg__smcpid_cfg_check(&cfg->smc);
    if (st != ASSG_OK) {
        return st;
    }
    lo[0] = cfg->kp_min; hi[0] = cfg->kp_max; k0[0] = cfg->smc.kp;
    lo[1] = cfg->ki_min; hi[1] = cfg->ki_max; k0[1] = cfg->smc.ki;
    lo[2] = cfg->kd_min; hi[2] = cfg->kd_max; k0[2] = cfg->smc.kd;
    for (i = 0; i < 3; i++) {
        if (!assg__ok(lo[i]) || !assg__ok(hi[i]) || lo[i] < ASSG_R(0.0) ||
            lo[i] > k0[i] || k0[i] > hi[i]) {
            return ASSG_ERR_CONFIG;
        }
    }
    if (!assg__ok(cfg->eta_p) || !assg__ok(cfg->eta_i) || !assg__ok(cfg->eta_d) ||
        !assg__ok(cfg->leak) || !assg__ok(cfg->s_dead) ||
        cfg->eta_p < ASSG_C(0.0) || cfg->eta_i < ASSG_C(0.0) || cfg->eta_d < ASSG_C(0.0) ||
        cfg->leak < ASSG_C(0.0) || !(cfg->leak < ASSG_C(1.0)) || cfg->s_dead < ASSG_R(0.0)) {
        return ASSG_ERR_CONFIG;
    }
    /* the law: eq. 21 takes no sigma; sigma-modification needs 0 <= sigma < 1, and sigma > 0 for every
     * gain that adapts (eta > 0), else that gain could ratchet as under eq. 21 */
    if (cfg->law > ASSG_ASPID_LAW_SIGMA) {
        return ASSG_ERR_CONFIG;
    }
    sg[0] = cfg->sigma_p; sg[1] = cfg->sigma_i; sg[2] = cfg->sigma_d;
    et[0] = cfg->eta_p; et[1] = cfg->eta_i; et[2] = cfg->eta_d;
    for (i = 0; i < 3; i++) {
        if (!assg__ok(sg[i]) || sg[i] < ASSG_C(0.0) || !(sg[i] < ASSG_C(1.0)) ||
            (cfg->law == ASSG_ASPID_LAW_EQ21 && sg[i] != ASSG_C(0.0)) ||
            (cfg->law == ASSG_ASPID_LAW_SIGMA && et[i] > ASSG_C(0.0) && !(sg[i] > ASSG_C(0.0)))) {
            return ASSG_ERR_CONFIG;
        }
    }
    st = assg_smcpid_init(&s->smc, &cfg->smc);
    if (st != ASSG_OK) {
        return st;
    }
    for (i = 0; i < 3; i++) {
        s->k0[i] = k0[i];
        s->kmin[i] = lo[i];
        s->kmax[i] = hi[i];
    }
    s->eta[0] = cfg->eta_p;
    s->eta[1] = cfg->eta_i;
    s->eta[2] = cfg->eta_d;
    s->leak = cfg->leak;
    s->s_dead = cfg->s_dead;
    for (i = 0; i < 3; i++) {
        s->sigma[i] = sg[i];
    }
#if !ASSG_FIXED
    {
        float rb, yb;
        assg__loop_input_bounds(&s->smc.loop, &rb, &yb);
        if (assg__aspid_envelope(s, rb, yb, 0.0f) != ASSG_OK) {
            s->smc.magic = 0u;
            return ASSG_ERR_OVERFLOW;
        }
    }
#endif
    s->magic = ASSG_ASPID_MAGIC;
    return ASSG_OK;
}

int assg_aspid_reset(assg_aspid_t *s)
{
    int st;
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_ASPID_MAGIC) {
        return ASSG_ERR_STATE;
    }
    st = assg_smcpid_reset(&s->smc);
    s->smc.kp = assg_acc_from_real(s->k0[0]);
    s->smc.ki = assg_acc_from_real(s->k0[1]);
    s->smc.kd = assg_acc_from_real(s->k0[2]);
    return st;
}

/* k <- clamp(k + eta (S x) - leak (k - k0), kmin, kmax) */
static assg_acc_t aspid_update(const assg_aspid_t *s, int i, assg_acc_t k, assg_real_t sv,
                               assg_real_t x, assg_sat_t *sat)
{
#if ASSG_FIXED
    /*
     * eq. 21 with one range check.  Bounds by design: k is a gain the
     * instance wrote, assg_acc_from_real of a Q16.16 value (reset) or the clamp
     * below, so |k| <= 2^47, and |k0| <= 2^47; 0 <= eta < 2^31 and
     * 0 <= leak < 2^27 (validated by init: eta >= 0, 0 <= leak < 1).  Then:
     *   grad = S x exact, |grad| <= 2^62 (one SMULL); grad = gh 2^32 + gl;
     *   ph = gh eta (SMULL): the only term that can grow; if |ph| < 2^55,
     *   d = 32 ph + round(gl eta / 2^27) (UMULL, gl eta < 2^63), |d| < 2^60 + 2^36;
     *   k1 = k + d: |k1| < 2^60.1;  e = k1 - k0: |e| < 2^60.2, so |e >> 32| < 2^28.2;
     *   leak e / 2^27 = 32 (eh leak) + round(el leak / 2^27): |.| < 2^60.2;
     *   k1 - leak e: |.| < 2^61.2.
     * No intermediate reaches 2^63, so the unchecked arithmetic below gives the
     * same integers as the saturating assg_acc_* path (which then saturates
     * nowhere); |ph| >= 2^55 takes that path.
     */
    {
        const int64_t grad = (int64_t)sv * (int64_t)x;                        /* S * x */
        const int32_t gh = (int32_t)assg__asr64(grad, 32u);
        const uint32_t gl = (uint32_t)((uint64_t)grad & 0xFFFFFFFFu);
        const int32_t eta = s->eta[i];
        const int64_t ph = (int64_t)gh * eta;
        if ((uint64_t)ph + ((uint64_t)1 << 55) < ((uint64_t)1 << 56)) {      /* |ph| < 2^55 */
            const int64_t d = ph * 32 + (int64_t)(((uint64_t)gl * (uint32_t)eta + ((uint64_t)1 << 26)) >> 27);
            const int64_t k1 = k + d;                                         /* eq. 21 */
            const int64_t e = k1 - assg_acc_from_real(s->k0[i]);
            const int32_t eh = (int32_t)assg__asr64(e, 32u);
            const uint32_t el = (uint32_t)((uint64_t)e & 0xFFFFFFFFu);
            const uint32_t lk = (uint32_t)s->leak;
            const int64_t lt = (int64_t)eh * (int32_t)lk * 32 +
                               (int64_t)(((uint64_t)el * lk + ((uint64_t)1 << 26)) >> 27);
            const assg_acc_t lo = assg_acc_from_real(s->kmin[i]);
            const assg_acc_t hi = assg_acc_from_real(s->kmax[i]);
            k = k1 - lt;
            return (k < lo) ? lo : ((k > hi) ? hi : k);
        }
    }
#endif
    {
        const assg_acc_t grad = assg_acc_mac(ASSG_ACC_ZERO, sv, x, sat);        /* S * x */
        const assg_acc_t lo = assg_acc_from_real(s->kmin[i]);
        const assg_acc_t hi = assg_acc_from_real(s->kmax[i]);
        k = assg_acc_add(k, assg_acc_mul_coef(grad, s->eta[i], sat), sat);      /* eq. 21 */
        k = assg_acc_sub(k, assg_acc_mul_coef(assg_acc_sub(k, assg_acc_from_real(s->k0[i]), sat), s->leak, sat),
                         sat);
        /* projection into [lo, hi]; written so that it also holds a value that compares false (NaN) */
        if (!(k >= lo)) {
            k = lo;
        } else if (k > hi) {
            k = hi;
        }
        return k;
    }
}

/* sigma-modification (law 1): k <- clamp(k - sigma (k - k0), kmin, kmax); |k - k0| <= 2^48 (k and k0
 * inside the bounds), 0 < sigma < 1: no intermediate saturates, the result lies between k and k0 */
static assg_acc_t aspid_sigma(const assg_aspid_t *s, int i, assg_acc_t k, assg_sat_t *sat)
{
    const assg_acc_t lo = assg_acc_from_real(s->kmin[i]);
    const assg_acc_t hi = assg_acc_from_real(s->kmax[i]);
    k = assg_acc_sub(k, assg_acc_mul_coef(assg_acc_sub(k, assg_acc_from_real(s->k0[i]), sat), s->sigma[i], sat),
                     sat);
    if (!(k >= lo)) {
        k = lo;
    } else if (k > hi) {
        k = hi;
    }
    return k;
}

int assg__aspid_step_ex(assg_aspid_t *s, assg_real_t r, assg_real_t y, assg_real_t u_add,
                        int check_y, assg_real_t *u, assg_aspid_info_t *info)
{
    assg_smcpid_info_t si;
    assg_sat_t *sat;
    uint8_t adapted = 0;
    int st;
    if (s == NULL || u == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_ASPID_MAGIC) {
        *u = ASSG_R(0.0);
        return ASSG_ERR_STATE;
    }
    st = assg__smcpid_step_ex(&s->smc, r, y, u_add, check_y, u, &si, info != NULL);
    if (st != ASSG_OK) {
        return st;
    }
    sat = &s->smc.loop.sat;
    if (si.sat_dir == 0 && assg_abs(si.s, sat) > s->s_dead) {
        s->smc.kp = aspid_update(s, 0, s->smc.kp, si.s, si.e, sat);   /* eq. 21, kp */
        s->smc.ki = aspid_update(s, 1, s->smc.ki, si.s, si.ie, sat);  /* eq. 21, ki */
        s->smc.kd = aspid_update(s, 2, s->smc.kd, si.s, si.de, sat);  /* eq. 21, kd */
        adapted = 1;
    }
    /* law 1: on every step, adapting or not (sigma = 0 under eq. 21) */
    if (s->sigma[0] != ASSG_C(0.0)) {
        s->smc.kp = aspid_sigma(s, 0, s->smc.kp, sat);
    }
    if (s->sigma[1] != ASSG_C(0.0)) {
        s->smc.ki = aspid_sigma(s, 1, s->smc.ki, sat);
    }
    if (s->sigma[2] != ASSG_C(0.0)) {
        s->smc.kd = aspid_sigma(s, 2, s->smc.kd, sat);
    }
    if (info != NULL) {
        info->smc = si;
        info->kp_next = assg_acc_to_real(s->smc.kp, sat);
        info->ki_next = assg_acc_to_real(s->smc.ki, sat);
        info->kd_next = assg_acc_to_real(s->smc.kd, sat);
        info->adapted = adapted;
    }
    return ASSG_OK;
}

int assg_aspid_step(assg_aspid_t *s, assg_real_t r, assg_real_t y, assg_real_t *u, assg_aspid_info_t *info)
{
    return assg__aspid_step_ex(s, r, y, ASSG_R(0.0), 1, u, info);
}
