# The CAN protocol: the DBC (firmware/can/assg.dbc, the single source of truth),
# the C codec cantools generates from it, and the fuzzing of the frame handler.
# Included by the top-level Makefile after mk/firmware.mk.
#
#   make can-gen     regenerate firmware/can/gen/assg_can.[ch] from the DBC with the
#                    pinned cantools of the venv (commit the result); the test
#                    tests/python/test_can_codegen.py fails when they drift apart
#   make fuzz        libFuzzer (clang, ASan + UBSan) on ecu_proto_rx for FUZZ_RUNS
#                    inputs (default 1,000,000), starting from tests/fuzz/corpus, and
#                    on the INI reader for FUZZ_INI_S seconds (make fuzz-ini), and
#                    on the controller library's API (one target per controller and
#                    build, tests/fuzz/fuzz_ctl.c) for FUZZ_LIB_LONG seconds each
#   make fuzz-short  what make test runs of the frame handler and the controllers: the
#                    same with FUZZ_LIB_SHORT seconds each
#   make fuzz-ini-quick  the INI fuzzer for 15 s (a suite of make test)
#
# Variables: FUZZ_RUNS, FUZZ_JOBS (parallel fuzzing processes, default 1), FUZZ_INI_S,
# FUZZ_LIB_SHORT, FUZZ_LIB_LONG.

CANTOOLS   := $(dir $(PYTHON))cantools
CAN_DBC    := firmware/can/assg.dbc
CAN_GEN    := firmware/can/gen
# --no-floating-point-numbers: no double arithmetic on the targets; the handler
# scales the raw values itself (ecu_proto.c)
CAN_GENOPT := --database-name assg_can --no-floating-point-numbers

.PHONY: can-gen fuzz fuzz-proto fuzz-lib fuzz-lib-short fuzz-short
can-gen: venv ## regenerates the CAN codec from firmware/can/assg.dbc (pinned cantools)
	$(Q)$(CANTOOLS) generate_c_source $(CAN_GENOPT) $(CAN_DBC) -o $(CAN_GEN)

# ---- fuzzing ----------------------------------------------------------------------------
FUZZ_RUNS ?= 1000000
FUZZ_JOBS ?= 1
FUZZ_DIR  := $(BUILD)/fuzz
FUZZ_BIN  := $(FUZZ_DIR)/fuzz_proto
FUZZ_CFL  := -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -DASSG_FIXED=1

$(FUZZ_BIN): tests/fuzz/fuzz_proto.c tests/fuzz/fuzz_hal.h $(FW_APP_ALL) $(FW_HDR) $(LIB_SRC_fixed) $(LIB_HDR)
	@mkdir -p $(@D)
	@echo "  LD [libFuzzer] $@"
	$(Q)$(CLANG) $(WARN) $(FUZZ_CFL) $(INC) $(FW_INC) $< $(FW_APP_ALL) $(LIB_SRC_fixed) -lm -o $@

# The INI reader of every parameter file and the loaders behind it (tests/fuzz/fuzz_ini.c):
# FUZZ_INI_S seconds (make fuzz: 300), a short run in make test (fuzz-ini-quick, 15 s).
FUZZ_INI_S   ?= 300
FUZZ_INI_BIN := $(FUZZ_DIR)/fuzz_ini
FUZZ_INI_SRC := host_sim/src/ini_lines.c host_sim/src/eha_params_ini.c host_sim/src/eha_plant.c \
                host_sim/sil/scenario.c host_sim/sil/ctl_params.c firmware/app/ecu_ctl_cfg.c
FUZZ_INI_CFL := -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -D_POSIX_C_SOURCE=200809L

$(FUZZ_INI_BIN): tests/fuzz/fuzz_ini.c $(FUZZ_INI_SRC) $(wildcard host_sim/sil/*.h host_sim/include/sim/*.h) $(LIB_SRC_float) $(LIB_HDR) \
                 $(BUILD)/fw-gen/ctl_schema.h $(BUILD)/fw-gen/ecu_param_defaults.h $(wildcard firmware/app/*.h)
	@mkdir -p $(@D)
	@echo "  LD [libFuzzer] $@"
	$(Q)$(CLANG) $(WARN) $(FUZZ_INI_CFL) $(INC) -Ihost_sim/sil -Ifirmware/app -Ifirmware/hal -I$(BUILD)/fw-gen $< $(FUZZ_INI_SRC) $(LIB_SRC_float) -lm -o $@

# $(1): seconds
define fuzz_ini_run
	@mkdir -p $(FUZZ_DIR)/corpus-ini
	@echo "  FUZZ $(FUZZ_INI_BIN): $(1) s (corpus tests/fuzz/corpus-ini, new inputs in $(FUZZ_DIR)/corpus-ini)"
	$(Q)cd $(FUZZ_DIR) && ./fuzz_ini -max_total_time=$(1) -max_len=8192 -print_final_stats=1 \
	  -artifact_prefix=$(CURDIR)/$(FUZZ_DIR)/ini- corpus-ini $(CURDIR)/tests/fuzz/corpus-ini 2>&1 | \
	  grep -E "^#[0-9]+.*(DONE|INITED)|^stat::number_of_executed_units|ERROR|SUMMARY|crash|Done" ; \
	  test $${PIPESTATUS[0]} -eq 0
endef

.PHONY: fuzz-ini fuzz-ini-quick
fuzz-ini: $(FUZZ_INI_BIN) ## libFuzzer on the INI reader and the scenario/controller/plant loaders (FUZZ_INI_S=300)
	$(call fuzz_ini_run,$(FUZZ_INI_S))
fuzz-ini-quick: $(FUZZ_INI_BIN) ## the INI fuzzer for 15 s (in make test)
	$(call fuzz_ini_run,15)

fuzz-proto: $(FUZZ_BIN) ## libFuzzer on the CAN frame handler alone (FUZZ_RUNS=1000000)
	@mkdir -p $(FUZZ_DIR)/corpus
	@echo "  FUZZ $(FUZZ_BIN): $(FUZZ_RUNS) inputs (corpus tests/fuzz/corpus, new inputs in $(FUZZ_DIR)/corpus)"
	$(Q)cd $(FUZZ_DIR) && ./fuzz_proto -runs=$(FUZZ_RUNS) -max_len=256 -print_final_stats=1 \
	  -artifact_prefix=$(CURDIR)/$(FUZZ_DIR)/ corpus $(CURDIR)/tests/fuzz/corpus 2>&1 | \
	  grep -E "^#[0-9]+.*(pulse|DONE|INITED)|^stat::|ERROR|SUMMARY|crash|Done" ; \
	  test $${PIPESTATUS[0]} -eq 0

# ---- the controller library's API: one target per controller and build (tests/fuzz/fuzz_ctl.c) ----
# The fixed build's targets link a float shadow of the library for the agreement check: the float
# build's adapter, library and test configuration in one relocatable object whose global symbols
# are renamed to f32_* (objcopy --redefine-syms), so that both builds live in one program.
FUZZ_CTLS     := pid fpid smcpid aspid assg adrc smithpid pid_ff assg_ff
FUZZ_CTL_pid  := FZ_PID
FUZZ_CTL_pid_ff := FZ_PID_FF
FUZZ_CTL_assg_ff := FZ_ASSG_FF
FUZZ_CTL_fpid := FZ_FPID
FUZZ_CTL_smcpid := FZ_SMCPID
FUZZ_CTL_aspid := FZ_ASPID
FUZZ_CTL_assg := FZ_ASSG
FUZZ_CTL_adrc := FZ_ADRC
FUZZ_CTL_smithpid := FZ_SMITHPID
FUZZ_LIB_BINS := $(foreach c,$(FUZZ_CTLS),$(FUZZ_DIR)/fuzz_$(c)_float $(FUZZ_DIR)/fuzz_$(c)_fixed)
FUZZ_LIB_CFL  := -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
FUZZ_LIB_DEP  := tests/fuzz/fuzz_ctl.h tests/support/assg_test_cfg.h $(LIB_HDR)
FUZZ_SHADOW   := $(FUZZ_DIR)/shadow/f32_shadow.o
# seconds per target: the short run of make test and the long one of make fuzz; the fixed targets that also
# check the agreement with the float build (pid, fpid, smcpid, aspid, assg) get FUZZ_LIB_SHORT_FIXED in the
# short run (a planted error of the fixed path is found within it in most runs: docs/controller.md), the
# others FUZZ_LIB_SHORT
FUZZ_LIB_SHORT ?= 4
FUZZ_LIB_SHORT_FIXED ?= 20
FUZZ_LIB_LONG  ?= 120

# the adapter, the test configuration and the library, compiled once per build (instrumented, not linked)
FUZZ_OBJ_SRC := tests/fuzz/fuzz_ctl_api.c tests/support/assg_test_cfg.c
define FUZZ_OBJS
$(FUZZ_DIR)/obj-$(1)/objs.a: $(FUZZ_OBJ_SRC) $(LIB_SRC_$(1)) $(FUZZ_LIB_DEP)
	@rm -rf $$(@D) && mkdir -p $$(@D)
	@echo "  AR [libFuzzer objects, $(1)] $$@"
	$(Q)for f in $(FUZZ_OBJ_SRC) $(LIB_SRC_$(1)); do \
	  $(CLANG) $(WARN) -O1 -g -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined \
	    -DASSG_FIXED=$(2) $(LIB_INC) -Itests/support -Itests/fuzz -c $$$$f -o $$(@D)/$$$$(basename $$$$f .c).o || exit 1; \
	done
	$(Q)ar rcs $$@ $$(@D)/*.o
endef
$(eval $(call FUZZ_OBJS,float,0))
$(eval $(call FUZZ_OBJS,fixed,1))

$(FUZZ_SHADOW): $(FUZZ_DIR)/obj-float/objs.a
	@mkdir -p $(@D)
	@echo "  LD -r [float shadow, f32_*] $@"
	$(Q)ld -r -o $(@D)/raw.o --whole-archive $< --no-whole-archive
	$(Q)nm -g --defined-only $(@D)/raw.o | awk '{print $$3, "f32_" $$3}' > $(@D)/syms.txt
	$(Q)objcopy --redefine-syms=$(@D)/syms.txt $(@D)/raw.o $@

$(FUZZ_DIR)/fuzz_%_float: tests/fuzz/fuzz_ctl.c $(FUZZ_DIR)/obj-float/objs.a
	@echo "  LD [libFuzzer] $@"
	$(Q)$(CLANG) $(WARN) $(FUZZ_LIB_CFL) -DASSG_FIXED=0 -DFUZZ_CTL=$(FUZZ_CTL_$*) $(LIB_INC) -Itests/support \
	  -Itests/fuzz $< $(FUZZ_DIR)/obj-float/objs.a -lm -o $@

$(FUZZ_DIR)/fuzz_%_fixed: tests/fuzz/fuzz_ctl.c $(FUZZ_DIR)/obj-fixed/objs.a $(FUZZ_SHADOW)
	@echo "  LD [libFuzzer] $@"
	$(Q)$(CLANG) $(WARN) $(FUZZ_LIB_CFL) -DASSG_FIXED=1 -DFUZZ_CTL=$(FUZZ_CTL_$*) $(LIB_INC) -Itests/support \
	  -Itests/fuzz $< $(FUZZ_DIR)/obj-fixed/objs.a $(FUZZ_SHADOW) -lm -o $@

# run every controller target for $(1) seconds each (corpus per target in $(FUZZ_DIR)/corpus_*)
define FUZZ_LIB_RUN
	$(Q)fail=0; for b in $(FUZZ_LIB_BINS); do n=$$(basename $$b); mkdir -p $(FUZZ_DIR)/corpus_$$n; \
	  t=$(1); case $$n in fuzz_pid_fixed|fuzz_fpid_fixed|fuzz_smcpid_fixed|fuzz_aspid_fixed|fuzz_assg_fixed) t=$(2);; esac; \
	  echo "  FUZZ $$b: $$t s"; \
	  ( cd $(FUZZ_DIR) && ./$$n -max_total_time=$$t -max_len=1024 -print_final_stats=1 \
	    -artifact_prefix=$(CURDIR)/$(FUZZ_DIR)/$$n- corpus_$$n 2>&1 | \
	    grep -E "^#[0-9]+.*DONE|^stat::number_of_executed_units|^fuzz_ctl|ERROR|SUMMARY|crash|Done" ; \
	    test $${PIPESTATUS[0]} -eq 0 ) || { echo "*** FAILED: $$n"; fail=1; }; \
	done; exit $$fail
endef

fuzz-lib-short: $(FUZZ_LIB_BINS) ## the controller fuzz targets, FUZZ_LIB_SHORT (4) s each, the fixed ones that check agreement FUZZ_LIB_SHORT_FIXED (20) s (part of make test)
	$(call FUZZ_LIB_RUN,$(FUZZ_LIB_SHORT),$(FUZZ_LIB_SHORT_FIXED))
fuzz-lib: $(FUZZ_LIB_BINS) ## the controller fuzz targets, FUZZ_LIB_LONG (120) s each
	$(call FUZZ_LIB_RUN,$(FUZZ_LIB_LONG),$(FUZZ_LIB_LONG))

# make test: the frame handler as before and the short run of the controllers; make fuzz: the long one
fuzz-short: fuzz-proto fuzz-xcp-short fuzz-lib-short ## the fuzzing of make test: the frame handler (FUZZ_RUNS), the XCP slave (5 s) and the controllers' short run
fuzz: fuzz-proto fuzz-xcp fuzz-lib fuzz-ini ## libFuzzer: the CAN frame handler (FUZZ_RUNS=1000000), each controller target FUZZ_LIB_LONG s, the INI reader FUZZ_INI_S s
