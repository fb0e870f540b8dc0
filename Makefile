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
INC  := -Ilib/assg/include -Ihost_sim/include

LIB_SRC   := $(sort $(wildcard lib/assg/src/*.c))
SIM_SRC   := $(sort $(wildcard host_sim/src/*.c))
UNIT_SRC  := $(sort $(wildcard tests/unit/test_*.c))
SIMT_SRC  := $(sort $(wildcard tests/sim/test_*.c))
TSUP_SRC  := $(sort $(wildcard tests/support/*.c))

# Extra libraries of single test programs (libfixmath is a reference in tests only).
TLIBS_test_scalar := -llibfixmath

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

define VARIANT_RULES
$(1)_DIR  := $(BUILD)/$(1)
$(1)_LIB  := $$($(1)_DIR)/libassg.a
$(1)_SIM  := $$($(1)_DIR)/libeha.a
$(1)_LOBJ := $$(patsubst lib/assg/src/%.c,$$($(1)_DIR)/lib/%.o,$(LIB_SRC))
$(1)_SOBJ := $$(patsubst host_sim/src/%.c,$$($(1)_DIR)/sim/%.o,$(SIM_SRC))
$(1)_TSUP := $$(patsubst tests/support/%.c,$$($(1)_DIR)/tsup/%.o,$(TSUP_SRC))
$(1)_UNIT := $$(patsubst tests/unit/%.c,$$($(1)_DIR)/tests/%,$(UNIT_SRC))
$(1)_SIMT := $$(patsubst tests/sim/%.c,$$($(1)_DIR)/simtests/%,$(SIMT_SRC))

$$($(1)_DIR)/lib/%.o: lib/assg/src/%.c $$(wildcard lib/assg/include/assg/*.h) | $$($(1)_DIR)/lib
	@echo "  CC [$(1)] $$<"
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(INC) -c $$< -o $$@

$$($(1)_DIR)/sim/%.o: host_sim/src/%.c $$(wildcard host_sim/include/*/*.h) $$(wildcard lib/assg/include/assg/*.h) | $$($(1)_DIR)/sim
	@echo "  CC [$(1)] $$<"
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(INC) -c $$< -o $$@

$$($(1)_DIR)/tsup/%.o: tests/support/%.c $$(wildcard tests/support/*.h) $$(wildcard lib/assg/include/assg/*.h) | $$($(1)_DIR)/tsup
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(INC) -Itests/support -c $$< -o $$@

$$($(1)_LIB): $$($(1)_LOBJ)
	$$(Q)rm -f $$@ && ar rcs $$@ $$^

$$($(1)_SIM): $$($(1)_SOBJ)
	$$(Q)rm -f $$@ && ar rcs $$@ $$^

$$($(1)_DIR)/tests/%: tests/unit/%.c $$($(1)_LIB) $$($(1)_TSUP) $$(wildcard tests/support/*.h) | $$($(1)_DIR)/tests
	@echo "  LD [$(1)] $$@"
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(INC) -Itests/support $$< $$($(1)_TSUP) $$($(1)_LIB) $$(VLD_$(1)) $$(TLIBS_$$*) -lcmocka -lm -o $$@

$$($(1)_DIR)/simtests/%: tests/sim/%.c $$($(1)_SIM) $$($(1)_LIB) $$($(1)_TSUP) | $$($(1)_DIR)/simtests
	@echo "  LD [$(1)] $$@"
	$$(Q)$$(VCC_$(1)) $$(WARN) $$(VFL_$(1)) $$(INC) -Itests/support $$< $$($(1)_TSUP) $$($(1)_SIM) $$($(1)_LIB) $$(VLD_$(1)) -lcmocka -linih -lm -o $$@

$$($(1)_DIR)/lib $$($(1)_DIR)/sim $$($(1)_DIR)/tsup $$($(1)_DIR)/tests $$($(1)_DIR)/simtests:
	$$(Q)mkdir -p $$@

.PHONY: build-$(1) test-$(1)
build-$(1): $$($(1)_LIB) $$(if $(SIM_SRC),$$($(1)_SIM)) $$($(1)_UNIT) $$($(1)_SIMT)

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
$(1)_LOBJ := $$(patsubst lib/assg/src/%.c,$$($(1)_DIR)/lib/%.o,$(LIB_SRC))
$$($(1)_DIR)/lib/%.o: lib/assg/src/%.c $$(wildcard lib/assg/include/assg/*.h)
	@mkdir -p $$(@D)
	@echo "  CC [$(1)] $$<"
	$$(Q)$(ARM_CC) $$(WARN) $(2) $$(INC) -c $$< -o $$@
$$($(1)_DIR)/libassg.a: $$($(1)_LOBJ)
	$$(Q)rm -f $$@ && $(CROSS)ar rcs $$@ $$^
endef
$(eval $(call ARM_RULES,arm-m4-float,$(ARM_FLAGS)))
$(eval $(call ARM_RULES,arm-m4-fixed,$(ARM_FLAGS) -DASSG_FIXED=1))
$(eval $(call ARM_RULES,arm-m0-fixed,$(ARM_M0) -DASSG_FIXED=1))

.PHONY: all lib lib-arm test test-unit test-python check-heap lint bench sil clean venv deps
all: $(gcc-float_LIB) $(gcc-fixed_LIB) $(if $(SIM_SRC),$(gcc-float_SIM))

lib: $($(DEFAULT_VARIANT)_LIB)

lib-arm: $(BUILD)/arm-m4-float/libassg.a $(BUILD)/arm-m4-fixed/libassg.a $(BUILD)/arm-m0-fixed/libassg.a
	@echo "  arm-none-eabi library builds: clean"
	@$(CROSS)size -t $^ | tail -n 1

# No object of the library may reference the heap.
check-heap: $(gcc-float_LIB) $(gcc-fixed_LIB) lib-arm
	@for a in $^; do case $$a in *.a) \
	  if nm $$a 2>/dev/null | grep -E ' U (malloc|calloc|realloc|free)$$'; then echo "*** $$a uses the heap"; exit 1; fi;; esac; done
	@echo "  heap check: no object references malloc/calloc/realloc/free"

# Debian packages and the pinned Python venv (scripts/deps.sh only acts on what is missing).
deps:
	@scripts/deps.sh
venv: deps

test-unit: $(addprefix test-,$(VARIANTS))

test-python: venv all fw-linux
	@if ls tests/python/test_*.py >/dev/null 2>&1; then \
	  PYTHONPATH=$(CURDIR)/tools $(PYTHON) -m pytest -q tests/python; \
	else echo "no python tests"; fi

test: deps
	@fail=0; \
	for t in test-unit lib-arm check-heap test-firmware test-linux fuzz firmware test-target test-python test-vcan lint; do \
	  echo "################ make $$t"; \
	  $(MAKE) --no-print-directory $$t || { echo "*** make $$t FAILED"; fail=1; }; \
	done; \
	if [ $$fail = 0 ]; then echo "ALL TEST SUITES PASSED"; else echo "SOME TEST SUITES FAILED"; fi; \
	exit $$fail

lint:
	@scripts/lint.sh

clean:
	rm -rf $(BUILD)

# Sub-makefiles of the parts of the project (plant tools, SIL, firmware, ...).
-include $(sort $(wildcard mk/*.mk))
