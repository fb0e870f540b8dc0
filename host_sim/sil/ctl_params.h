/*
 * Controller parameter files of the SIL (host only): one INI file per
 * controller, in the SIL's units (positions mm, speeds rpm, time s).  Every
 * key is required; unknown sections and keys, values that do not parse,
 * values out of range and sections the controller does not use are errors
 * naming file:line and the key.
 */
#ifndef SIL_CTL_PARAMS_H
#define SIL_CTL_PARAMS_H

#include <stddef.h>
#include "assg/assg.h"

typedef enum { SIL_CTL_PID = 0, SIL_CTL_FPID, SIL_CTL_SMCPID, SIL_CTL_ASSG, SIL_CTL_COUNT } sil_ctl_kind_t;

/* X(id, section, key, lo, hi, users) ; users: P pid, F fpid, S smcpid, A assg */
#define SIL_U_P 1u
#define SIL_U_F 2u
#define SIL_U_S 4u
#define SIL_U_A 8u
#define SIL_U_ALL 15u
#define SIL_CTL_PARAMS(X)                                                                   \
    X(U_MAX,      "loop", "u_max_rpm",        1.0,    3000.0, SIL_U_ALL)                   \
    X(D_TAU,      "loop", "d_tau_s",          0.0,    1.0,    SIL_U_ALL)                   \
    X(D_W,        "loop", "d_ref_weight",     0.0,    1.0,    SIL_U_ALL)                   \
    X(Y_MIN,      "loop", "y_min_mm",         -100.0, 600.0,  SIL_U_ALL)                   \
    X(Y_MAX,      "loop", "y_max_mm",         -100.0, 600.0,  SIL_U_ALL)                   \
    X(KP,         "pid",  "kp",               0.0,    10000.0, SIL_U_ALL)                  \
    X(KI,         "pid",  "ki",               0.0,    10000.0, SIL_U_ALL)                  \
    X(KD,         "pid",  "kd",               0.0,    1000.0, SIL_U_ALL)                   \
    X(I_MAX,      "pid",  "i_max_rpm",        0.0,    3000.0, SIL_U_P | SIL_U_F)           \
    X(F_ESCALE,   "fpid", "e_scale_mm",       1e-3,   1000.0, SIL_U_F)                     \
    X(F_DESCALE,  "fpid", "de_scale_mm_s",    1e-3,   10000.0, SIL_U_F)                    \
    X(F_DKP,      "fpid", "dkp_max",          0.0,    10000.0, SIL_U_F)                    \
    X(F_DKI,      "fpid", "dki_max",          0.0,    10000.0, SIL_U_F)                    \
    X(F_DKD,      "fpid", "dkd_max",          0.0,    1000.0, SIL_U_F)                     \
    X(C1,         "smc",  "c1",               1e-3,   10000.0, SIL_U_S | SIL_U_A)          \
    X(C0,         "smc",  "c0",               1e-3,   30000.0, SIL_U_S | SIL_U_A)          \
    X(KMAX,       "smc",  "k_max_rpm",        0.0,    3000.0, SIL_U_S | SIL_U_A)           \
    X(BETA,       "smc",  "beta",             1e-3,   10000.0, SIL_U_S | SIL_U_A)          \
    X(ILIM,       "smc",  "integ_limit_mm_times_s", 1e-3,   10000.0, SIL_U_S | SIL_U_A)          \
    X(ETA_P,      "adapt", "eta_p",           0.0,    15.0,   SIL_U_A)                     \
    X(ETA_I,      "adapt", "eta_i",           0.0,    15.0,   SIL_U_A)                     \
    X(ETA_D,      "adapt", "eta_d",           0.0,    15.0,   SIL_U_A)                     \
    X(KP_MIN,     "adapt", "kp_min",          0.0,    10000.0, SIL_U_A)                    \
    X(KP_MAX,     "adapt", "kp_max",          0.0,    10000.0, SIL_U_A)                    \
    X(KI_MIN,     "adapt", "ki_min",          0.0,    10000.0, SIL_U_A)                    \
    X(KI_MAX,     "adapt", "ki_max",          0.0,    10000.0, SIL_U_A)                    \
    X(KD_MIN,     "adapt", "kd_min",          0.0,    1000.0, SIL_U_A)                     \
    X(KD_MAX,     "adapt", "kd_max",          0.0,    1000.0, SIL_U_A)                     \
    X(S_DEAD,     "adapt", "s_dead",          0.0,    10000.0, SIL_U_A)                    \
    X(LEAK,       "adapt", "leak",            0.0,    0.999,  SIL_U_A)                     \
    X(G1_N,       "sgp",  "gm1_n",            4.0,    16.0,   SIL_U_A)                     \
    X(G1_LEVEL,   "sgp",  "gm1_level_mm",     1e-3,   10000.0, SIL_U_A)                    \
    X(G2_N,       "sgp",  "gm2_n",            4.0,    16.0,   SIL_U_A)                     \
    X(G2_LEVEL,   "sgp",  "gm2_level_mm",     1e-3,   10000.0, SIL_U_A)                    \
    X(DELTA_MIN,  "sgp",  "delta_min",        0.01,   32.0,   SIL_U_A)                     \
    X(DELTA_MAX,  "sgp",  "delta_max",        0.01,   32.0,   SIL_U_A)                     \
    X(DELTA_INIT, "sgp",  "delta_init",       0.01,   32.0,   SIL_U_A)                     \
    X(GAMMA_ES,   "sgp",  "gamma_es",         0.0,    0.999,  SIL_U_A)                     \
    X(GAMMA_S,    "sgp",  "gamma_s",          0.0,    0.999,  SIL_U_A)                     \
    X(GAMMA_M,    "sgp",  "gamma_m",          0.0,    0.999,  SIL_U_A)                     \
    X(GAMMA_L,    "sgp",  "gamma_l",          0.0,    0.999,  SIL_U_A)                     \
    X(S_ESCALE,   "sgp",  "e_scale_mm",       1e-3,   1000.0, SIL_U_A)                     \
    X(S_DESCALE,  "sgp",  "de_scale_mm_s",    1e-3,   10000.0, SIL_U_A)                    \
    X(S_RSCALE,   "sgp",  "r_scale_mm",       1e-3,   1000.0, SIL_U_A)                     \
    X(S_DRSCALE,  "sgp",  "dr_scale_mm_s",    1e-3,   10000.0, SIL_U_A)                    \
    X(S_DETAU,    "sgp",  "de_tau_s",         0.0,    1.0,    SIL_U_A)                     \
    X(K_SG,       "sgp",  "k_sg",             -1000.0, 1000.0, SIL_U_A)                    \
    X(COMP_LIM,   "sgp",  "comp_limit_rpm",   0.0,    3000.0, SIL_U_A)                     \
    X(PREVIEW,    "sgp",  "preview",          0.0,    1.0,    SIL_U_A)                     \
    X(PRED_W,     "sgp",  "pred_weight",      0.0,    1.0,    SIL_U_A)

typedef enum {
#define SIL_X_ENUM(id, sec, key, lo, hi, users) SIL_P_##id,
    SIL_CTL_PARAMS(SIL_X_ENUM)
#undef SIL_X_ENUM
    SIL_P_COUNT
} sil_param_id_t;

typedef struct {
    sil_ctl_kind_t kind;
    double v[SIL_P_COUNT];         /* values in file units */
    unsigned char seen[SIL_P_COUNT];
    int line[SIL_P_COUNT];         /* the value's line in the file (0: not from the file) */
    const char *set_arg[SIL_P_COUNT]; /* the --set option that gave it last (NULL: the file) */
    char path[256];                /* the file */
} sil_ctl_params_t;

/* "pid" | "fpid" | "smcpid" | "assg" -> kind; -1 if unknown */
int sil_ctl_kind_from_name(const char *name);
const char *sil_ctl_kind_name(sil_ctl_kind_t kind);

/* Load FILE for the controller KIND. 0 on success, else -1 with a message "file:line: ..." in err. */
int sil_ctl_params_load(const char *path, sil_ctl_kind_t kind, sil_ctl_params_t *out, char *err, size_t errlen);
/* Apply "section.key=value" (for --set); same checks as the file.  assignment must
 * outlive p (errors about the value name it). */
int sil_ctl_params_set(sil_ctl_params_t *p, const char *assignment, char *err, size_t errlen);
/* Cross-field checks and conversion into the library's configuration (float or fixed build);
 * errors name where the value came from: "file:line: [section] key: ..." or "--set ...: [section] key: ...". */
int sil_ctl_params_to_pid(const sil_ctl_params_t *p, uint32_t dt_us, assg_pid_cfg_t *c, char *err, size_t errlen);
int sil_ctl_params_to_fpid(const sil_ctl_params_t *p, uint32_t dt_us, assg_fpid_cfg_t *c, char *err, size_t errlen);
int sil_ctl_params_to_smcpid(const sil_ctl_params_t *p, uint32_t dt_us, assg_smcpid_cfg_t *c, char *err, size_t errlen);
int sil_ctl_params_to_assg(const sil_ctl_params_t *p, uint32_t dt_us, assg_ctrl_cfg_t *c, char *err, size_t errlen);

#endif /* SIL_CTL_PARAMS_H */
