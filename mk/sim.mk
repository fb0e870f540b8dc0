# host_sim plant tools (docs/plant.md).  Included by the top-level Makefile,
# which defines BUILD, CC, WARN, INC, VFL_gcc-float and gcc-float_SIM.
#
#   make eha-tools   build $(BUILD)/gcc-float/eha_openloop
#   make eha-bench   20 s at 1 kHz control, CPU time and real-time factor
#
# test-python needs the open-loop tool for tests/python/test_plant_crosscheck.py
# (the path is passed to pytest in EHA_OPENLOOP) and the SIL runners (sil-bin).

EHA_OPENLOOP := $(BUILD)/gcc-float/eha_openloop

$(EHA_OPENLOOP): host_sim/tools/eha_openloop.c $(gcc-float_SIM) $(wildcard host_sim/include/sim/*.h)
	@mkdir -p $(@D)
	@echo "  LD [gcc-float] $@"
	$(Q)$(CC) $(WARN) $(VFL_gcc-float) $(INC) $< $(gcc-float_SIM) -lm -o $@

.PHONY: eha-tools eha-bench
eha-tools: $(EHA_OPENLOOP) ## the open-loop plant tool build/gcc-float/eha_openloop

test-python: $(EHA_OPENLOOP)
test-python: export EHA_OPENLOOP := $(abspath $(EHA_OPENLOOP))
# the SIL tests (convergence, robustness, change detector) run both runners
test-python: sil-bin

eha-bench: $(EHA_OPENLOOP) ## the plant alone: 20 s at 1 kHz, CPU time and real-time factor
	@$(PYTHON) -c "import math; print('\n'.join(f'{k*1e-3:.3f} {6*math.sin(math.pi*k*1e-3):.9f} 200' for k in range(20001)))" > $(BUILD)/eha_bench_profile.txt
	@for vs in pocv literal; do echo "  valve_set=$$vs"; \
	  $(EHA_OPENLOOP) --profile $(BUILD)/eha_bench_profile.txt --equilibrium-load 200 \
	    --set valves.valve_set=$$vs --bench 5; done
