# The CAN protocol: the DBC (firmware/can/assg.dbc, the single source of truth),
# the C codec cantools generates from it, and the fuzzing of the frame handler.
# Included by the top-level Makefile after mk/firmware.mk.
#
#   make can-gen     regenerate firmware/can/gen/assg_can.[ch] from the DBC with the
#                    pinned cantools of the venv (commit the result); the test
#                    tests/python/test_can_codegen.py fails when they drift apart
#   make fuzz        libFuzzer (clang, ASan + UBSan) on ecu_proto_rx for FUZZ_RUNS
#                    inputs (default 1,000,000), starting from tests/fuzz/corpus
#
# Variables: FUZZ_RUNS, FUZZ_JOBS (parallel fuzzing processes, default 1).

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

fuzz: $(FUZZ_BIN) ## libFuzzer on the CAN frame handler (FUZZ_RUNS=1000000)
	@mkdir -p $(FUZZ_DIR)/corpus
	@echo "  FUZZ $(FUZZ_BIN): $(FUZZ_RUNS) inputs (corpus tests/fuzz/corpus, new inputs in $(FUZZ_DIR)/corpus)"
	$(Q)cd $(FUZZ_DIR) && ./fuzz_proto -runs=$(FUZZ_RUNS) -max_len=256 -print_final_stats=1 \
	  -artifact_prefix=$(CURDIR)/$(FUZZ_DIR)/ corpus $(CURDIR)/tests/fuzz/corpus 2>&1 | \
	  grep -E "^#[0-9]+.*(pulse|DONE|INITED)|^stat::|ERROR|SUMMARY|crash|Done" ; \
	  test $${PIPESTATUS[0]} -eq 0
