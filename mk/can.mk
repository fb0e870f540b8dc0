# The CAN protocol: the DBC (firmware/can/assg.dbc, the single source of truth),
# the C codec cantools generates from it, and the fuzzing of the frame handler.
# Included by the top-level Makefile after mk/firmware.mk.
#
#   make can-gen     regenerate firmware/can/gen/assg_can.[ch] from the DBC with the
#                    pinned cantools of the venv (commit the result); the test
#                    tests/python/test_can_codegen.py fails when they drift apart
#   make fuzz        libFuzzer (clang, ASan + UBSan) on ecu_proto_rx for FUZZ_RUNS
#                    inputs (default 1,000,000), starting from tests/fuzz/corpus, and
#                    on the INI reader for FUZZ_INI_S seconds (make fuzz-ini)
#   make fuzz-ini-quick  the INI fuzzer for 15 s (a suite of make test)
#
# Variables: FUZZ_RUNS, FUZZ_JOBS (parallel fuzzing processes, default 1), FUZZ_INI_S.

CANTOOLS   := $(dir $(PYTHON))cantools
CAN_DBC    := firmware/can/assg.dbc
CAN_GEN    := firmware/can/gen
# --no-floating-point-numbers: no double arithmetic on the targets; the handler
# scales the raw values itself (ecu_proto.c)
CAN_GENOPT := --database-name assg_can --no-floating-point-numbers

.PHONY: can-gen fuzz
can-gen: venv ## regenerates the CAN codec from firmware/can/assg.dbc (pinned cantools)
	$(Q)$(CANTOOLS) generate_c_source $(CAN_GENOPT) $(CAN_DBC) -o $(CAN_GEN)

# ---- fuzzing ----------------------------------------------------------------------------
FUZZ_RUNS ?= 1000000
FUZZ_JOBS ?= 1
FUZZ_DIR  := $(BUILD)/fuzz
FUZZ_BIN  := $(FUZZ_DIR)/fuzz_proto
FUZZ_CFL  := -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -DASSG_FIXED=1

$(FUZZ_BIN): tests/fuzz/fuzz_proto.c $(FW_APP_ALL) $(FW_HDR) $(LIB_SRC_fixed) $(LIB_HDR)
	@mkdir -p $(@D)
	@echo "  LD [libFuzzer] $@"
	$(Q)$(CLANG) $(WARN) $(FUZZ_CFL) $(INC) $(FW_INC) $< $(FW_APP_ALL) $(LIB_SRC_fixed) -lm -o $@

# The INI reader of every parameter file and the loaders behind it (tests/fuzz/fuzz_ini.c):
# FUZZ_INI_S seconds (make fuzz: 300), a short run in make test (fuzz-ini-quick, 15 s).
FUZZ_INI_S   ?= 300
FUZZ_INI_BIN := $(FUZZ_DIR)/fuzz_ini
FUZZ_INI_SRC := host_sim/src/ini_lines.c host_sim/src/eha_params_ini.c host_sim/src/eha_plant.c \
                host_sim/sil/scenario.c host_sim/sil/ctl_params.c
FUZZ_INI_CFL := -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -D_POSIX_C_SOURCE=200809L

$(FUZZ_INI_BIN): tests/fuzz/fuzz_ini.c $(FUZZ_INI_SRC) $(wildcard host_sim/sil/*.h host_sim/include/sim/*.h) $(LIB_SRC_float) $(LIB_HDR)
	@mkdir -p $(@D)
	@echo "  LD [libFuzzer] $@"
	$(Q)$(CLANG) $(WARN) $(FUZZ_INI_CFL) $(INC) -Ihost_sim/sil $< $(FUZZ_INI_SRC) $(LIB_SRC_float) -lm -o $@

# $(1): seconds
define fuzz_ini_run
	@mkdir -p $(FUZZ_DIR)/corpus-ini
	@echo "  FUZZ $(FUZZ_INI_BIN): $(1) s (corpus tests/fuzz/corpus-ini, new inputs in $(FUZZ_DIR)/corpus-ini)"
	$(Q)cd $(FUZZ_DIR) && ./fuzz_ini -max_total_time=$(1) -max_len=8192 -print_final_stats=1 \
	  -artifact_prefix=$(CURDIR)/$(FUZZ_DIR)/ini- corpus-ini $(CURDIR)/tests/fuzz/corpus-ini 2>&1 | \
	  grep -E "^#[0-9]+.*(DONE|INITED)|^stat::number_of_executed_units|ERROR|SUMMARY|crash|Done" ; \
	  test $${PIPESTATUS[0]} -eq 0
endef

.PHONY: fuzz-ini fuzz-ini-quick fuzz-proto
fuzz-ini: $(FUZZ_INI_BIN) ## libFuzzer on the INI reader and the scenario/controller/plant loaders (FUZZ_INI_S=300)
	$(call fuzz_ini_run,$(FUZZ_INI_S))
fuzz-ini-quick: $(FUZZ_INI_BIN) ## the INI fuzzer for 15 s (in make test)
	$(call fuzz_ini_run,15)

fuzz: fuzz-proto fuzz-ini ## libFuzzer on the CAN frame handler (FUZZ_RUNS=1000000) and the INI reader (FUZZ_INI_S=300)
fuzz-proto: $(FUZZ_BIN) ## libFuzzer on the CAN frame handler (FUZZ_RUNS=1000000)
	@mkdir -p $(FUZZ_DIR)/corpus
	@echo "  FUZZ $(FUZZ_BIN): $(FUZZ_RUNS) inputs (corpus tests/fuzz/corpus, new inputs in $(FUZZ_DIR)/corpus)"
	$(Q)cd $(FUZZ_DIR) && ./fuzz_proto -runs=$(FUZZ_RUNS) -max_len=256 -print_final_stats=1 \
	  -artifact_prefix=$(CURDIR)/$(FUZZ_DIR)/ corpus $(CURDIR)/tests/fuzz/corpus 2>&1 | \
	  grep -E "^#[0-9]+.*(pulse|DONE|INITED)|^stat::|ERROR|SUMMARY|crash|Done" ; \
	  test $${PIPESTATUS[0]} -eq 0
