# assg: top-level build.  `make` builds the host library in the float and the
# fixed-point build; `make test` runs every test suite of the project.
# Overrides: CC=, CLANG=, CROSS=, V=1, FIXED=1 (selects the Q-format build for
# single-build targets such as `make lib`).

.DEFAULT_GOAL := all
SHELL := /bin/bash

BUILD   ?= build
CC      ?= gcc
CLANG   ?= clang
CROSS   ?= arm-none-eabi-
PYTHON  ?= $(CURDIR)/.venv/bin/python
FIXED   ?= 0

ifeq ($(V),1)
Q :=
else
Q := @
endif

WARN := -std=c99 -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes \
        -Wundef -Wdouble-promotion -Werror
# Include paths by layer: each component sees what it may use and no more
# (docs/architecture.md; `make check-layers` proves a file that includes across a layer
# does not compile).  lib sees only its own headers; the plant sees lib and its own.
# INC (both) is for the host programs and tests that use the library and the plant.
LIB_INC := -Ilib/assg/include
SIM_INC := $(LIB_INC) -Ihost_sim/include
INC     := $(SIM_INC)

# The library's sources of one number build: every lib/assg/src/*.c but the other
# build's *_fixed.c / *_float.c (gm11_fixed.c, gm11_float.c: src/gm11_internal.h).
# $(call lib_src,NAME) picks by the last word of NAME (gcc-float, arm-m0-fixed, m4-fixed, ...).
LIB_SRC_ALL   := $(sort $(wildcard lib/assg/src/*.c))
LIB_SRC_float := $(filter-out %_fixed.c,$(LIB_SRC_ALL))
LIB_SRC_fixed := $(filter-out %_float.c,$(LIB_SRC_ALL))
LIB_HDR       := $(wildcard lib/assg/include/assg/*.h) $(wildcard lib/assg/src/*.h)
lib_src = $(LIB_SRC_$(lastword $(subst -, ,$(1))))
SIM_SRC   := $(sort $(wildcard host_sim/src/*.c))
UNIT_SRC  := $(sort $(wildcard tests/unit/test_*.c))
SIMT_SRC  := $(sort $(wildcard tests/sim/test_*.c))
TSUP_SRC  := $(sort $(wildcard tests/support/*.c))

# Extra libraries of single test programs (libfixmath is a reference in tests only).
TLIBS_test_scalar := -llibfixmath
# Extra sources and flags of single plant-side test programs: the SIL's trajectories (scenario.c).
SIMT_EXTRA_test_sil_traj := host_sim/sil/scenario.c
SIMT_CFL_test_sil_traj   := -Ihost_sim/sil -D_POSIX_C_SOURCE=200809L
SIMT_EXTRA_DEPS          := host_sim/sil/scenario.c host_sim/sil/scenario.h

# ---------------------------------------------------------------------------
# Host variants: name, compiler, flags.  Each one builds libassg.a and every
# unit test against it.
# ---------------------------------------------------------------------------
SAN := -O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all

VARIANTS := gcc-float gcc-fixed clang-float clang-fixed asan-float asan-fixed
VCC_gcc-float    := $(CC)
VCC_gcc-fixed    := $(CC)
VCC_clang-float  := $(CLANG)
VCC_clang-fixed  := $(CLANG)
VCC_asan-float   := $(CC)
VCC_asan-fixed   := $(CC)
VFL_gcc-float    := -O2 -g
VFL_gcc-fixed    := -O2 -g -DASSG_FIXED=1
VFL_clang-float  := -O2 -g
VFL_clang-fixed  := -O2 -g -DASSG_FIXED=1
VFL_asan-float   := $(SAN)
VFL_asan-fixed   := $(SAN) -DASSG_FIXED=1
VLD_asan-float   := -fsanitize=address,undefined
VLD_asan-fixed   := -fsanitize=address,undefined
# Extra flags of one host_sim object in the optimised host variants (gcc, clang):
# the plant step is most of a SIL run (issue 15, docs/plant.md "Integration");
# unrolling its short fixed-length loops saves ~2.5 % of a run's instructions
# and leaves every result bit-identical (no reassociation).
SIMFL_eha_plant  := -funroll-loops
$(foreach v,gcc-float gcc-fixed clang-float clang-fixed,$(eval VSIMFL_$(v) = $$(SIMFL_$$*)))

define VARIANT_RULES
$(1)_DIR  := $(BUILD)/$(1)
$(1)_LIB  := $$($(1)_DIR)/libassg.a
$(1)_SIM  := $$($(1)_DIR)/libeha.a
$(1)_LOBJ := $$(patsubst lib/assg/src/%.c,$$($(1)_DIR)/lib/%.o,$$(call lib_src,$(1)))
$(1)_SOBJ := $$(patsubst host_sim/src/%.c,$$($(1)_DIR)/sim/%.o,$(SIM_SRC))
$(1)_TSUP := $$(patsubst tests/support/%.c,$$($(1)_DIR)/tsup/%.o,$(TSUP_SRC))
$(1)_UNIT := $$(patsubst tests/unit/%.c,$$($(1)_DIR)/tests/%,$(UNIT_SRC))
$(1)_SIMT := $$(patsubst tests/sim/%.c,$$($(1)_DIR)/simtests/%,$(SIMT_SRC))

$$($(1)_DIR)/lib/%.o: lib/assg/src/%.c $(LIB_HDR) | $$($(1)_DIR)/lib
	@echo "  CC [$(1)] $$<"
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(LIB_INC) -c $$< -o $$@

$$($(1)_DIR)/sim/%.o: host_sim/src/%.c $$(wildcard host_sim/include/*/*.h) $$(wildcard lib/assg/include/assg/*.h) | $$($(1)_DIR)/sim
	@echo "  CC [$(1)] $$<"
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(VSIMFL_$(1)) $$(SIM_INC) -c $$< -o $$@

$$($(1)_DIR)/tsup/%.o: tests/support/%.c $$(wildcard tests/support/*.h) $$(wildcard lib/assg/include/assg/*.h) | $$($(1)_DIR)/tsup
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(INC) -Itests/support -c $$< -o $$@

$$($(1)_LIB): $$($(1)_LOBJ)
	$$(Q)rm -f $$@ && ar rcs $$@ $$^

$$($(1)_SIM): $$($(1)_SOBJ)
	$$(Q)rm -f $$@ && ar rcs $$@ $$^

$$($(1)_DIR)/tests/%: tests/unit/%.c $$($(1)_LIB) $$($(1)_TSUP) $$(wildcard tests/support/*.h) | $$($(1)_DIR)/tests
	@echo "  LD [$(1)] $$@"
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(INC) -Itests/support $$< $$($(1)_TSUP) $$($(1)_LIB) $$(VLD_$(1)) $$(TLIBS_$$*) -lcmocka -lm -o $$@

$$($(1)_DIR)/simtests/%: tests/sim/%.c $$($(1)_SIM) $$($(1)_LIB) $$($(1)_TSUP) $(SIMT_EXTRA_DEPS) | $$($(1)_DIR)/simtests
	@echo "  LD [$(1)] $$@"
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(INC) -Itests/support $$(SIMT_CFL_$$*) $$< $$(SIMT_EXTRA_$$*) $$($(1)_TSUP) $$($(1)_SIM) $$($(1)_LIB) $$(VLD_$(1)) -lcmocka -lm -o $$@

$$($(1)_DIR)/lib $$($(1)_DIR)/sim $$($(1)_DIR)/tsup $$($(1)_DIR)/tests $$($(1)_DIR)/simtests:
	$$(Q)mkdir -p $$@

.PHONY: build-$(1) test-$(1)
build-$(1): $$($(1)_LIB) $$(if $(SIM_SRC),$$($(1)_SIM)) $$($(1)_TSUP) $$($(1)_UNIT) $$($(1)_SIMT)

# Runs every test binary of the variant; keeps going so that every summary is
# printed, then fails if any suite failed.  cmocka prints on stderr.
test-$(1): build-$(1)
	@fail=0; for t in $$($(1)_UNIT) $$($(1)_SIMT); do \
	  echo "=== [$(1)] $$$$t"; \
	  $$$$t || { echo "*** FAILED: [$(1)] $$$$t"; fail=1; }; \
	done; exit $$$$fail
endef

$(foreach v,$(VARIANTS),$(eval $(call VARIANT_RULES,$(v))))

ifeq ($(FIXED),1)
DEFAULT_VARIANT := gcc-fixed
else
DEFAULT_VARIANT := gcc-float
endif

# ---------------------------------------------------------------------------
# Cortex-M4F cross build of the library, both number builds.
# ---------------------------------------------------------------------------
ARM_CC    := $(CROSS)gcc
ARM_FLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os -ffunction-sections -fdata-sections
ARM_M0    := -mcpu=cortex-m0plus -mthumb -Os -ffunction-sections -fdata-sections

define ARM_RULES
$(1)_DIR  := $(BUILD)/$(1)
$(1)_LOBJ := $$(patsubst lib/assg/src/%.c,$$($(1)_DIR)/lib/%.o,$$(call lib_src,$(1)))
$$($(1)_DIR)/lib/%.o: lib/assg/src/%.c $(LIB_HDR)
	@mkdir -p $$(@D)
	@echo "  CC [$(1)] $$<"
	$$(Q)$(ARM_CC) $$(WARN) $(2) $$(LIB_INC) -c $$< -o $$@
$$($(1)_DIR)/libassg.a: $$($(1)_LOBJ)
	$$(Q)rm -f $$@ && $(CROSS)ar rcs $$@ $$^
endef
$(eval $(call ARM_RULES,arm-m4-float,$(ARM_FLAGS)))
$(eval $(call ARM_RULES,arm-m4-fixed,$(ARM_FLAGS) -DASSG_FIXED=1))
$(eval $(call ARM_RULES,arm-m0-fixed,$(ARM_M0) -DASSG_FIXED=1))

.PHONY: all lib lib-arm test test-build check check-python check-firmware help test-unit check-layers \
        test-python check-heap lint bench sil clean venv deps
all: $(gcc-float_LIB) $(gcc-fixed_LIB) $(if $(SIM_SRC),$(gcc-float_SIM)) ## host library (float and fixed), the plant, the SIL runners and tools
lib: $($(DEFAULT_VARIANT)_LIB) ## the host library in one build (FIXED=1 for the Q format)
lib-arm: $(BUILD)/arm-m4-float/libassg.a $(BUILD)/arm-m4-fixed/libassg.a $(BUILD)/arm-m0-fixed/libassg.a ## the library for Cortex-M4F (float, fixed) and Cortex-M0+ (fixed)
	@echo "  arm-none-eabi library builds: clean"
	@$(CROSS)size -t $^ | tail -n 1

# No object of the library may reference the heap.
check-heap: $(gcc-float_LIB) $(gcc-fixed_LIB) lib-arm ## no object of the library references the heap
	@for a in $^; do case $$a in *.a) \
	  if nm $$a 2>/dev/null | grep -E ' U (malloc|calloc|realloc|free)$$'; then echo "*** $$a uses the heap"; exit 1; fi;; esac; done
	@echo "  heap check: no object references malloc/calloc/realloc/free"

# Debian packages and the pinned Python venv (scripts/deps.sh only acts on what is missing).
# make check and make test run it once, first; the suites they start (check-python, test-python,
# test-vcan) get ASSG_DEPS_CHECKED=1 and do not run it again (about 12 s each on an idle machine).
deps: ## installs and checks the Debian packages and the Python venv (scripts/deps.sh)
	@$(if $(filter 1,$(ASSG_DEPS_CHECKED)),:,scripts/deps.sh)
venv: deps

test-unit: $(addprefix test-,$(VARIANTS)) ## cmocka unit tests: gcc, clang, ASan+UBSan; float and fixed
test-python: venv all fw-linux ## the Python tests (cross-checks, tools, CAN, SIL)
	@if ls tests/python/test_*.py >/dev/null 2>&1; then \
	  PYTHONPATH=$(CURDIR)/tools $(PYTHON) -m pytest -q -rs --durations=10 tests/python; \
	else echo "no python tests"; fi

# make test: one parallel build of everything the suites need, then the suites,
# TEST_JOBS at a time (scripts/run_suites.sh: each suite's log whole when it ends,
# its time, a table at the end). The suites share no output files and no bus:
# the vcan test runs in its own VM, the Python tests' virtual ECUs take their own
# multicast groups. TEST_JOBS=1 runs them one after another.
TEST_SUITES ?= test-vcan test-python fuzz-short fuzz-ini-quick test-target test-stm32 lint test-unit test-firmware test-linux \
               lib-arm check-heap firmware
TEST_JOBS   ?= 2
test: deps ## every test suite of the project, TEST_JOBS at a time, with each one's time
	$(Q)$(MAKE) --no-print-directory -j2 test-build
	$(Q)ASSG_DEPS_CHECKED=1 MAKE="$(MAKE)" scripts/run_suites.sh $(TEST_JOBS) $(TEST_SUITES)

# make check: the edit-test loop (under 2 minutes on 2 cores): the unit tests of both
# builds with gcc, the firmware tests with gcc, and the Python tests not marked slow.
check: deps ## quick checks for the edit-test loop: unit, firmware and quick Python tests
	$(Q)$(MAKE) --no-print-directory -j2 build-gcc-float build-gcc-fixed fw-linux eha-tools \
	  sil-bin can-echo model-trace $(gcc-float_FWT) $(gcc-fixed_FWT)
	$(Q)ASSG_DEPS_CHECKED=1 MAKE="$(MAKE)" SUITE_LOGS=$(BUILD)/check-logs scripts/run_suites.sh 2 test-gcc-float test-gcc-fixed \
	  check-firmware check-python

lint: check-layers ## cppcheck and clang-tidy on all C, ruff on the Python: zero findings; the layers
	@scripts/lint.sh

# The layers of the include paths (LIB_INC, SIM_INC, FW_APP_INC): a probe that includes
# across a layer must not compile, and no firmware/app files include each other in a cycle.
check-layers: $(BUILD)/fw-gen/ecu_param_defaults.h ## a file that includes across a layer does not compile; no include cycles in firmware/app
	@CC="$(CC)" LIB_INC="$(LIB_INC)" SIM_INC="$(SIM_INC)" FW_APP_INC="$(FW_APP_INC)" scripts/check_layers.sh
	@$(FW_PYTHON) scripts/include_cycles.py firmware/app

# make mutation (not in make test: hours): does make check notice a small bug? C mutants of lib/,
# host_sim/src and firmware/app (scripts/mutate_c.py, MUTATION_C: its arguments), mutmut on
# tools/assg_tools (scripts/mutation_py.sh, MUTATION_PY: mutant name patterns); results/mutation.md
# (docs/testing.md). One mutant at a time, niced: the machine is shared.
MUTATION_C  ?= lib/assg/src host_sim/src firmware/app
MUTATION_PY ?=
mutation: mutation-c mutation-py ## mutation testing of the C and the Python sources against make check: results/mutation.md
mutation-c: check
	nice -n 10 $(FW_PYTHON) scripts/mutate_c.py -j1 --out results/mutation.md $(MUTATION_C)
mutation-py: check
	scripts/mutation_py.sh $(MUTATION_PY)
	$(PYTHON) scripts/mutate_c.py --mutmut-report build/mutation/mutmut-results.txt --out results/mutation.md

clean: ## removes build/
	rm -rf $(BUILD)

# Sub-makefiles of the parts of the project (plant tools, SIL, firmware, ...).
-include $(sort $(wildcard mk/*.mk))

# Everything the suites of make test build, built once in parallel before they start
# (so that suites running side by side never build the same file at once).
test-build: all $(foreach v,$(VARIANTS),build-$(v)) lib-arm fw-linux firmware $(EHA_OPENLOOP) $(FUZZ_BIN) $(FUZZ_INI_BIN) $(FUZZ_LIB_BINS) \
            $(foreach v,$(LNX_TVARIANTS),$($(v)_LNXT)) $(foreach v,$(FW_TVARIANTS),$($(v)_FWT)) $(FW_LNX_CLANG) \
            firmware-stm32 $(ST_BOOT) $(ST_CLOSED) $(ST_CLOSED_FL) $(foreach v,$(ST_TVARIANTS),$($(v)_STT))

check-firmware-build: $(gcc-float_FWT) $(gcc-fixed_FWT)
check-firmware:
	@fail=0; for t in $(gcc-float_FWT) $(gcc-fixed_FWT); do echo "=== $$t"; $$t || { echo "*** FAILED: $$t"; fail=1; }; done; exit $$fail
check-python: venv ## the Python tests of make check (those not marked slow)
	$(Q)PYTHONPATH=$(CURDIR)/tools EHA_OPENLOOP=$(abspath $(EHA_OPENLOOP)) $(PYTHON) -m pytest -q -rs --durations=10 -m "not slow" tests/python

# make help: every target that has a "## what it does" comment on its rule line.
help: ## this list
	@grep -hE '^[a-zA-Z0-9_-]+:.*## ' $(MAKEFILE_LIST) | sort -u | \
	  awk 'BEGIN {FS = ":.*## "} {printf "  make %-16s %s\n", $$1, $$2}'
