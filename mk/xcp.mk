# The XCP slave (firmware/app/ecu_xcp.[ch], docs/xcp.md): its fuzzing.  A file of its own, read
# after mk/firmware.mk (the top-level Makefile includes mk/*.mk sorted by name), so that the
# prerequisites below name the application's sources (FW_APP_ALL, FW_HDR).
#
#   make fuzz-xcp        libFuzzer on the XCP slave for FUZZ_XCP_S seconds (default 60)
#   make fuzz-xcp-short  the same for FUZZ_XCP_SHORT seconds (default 5; part of make fuzz-short)

FUZZ_XCP_BIN   := $(FUZZ_DIR)/fuzz_xcp
FUZZ_XCP_S     ?= 60
FUZZ_XCP_SHORT ?= 5
$(FUZZ_XCP_BIN): tests/fuzz/fuzz_xcp.c tests/fuzz/fuzz_hal.h $(FW_APP_ALL) $(FW_HDR) $(LIB_SRC_fixed) $(LIB_HDR)
	@mkdir -p $(@D)
	@echo "  LD [libFuzzer] $@"
	$(Q)$(CLANG) $(WARN) $(FUZZ_CFL) $(INC) $(FW_INC) $< $(FW_APP_ALL) $(LIB_SRC_fixed) -lm -o $@

# $(1): seconds
define fuzz_xcp_run
	@mkdir -p $(FUZZ_DIR)/corpus-xcp
	@echo "  FUZZ $(FUZZ_XCP_BIN): $(1) s (corpus tests/fuzz/corpus-xcp, new inputs in $(FUZZ_DIR)/corpus-xcp)"
	$(Q)cd $(FUZZ_DIR) && ./fuzz_xcp -max_total_time=$(1) -max_len=512 -print_final_stats=1 \
	  -artifact_prefix=$(CURDIR)/$(FUZZ_DIR)/xcp- corpus-xcp $(CURDIR)/tests/fuzz/corpus-xcp 2>&1 | \
	  grep -E "^#[0-9]+.*(DONE|INITED)|^stat::number_of_executed_units|ERROR|SUMMARY|crash|Done" ; \
	  test $${PIPESTATUS[0]} -eq 0
endef

.PHONY: fuzz-xcp fuzz-xcp-short
fuzz-xcp: $(FUZZ_XCP_BIN) ## libFuzzer on the XCP slave (FUZZ_XCP_S=60 s)
	$(call fuzz_xcp_run,$(FUZZ_XCP_S))
fuzz-xcp-short: $(FUZZ_XCP_BIN) ## the XCP fuzzer for FUZZ_XCP_SHORT (5) s (in make fuzz-short)
	$(call fuzz_xcp_run,$(FUZZ_XCP_SHORT))

