# make bench: instruction counts per controller step (callgrind), instance
# sizes, both builds, whole SIL runs counted, written to results/bench.md and
# results/bench.json; the wall-clock figures (SIL real-time factor, CAN
# latencies) to build/bench/wallclock.md, which is not committed.
BENCH_BIN_float := $(BUILD)/gcc-float/bench_step
BENCH_BIN_fixed := $(BUILD)/gcc-fixed/bench_step

BENCH_SRC := tests/bench/bench_step.c tests/support/assg_test_cfg.c

$(BUILD)/gcc-float/bench_step: $(BENCH_SRC) tests/support/assg_test_cfg.h $(gcc-float_LIB)
	$(Q)$(CC) $(WARN) -O2 $(INC) -Itests/support $(BENCH_SRC) $(gcc-float_LIB) -lm -o $@
$(BUILD)/gcc-fixed/bench_step: $(BENCH_SRC) tests/support/assg_test_cfg.h $(gcc-fixed_LIB)
	$(Q)$(CC) $(WARN) -O2 -DASSG_FIXED=1 $(INC) -Itests/support $(BENCH_SRC) $(gcc-fixed_LIB) -lm -o $@

.PHONY: bench
bench: deps $(BENCH_BIN_float) $(BENCH_BIN_fixed) sil-bin ## instruction counts per step and SIL run (callgrind), sizes: results/bench.*; wall clock: build/bench/
	$(Q)mkdir -p results
	$(Q)$(PYTHON) scripts/bench.py --float $(BENCH_BIN_float) --fixed $(BENCH_BIN_fixed) --sil $(SIL_BIN) --out results \
	  --wallclock-out $(BUILD)/bench --vcan $(BUILD)/vcan/bench_vcan.md
