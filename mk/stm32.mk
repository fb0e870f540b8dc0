# STM32F405 port (firmware/port/stm32f405, docs/porting.md).  Included by the
# top-level Makefile after mk/firmware.mk, whose variables it reuses (the
# Cortex-M4F flags FW_CFL_m4-*, the application and library objects
# m4-*_FWAPP / m4-*_FWLIB, the plant objects, the host's virtual ECU).
#
#   make firmware-stm32  build/stm32f405/assg_ecu.{elf,bin,hex,map}: the product image
#                        (fixed point, all four controllers) inside 64 KiB of flash and
#                        16 KiB of RAM (the linker regions), its size and worst stack path
#   make test-stm32      cmocka tests of the port's drivers on register models (bxCAN,
#                        flash store, watchdog rule, clock, encoder/DAC), then QEMU
#                        (-M netduinoplus2): the boot image (clock fallback, 2000 tasks
#                        of 1 kHz in RUN) and the closed loop with the plant, against
#                        the host's virtual ECU of the same build
#   make flash           program a board: OpenOCD through an ST-LINK, verify, reset
#                        (FLASH_TOOL=stlink: st-flash); FLASH_DRY_RUN=1 prints the command
#
# Variables: QEMU_TIMEOUT (seconds per QEMU run, mk/firmware.mk), ST_CLOSED_CTLS (controllers run in
# closed loop, ~10 s of QEMU each), FLASH_TOOL (openocd | stlink), OPENOCD, ST_FLASH.

ST_DIR   := firmware/port/stm32f405
ST_OUT   := $(BUILD)/stm32f405
ST_MPS2  := firmware/port/mps2_an386
ST_HDR   := $(wildcard $(ST_DIR)/*.h)
ST_LD    := -nostartfiles --specs=nano.specs -L$(ST_DIR) -Wl,--gc-sections -Wl,--enable-non-contiguous-regions
ST_INC   := $(FW_ARM_INC) -I$(ST_DIR) -I$(ST_MPS2)
ST_CLOSED_CTLS  ?= assg pid
ST_QEMU  := $(QEMU) -M netduinoplus2 -display none -monitor none -serial null -serial stdio \
            -semihosting-config enable=on,target=native -icount shift=0,sleep=off

ST_PORT_PRODUCT := startup stm32_fault stm32_clock stm32_console stm32_task stm32_flash stm32_nvstore hal_stm32 \
                   board_io_stm32 bxcan main_stm32
ST_PORT_BOOT    := startup stm32_fault stm32_clock stm32_console stm32_task stm32_flash stm32_nvstore hal_stm32 \
                   bxcan qemu_exit main_boot
ST_PORT_CLOSED  := startup stm32_fault stm32_clock stm32_console qemu_exit closed_stm32
# the fault image: the product's fault path and reset (startup.c's weak stm32_fatal), no qemu_exit
ST_PORT_FAULT   := startup stm32_fault stm32_clock stm32_console main_fault
# Functions reached through the HAL table (indirect calls of the application).
ST_INDIRECT := stm32_time_us,board_pos_read,board_motor_set,stm32_wdg_feed,stm32_reset_cause,stm32_nv_read,stm32_nv_write,stm32_status_out,stm32_can_send,stm32_can_recv

define ST_VARIANT
$(1)_STD := $(ST_OUT)/$(1)
$$($(1)_STD)/port/%.o: $(ST_DIR)/%.c $(FW_HDR) $(ST_HDR)
	@mkdir -p $$(@D)
	@echo "  CC [stm32-$(1)] $$<"
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) $(ST_INC) -c $$< -o $$@
$$($(1)_STD)/port/main_boot.o: $(ST_DIR)/main_stm32.c $(FW_HDR) $(ST_HDR)
	@mkdir -p $$(@D)
	@echo "  CC [stm32-$(1)] $$< (boot image)"
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) -DSTM32_BOOT_TICKS=2000 $(ST_INC) -c $$< -o $$@
# the MPS2 port's semihosting and loopback sensor, for the QEMU images (board_io.h of this port first)
$$($(1)_STD)/ext/%.o: $(ST_MPS2)/%.c $(FW_HDR) $(ST_HDR)
	@mkdir -p $$(@D)
	@echo "  CC [stm32-$(1)] $$<"
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) -I$(ST_DIR) $(FW_ARM_INC) -c $$< -o $$@
$(1)_ST_PRODUCT := $$(addprefix $$($(1)_STD)/port/,$$(addsuffix .o,$(ST_PORT_PRODUCT))) $$($(1)_FWAPP) $$($(1)_FWLIB)
$(1)_ST_BOOT    := $$(addprefix $$($(1)_STD)/port/,$$(addsuffix .o,$(ST_PORT_BOOT))) \
                   $$($(1)_STD)/ext/semihost.o $$($(1)_STD)/ext/board_io_loopback.o $$($(1)_FWAPP) $$($(1)_FWLIB)
$(1)_ST_FAULT   := $$(addprefix $$($(1)_STD)/port/,$$(addsuffix .o,$(ST_PORT_FAULT))) $$($(1)_STD)/ext/semihost.o
$(1)_ST_CLOSED  := $$(addprefix $$($(1)_STD)/port/,$$(addsuffix .o,$(ST_PORT_CLOSED))) $$($(1)_STD)/ext/semihost.o \
                   $$($(1)_FWD)/common/ecu_sim.o $$($(1)_FWD)/common/ecu_scn.o $$($(1)_FWD)/gen/ecu_scn_builtin.o \
                   $$(addprefix $$($(1)_FWD)/sim/,eha_plant.o eha_sensor.o) $$($(1)_FWAPP) $$($(1)_FWLIB)
endef
$(foreach v,m4-fixed m4-float,$(eval $(call ST_VARIANT,$(v))))

define ST_LINK
	@mkdir -p $(@D)
	@echo "  LD $@"
	$(Q)$(FW_ARM_CC) $(2) $(ST_LD) -T $(3) -Wl,-Map=$(basename $@).map $(1) -lm -o $@
endef

ST_PRODUCT   := $(ST_OUT)/assg_ecu.elf
ST_BOOT      := $(ST_OUT)/test/boot.elf
ST_CLOSED    := $(ST_OUT)/test/closed-fixed.elf
ST_CLOSED_FL := $(ST_OUT)/test/closed-float.elf
ST_FAULT_ELF := $(ST_OUT)/test/fault.elf
ST_LDS       := $(ST_DIR)/sections.ld

$(ST_PRODUCT): $(m4-fixed_ST_PRODUCT) $(ST_DIR)/product.ld $(ST_LDS)
	$(call ST_LINK,$(m4-fixed_ST_PRODUCT),$(FW_CFL_m4-fixed),product.ld)
$(ST_BOOT): $(m4-fixed_ST_BOOT) $(ST_DIR)/product.ld $(ST_LDS)
	$(call ST_LINK,$(m4-fixed_ST_BOOT),$(FW_CFL_m4-fixed),product.ld)
$(ST_FAULT_ELF): $(m4-fixed_ST_FAULT) $(ST_DIR)/product.ld $(ST_LDS)
	$(call ST_LINK,$(m4-fixed_ST_FAULT),$(FW_CFL_m4-fixed),product.ld)
$(ST_CLOSED): $(m4-fixed_ST_CLOSED) $(ST_DIR)/test.ld $(ST_LDS)
	$(call ST_LINK,$(m4-fixed_ST_CLOSED),$(FW_CFL_m4-fixed),test.ld)
$(ST_CLOSED_FL): $(m4-float_ST_CLOSED) $(ST_DIR)/test.ld $(ST_LDS)
	$(call ST_LINK,$(m4-float_ST_CLOSED),$(FW_CFL_m4-float),test.ld)

# The .bin covers the store's sectors 1-2 as well (a gap of the image): filled with 0xFF, an
# erased store, so that a raw write leaves the parameters at their defaults instead of corrupt.
$(ST_OUT)/assg_ecu.bin: $(ST_PRODUCT)
	$(Q)$(CROSS)objcopy -O binary --gap-fill 0xFF $< $@
$(ST_OUT)/assg_ecu.hex: $(ST_PRODUCT)
	$(Q)$(CROSS)objcopy -O ihex $< $@

$(ST_OUT)/stack_report.txt: $(ST_PRODUCT) scripts/stack_report.py
	$(Q)$(FW_PYTHON) scripts/stack_report.py --elf $(ST_PRODUCT) --objdump $(CROSS)objdump --nm $(CROSS)nm \
	  --ci $(m4-fixed_ST_PRODUCT:.o=.ci) --indirect $(ST_INDIRECT) \
	  --isr TIM2_IRQHandler,CAN1_TX_IRQHandler,CAN1_RX0_IRQHandler,CAN1_RX1_IRQHandler,CAN1_SCE_IRQHandler \
	  --extra ecu_app_tick --exception-frame $(FW_XFRAME_m4-fixed) --check-stack > $@

.PHONY: firmware-stm32 test-stm32 test-stm32-unit test-stm32-qemu flash
firmware-stm32: $(ST_PRODUCT) $(ST_OUT)/assg_ecu.bin $(ST_OUT)/assg_ecu.hex $(ST_OUT)/stack_report.txt ## the STM32F405 image (ELF, .bin, .hex) in build/, size, budgets, stack
	@$(CROSS)size $(ST_PRODUCT)
	@$(FW_PYTHON) tests/stm32/st_budget.py --elf $(ST_PRODUCT) --size $(CROSS)size \
	  --flash-budget 65536 --ram-budget 16384
	@grep -h "^WORST" $(ST_OUT)/stack_report.txt
	@echo "  firmware-stm32: $(ST_PRODUCT) (.bin .hex .map); stack report $(ST_OUT)/stack_report.txt"

# ---- QEMU runs ---------------------------------------------------------------------
$(ST_OUT)/test/boot.log: $(ST_BOOT)
	@echo "  QEMU netduinoplus2 $< (2000 tasks)"
	$(call FW_QEMU_RUN,$(ST_QEMU) -kernel $<)
# the fault image runs twice inside one QEMU process: the fault, the reset, the report
$(ST_OUT)/test/fault-%.log: $(ST_FAULT_ELF)
	@echo "  QEMU netduinoplus2 $< (fault=$*, then the restart)"
	$(call FW_QEMU_RUN,$(ST_QEMU) -kernel $< -append "fault=$*")
$(ST_OUT)/test/closed-fixed-%.log: $(ST_CLOSED)
	@echo "  QEMU netduinoplus2 $< (controller $*)"
	$(call FW_QEMU_RUN,$(ST_QEMU) -kernel $< -append "ctl=$*")
$(ST_OUT)/test/closed-float-%.log: $(ST_CLOSED_FL)
	@echo "  QEMU netduinoplus2 $< (controller $*)"
	$(call FW_QEMU_RUN,$(ST_QEMU) -kernel $< -append "ctl=$*")

ST_QEMU_LOGS := $(ST_OUT)/test/boot.log $(ST_OUT)/test/fault-stack.log $(ST_OUT)/test/fault-crash.log $(foreach c,$(ST_CLOSED_CTLS),$(ST_OUT)/test/closed-fixed-$(c).log \
                $(ST_OUT)/test/closed-float-$(c).log)
ST_HOST_JSON := $(foreach c,$(ST_CLOSED_CTLS),$(FW_PIL)/host_$(c).json $(FW_PIL)/host_float_$(c).json)

test-stm32-qemu: $(ST_QEMU_LOGS) $(ST_HOST_JSON) tests/stm32/st_check.py
	$(Q)$(FW_PYTHON) tests/stm32/st_check.py --logs $(ST_OUT)/test --host $(FW_PIL) --ctls "$(ST_CLOSED_CTLS)"

# ---- cmocka tests on register models (host compiler, gcc and ASan + UBSan) -------------
ST_TEST_SRC := $(sort $(wildcard tests/stm32/test_*.c))
ST_TEST_SUP := tests/stm32/reg_model.c
ST_TEST_HDR := $(wildcard tests/stm32/*.h)
# the port's drivers each test links (host build, registers through the model)
ST_TDRV_test_bxcan      := $(ST_DIR)/bxcan.c
ST_TDRV_test_nvstore    := $(ST_DIR)/stm32_flash.c $(ST_DIR)/stm32_nvstore.c $(FW_APP_ALL)
ST_TDRV_test_params_flash := $(ST_DIR)/stm32_flash.c $(ST_DIR)/stm32_nvstore.c $(FW_APP_ALL)
ST_TDRV_test_hal        := $(addprefix $(ST_DIR)/,hal_stm32.c stm32_fault.c stm32_clock.c stm32_console.c stm32_task.c stm32_nvstore.c stm32_flash.c bxcan.c board_io_stm32.c) $(FW_APP_ALL)
ST_TDRV_test_task       := $(ST_DIR)/stm32_task.c $(ST_DIR)/stm32_clock.c
ST_TDRV_test_board_io   := $(ST_DIR)/board_io_stm32.c
ST_TDRV_test_safety     := $(addprefix $(ST_DIR)/,hal_stm32.c stm32_fault.c stm32_clock.c stm32_console.c stm32_task.c stm32_nvstore.c stm32_flash.c bxcan.c board_io_stm32.c) $(FW_APP_ALL)
ST_TDRV_test_boot       := $(addprefix $(ST_DIR)/,main_stm32.c hal_stm32.c stm32_fault.c stm32_clock.c stm32_console.c stm32_task.c stm32_nvstore.c stm32_flash.c bxcan.c board_io_stm32.c) $(FW_APP_ALL)
ST_TVARIANTS := gcc-fixed gcc-float clang-fixed asan-fixed

define ST_TEST_VARIANT
$(1)_STT := $$(patsubst tests/stm32/%.c,$(ST_OUT)/tests/$(1)/%,$(ST_TEST_SRC))
$(ST_OUT)/tests/$(1)/%: tests/stm32/%.c $(ST_TEST_SUP) $(ST_TEST_HDR) $(ST_HDR) $(wildcard $(ST_DIR)/*.c) $(FW_APP_ALL) $(FW_HDR) $$($(1)_LIB)
	@mkdir -p $$(@D)
	@echo "  LD [stm32-$(1)] $$@"
	$$(Q)$$(VCC_$(1)) $(WARN) $$(VFL_$(1)) -DSTM32_REG_MODEL=1 -D_POSIX_C_SOURCE=200809L $(INC) $(FW_INC) -Ifirmware/port/common -I$(ST_DIR) \
	  -Itests/stm32 $$< $(ST_TEST_SUP) $$(ST_TDRV_$$*) $$($(1)_LIB) $$(VLD_$(1)) -lcmocka -lm -o $$@
endef
$(foreach v,$(ST_TVARIANTS),$(eval $(call ST_TEST_VARIANT,$(v))))

test-stm32-unit: $(foreach v,$(ST_TVARIANTS),$($(v)_STT))
	@fail=0; for t in $^; do echo "=== $$t"; $$t || { echo "*** FAILED: $$t"; fail=1; }; done; exit $$fail

test-stm32: test-stm32-unit firmware-stm32 test-stm32-qemu flash-check ## the STM32F405 port: unit tests, the image in QEMU, the flash command lines

# ---- make flash --------------------------------------------------------------------------
# OpenOCD writes the ELF's sections only (sectors 0, 3, 4: the parameter store in sectors 1-2
# survives), verifies and resets; st-flash (FLASH_TOOL=stlink) writes the Intel HEX, which has
# the same ranges, verifies it (st-flash reads every written page back) and resets.
FLASH_TOOL ?= openocd
OPENOCD    ?= openocd
ST_FLASH   ?= st-flash
ST_OPENOCD_CFG := interface/stlink.cfg target/stm32f4x.cfg
ifeq ($(FLASH_TOOL),stlink)
ST_FLASH_CMD = $(ST_FLASH) --reset --format ihex write $(ST_OUT)/assg_ecu.hex
else
ST_FLASH_CMD = $(OPENOCD) $(foreach f,$(ST_OPENOCD_CFG),-f $(f)) -c "program $(ST_PRODUCT) verify reset exit"
endif
flash: firmware-stm32 ## programs a board over ST-Link (FLASH_TOOL=openocd|stlink, FLASH_DRY_RUN=1 prints the command)
ifeq ($(FLASH_DRY_RUN),1)
	@echo '$(ST_FLASH_CMD)'
else
	$(ST_FLASH_CMD)
endif

# What can be checked without a board: the command lines and the OpenOCD scripts they name.
.PHONY: flash-check
flash-check: tests/stm32/st_flash_check.py firmware-stm32
	$(Q)$(FW_PYTHON) tests/stm32/st_flash_check.py --make "$(MAKE)" --elf $(ST_PRODUCT) --hex $(ST_OUT)/assg_ecu.hex \
	  --openocd $(OPENOCD) --st-flash $(ST_FLASH) --readelf $(CROSS)readelf
