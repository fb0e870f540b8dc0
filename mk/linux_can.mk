# The CAN transports of the Linux port (firmware/port/linux/can_port.h) and their
# tests.  Included by the top-level Makefile after mk/firmware.mk (which defines
# FW_LNX, FW_LNX_CAN, FW_LNX_HDR and FW_LNX_CFL).
#
#   make can-echo    $(BUILD)/linux/can_echo: receives frames, echoes them with id + 1
#                    (the test peer of the transports; built by `make all` too)
#   make test-linux  cmocka tests of the transports without a bus (tests/linux/):
#                    the udp_multicast codec against python-can's wire format, the
#                    strict decoder, the counters; gcc, clang and gcc under ASan + UBSan
#                    (`make all` and `make test-firmware` build the transports with gcc and clang)
#   make test-vcan   real SocketCAN: boots a stock Debian kernel in QEMU with
#                    virtme-ng (scripts/vcan_vm.py), creates vcan0 and runs
#                    tests/vcan with pytest inside; natively when this host has vcan
#
# The interop test with python-can's udp_multicast bus is tests/python/test_can_udpmc.py
# (make test-python).

LNX_CAN_ECHO := $(FW_LNX)/can_echo
LNX_TEST     := $(BUILD)/linux-test
LNX_TSRC     := $(sort $(wildcard tests/linux/test_*.c))
LNX_TVARIANTS := gcc-float clang-float asan-float

$(LNX_CAN_ECHO): firmware/port/linux/can_echo.c $(FW_LNX_CAN) $(FW_LNX_HDR) firmware/hal/hal.h
	@mkdir -p $(@D)
	@echo "  LD $@"
	$(Q)$(CC) $(FW_LNX_CFL) $< $(FW_LNX_CAN) -lmsgpackc -lm -o $@

define LNX_TEST_VARIANT
$(1)_LNXT := $$(patsubst tests/linux/%.c,$(LNX_TEST)/$(1)/%,$(LNX_TSRC))
$(LNX_TEST)/$(1)/%: tests/linux/%.c $(FW_LNX_CAN) $(FW_LNX_HDR) firmware/hal/hal.h
	@mkdir -p $$(@D)
	@echo "  LD [linux-$(1)] $$@"
	$$(Q)$$(VCC_$(1)) $(WARN) $$(VFL_$(1)) -D_POSIX_C_SOURCE=200809L $(INC) -Ifirmware/hal -Ifirmware/port/linux \
	  $$< $(FW_LNX_CAN) $$(VLD_$(1)) -lcmocka -lmsgpackc -lm -o $$@
endef
$(foreach v,$(LNX_TVARIANTS),$(eval $(call LNX_TEST_VARIANT,$(v))))

.PHONY: can-echo test-linux test-vcan
can-echo: $(LNX_CAN_ECHO) ## the transports test peer build/linux/can_echo
all: $(LNX_CAN_ECHO)

# (clang also compiles can_echo.c, with the rule of mk/firmware.mk for the port's sources)
test-linux: $(foreach v,$(LNX_TVARIANTS),$($(v)_LNXT)) $(FW_TEST)/clang-check/can_echo.o ## cmocka tests of the Linux CAN transports
	@fail=0; for t in $(foreach v,$(LNX_TVARIANTS),$($(v)_LNXT)); do \
	  echo "=== $$t"; \
	  $$t || { echo "*** FAILED: $$t"; fail=1; }; \
	done; exit $$fail

# VCAN_TIMEOUT: seconds the whole VM run may take (boot and shutdown 25-40 s under TCG, then
# the tests); VCAN_CPUS: guest CPUs (1 is faster under TCG on a loaded 2-core host);
# VCAN_PYTEST: extra pytest arguments (e.g. -k echo).
VCAN_TIMEOUT ?= 600
VCAN_CPUS    ?= 1
VCAN_PYTEST  ?=
test-vcan: deps $(LNX_CAN_ECHO) $(FW_LNX)/assg_ecu $(FW_LNX)/assg_ecu-float ## real SocketCAN in a QEMU VM (virtme-ng): the ECU over vcan0, can-utils
	$(Q)$(PYTHON) scripts/vcan_vm.py --timeout $(VCAN_TIMEOUT) --cpus $(VCAN_CPUS) $(if $(VCAN_PYTEST),-- $(VCAN_PYTEST))
