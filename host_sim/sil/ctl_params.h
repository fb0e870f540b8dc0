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

/* The controllers and their parameters are those of params/schema.toml, through the tables
 * firmware/tools/gen_schema.py generates from it (build/fw-gen/ctl_schema.h):
 * CTL_SCHEMA_CONTROLLERS gives the kinds, CTL_SCHEMA_PARAMS every key with its range and users. */
#include "ctl_schema.h"

typedef enum {
#define SIL_X_KIND(NAME, name) SIL_CTL_##NAME,
    CTL_SCHEMA_CONTROLLERS(SIL_X_KIND)
#undef SIL_X_KIND
    SIL_CTL_COUNT
} sil_ctl_kind_t;

typedef enum {
#define SIL_X_ENUM(id, sec, key, lo, hi, users, type) SIL_P_##id,
    CTL_SCHEMA_PARAMS(SIL_X_ENUM)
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

/* a controller's name ("pid", ...: CTL_SCHEMA_CONTROLLERS) -> kind; -1 if unknown */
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
int sil_ctl_params_to_pid_ff(const sil_ctl_params_t *p, uint32_t dt_us, assg_pid_ff_cfg_t *c, char *err,
                             size_t errlen);
int sil_ctl_params_to_assg_ff(const sil_ctl_params_t *p, uint32_t dt_us, assg_ff_cfg_t *c, char *err, size_t errlen);
int sil_ctl_params_to_adrc(const sil_ctl_params_t *p, uint32_t dt_us, assg_adrc_cfg_t *c, char *err, size_t errlen);
int sil_ctl_params_to_smithpid(const sil_ctl_params_t *p, uint32_t dt_us, assg_smithpid_cfg_t *c, char *err,
                               size_t errlen);

#endif /* SIL_CTL_PARAMS_H */
