# The independent reference model of the ASSG step (tests/python/assg_model.py,
# docs/notes/assg_model.md) and the C driver it is compared with.
#
#   make model-trace   build $(BUILD)/host/assg_trace (float) and assg_trace-fixed
#
# test-python needs both drivers for tests/python/test_assg_model.py, and the
# float SIL (mk/sil.mk), whose closed-loop run supplies the measurement; their
# paths are passed to pytest in ASSG_TRACE, ASSG_TRACE_FIXED and ASSG_SIL.

ASSG_TRACE := $(BUILD)/host/assg_trace
ASSG_TRACE_FIXED := $(BUILD)/host/assg_trace-fixed
ASSG_TRACE_SRC := tests/tools/assg_trace.c host_sim/sil/ctl_params.c firmware/app/ecu_ctl_cfg.c
ASSG_TRACE_HDR := host_sim/sil/ctl_params.h $(FW_GEN)/ctl_schema.h $(FW_GEN)/ecu_param_defaults.h $(wildcard firmware/app/*.h) $(wildcard lib/assg/include/assg/*.h) $(wildcard host_sim/include/sim/*.h)

$(ASSG_TRACE): $(ASSG_TRACE_SRC) $(ASSG_TRACE_HDR) $(gcc-float_LIB) $(gcc-float_SIM)
	@mkdir -p $(@D)
	@echo "  LD $@"
	$(Q)$(CC) $(WARN) -O2 $(INC) -Ihost_sim/sil $(FW_INC) $(ASSG_TRACE_SRC) $(gcc-float_SIM) $(gcc-float_LIB) -lm -o $@

$(ASSG_TRACE_FIXED): $(ASSG_TRACE_SRC) $(ASSG_TRACE_HDR) $(gcc-fixed_LIB) $(gcc-float_SIM)
	@mkdir -p $(@D)
	@echo "  LD $@"
	$(Q)$(CC) $(WARN) -O2 -DASSG_FIXED=1 $(INC) -Ihost_sim/sil $(FW_INC) $(ASSG_TRACE_SRC) $(gcc-float_SIM) $(gcc-fixed_LIB) -lm -o $@

.PHONY: model-trace
model-trace: $(ASSG_TRACE) $(ASSG_TRACE_FIXED)

test-python: $(ASSG_TRACE) $(ASSG_TRACE_FIXED) $(BUILD)/host/assg_sil
test-python: export ASSG_SIL := $(abspath $(BUILD)/host/assg_sil)
test-python: export ASSG_TRACE := $(abspath $(ASSG_TRACE))
test-python: export ASSG_TRACE_FIXED := $(abspath $(ASSG_TRACE_FIXED))
