# The SIL harness: build/host/assg_sil (float build of the library) and
# build/host/assg_sil-fixed (Q-format build), from the same sources.
# [trajectory] limiter = ecu runs the ECU's reference generator and limiter (host_sim/sil/sil_limiter.c);
# the controller configurations come from the ECU's mapping of its pages (firmware/app/ecu_ctl_cfg.c)
SIL_FW_SRC := firmware/app/ecu_ref.c firmware/app/ecu_params.c firmware/app/ecu_ctl_cfg.c
SIL_FW_INC := -Ifirmware/app -Ifirmware/hal -I$(FW_GEN)
SIL_SRC := $(sort $(wildcard host_sim/sil/*.c)) $(SIL_FW_SRC)
SIL_HDR := $(wildcard host_sim/sil/*.h) $(wildcard host_sim/include/sim/*.h) $(wildcard lib/assg/include/assg/*.h) \
           firmware/app/ecu_ref.h firmware/app/ecu_params.h firmware/app/ecu_ctl_cfg.h firmware/app/ecu_num.h $(FW_GEN)/ecu_param_defaults.h \
           $(FW_GEN)/ctl_schema.h
SIL_BIN := $(BUILD)/host/assg_sil
SIL_BIN_FIXED := $(BUILD)/host/assg_sil-fixed

$(SIL_BIN): $(SIL_SRC) $(SIL_HDR) $(gcc-float_LIB) $(gcc-float_SIM)
	@mkdir -p $(@D)
	@echo "  LD $@"
	$(Q)$(CC) $(WARN) -O2 -D_POSIX_C_SOURCE=200809L $(INC) -Ihost_sim/sil $(SIL_FW_INC) $(SIL_SRC) $(gcc-float_SIM) $(gcc-float_LIB) -lm -o $@

$(SIL_BIN_FIXED): $(SIL_SRC) $(SIL_HDR) $(gcc-fixed_LIB) $(gcc-float_SIM)
	@mkdir -p $(@D)
	@echo "  LD $@"
	$(Q)$(CC) $(WARN) -O2 -D_POSIX_C_SOURCE=200809L -DASSG_FIXED=1 $(INC) -Ihost_sim/sil $(SIL_FW_INC) $(SIL_SRC) $(gcc-float_SIM) $(gcc-fixed_LIB) -lm -o $@

.PHONY: sil-bin
sil-bin: $(SIL_BIN) $(SIL_BIN_FIXED) ## the SIL runners build/host/assg_sil and build/host/assg_sil-fixed
all: sil-bin

# The paper's comparison (Table 4, Figs. 6-16) on our plant, and the tools
# around it (tools/assg_tools, run from the source tree).
TOOLS_PY := PYTHONPATH=$(CURDIR)/tools $(PYTHON)

.PHONY: sil tune sweep
sil: deps sil-bin ## the paper comparison (Table 4, figures) on the committed parameters, to results/
	$(Q)$(TOOLS_PY) -m assg_tools.sil_report --bin $(SIL_BIN) --out results

# Re-tunes every controller with the same procedure and budget and rewrites params/ctl_*.ini;
# CONTROLLER=NAME (or a quoted list) tunes only those, TUNE_BUDGET=N caps the evaluations of each,
# PLANT=FILE tunes for another plant file (your actuator's, e.g. the one assg-ident wrote).
CONTROLLER ?=
TUNE_BUDGET ?=
PLANT ?=
tune: deps sil-bin ## re-tunes every controller (CONTROLLER=NAME: one; TUNE_BUDGET=N; PLANT=FILE), rewrites params/ctl_*.ini
	$(Q)$(TOOLS_PY) -m assg_tools.tune --bin $(SIL_BIN) --out params $(if $(strip $(CONTROLLER)),--controllers $(CONTROLLER)) \
	    $(if $(strip $(TUNE_BUDGET)),--budget $(TUNE_BUDGET)) $(if $(strip $(PLANT)),--plant $(PLANT))

# issue 20's goal, a benchmark: PID_FF <= 0.5 x PID's RMSE on both trajectories (results/goal_pid_ff.*)
.PHONY: goal-bench
goal-bench: deps sil-bin ## issue 20's goal: PID_FF against PID on both trajectories, results/goal_pid_ff.{md,json}
	$(Q)$(TOOLS_PY) scripts/goal_bench.py --bin $(SIL_BIN) --out results

SWEEP_N ?= 200
sweep: deps sil-bin ## robustness sweep over randomised plants (SWEEP_N=200), results/sweep.*
	$(Q)$(TOOLS_PY) -m assg_tools.sweep --bin $(SIL_BIN) --n $(SWEEP_N) --out results
