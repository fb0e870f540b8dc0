# ECU firmware (docs/firmware.md, docs/porting.md).  Included by the top-level
# Makefile, which defines BUILD, CC, CROSS, Q, WARN, INC, lib_src, LIB_HDR, ARM_FLAGS,
# ARM_M0, gcc-fixed_LIB, gcc-float_LIB, asan-*_LIB and gcc-float_SIM.
#
#   make firmware       $(BUILD)/arm/assg_ecu.{elf,bin,hex,map}: Cortex-M4F, fixed-point library
#                       (the product image), the Cortex-M0+ image, their sizes against the
#                       budgets, and the worst-path stack report of both
#   make test-target    processor-in-the-loop in QEMU (mps2-an386): bit-exact replay of the
#                       host's records, the closed loop with the plant on the target, the
#                       cost per controller step -> results/bench_target.md
#   make profile-target per-function instruction profile of the M4 bench image (QEMU exec
#                       trace, ~1 min, not in make test) -> results/profile_m4_fixed.md
#   make test-firmware  cmocka tests of the application with the HAL mocked
#                       (gcc and clang, float and fixed, and gcc under ASan + UBSan)
#   make fw-linux       $(BUILD)/linux/assg_ecu (fixed) and assg_ecu-float: the virtual ECU
#
# Variables: FW_PYTHON (python3, standard library only), QEMU (qemu-system-arm),
# FW_PIL_CTLS (controllers replayed and measured), FW_CLOSED_CTLS (controllers
# run in closed loop on the target; each takes ~10 s of QEMU time).

FW_PYTHON      ?= python3
QEMU           ?= qemu-system-arm
FW_PIL_CTLS    ?= pid fpid smcpid assg
FW_CLOSED_CTLS ?= assg pid

FW_GEN   := $(BUILD)/fw-gen
FW_ARM   := $(BUILD)/arm
FW_LNX   := $(BUILD)/linux
FW_PIL   := $(FW_ARM)/pil
FW_TEST  := $(BUILD)/fw-test

FW_APP_SRC  := $(sort $(wildcard firmware/app/*.c))
# the CAN codec, generated from the DBC by cantools (mk/can.mk: make can-gen)
FW_CAN_SRC  := firmware/can/gen/assg_can.c
FW_APP_ALL  := $(FW_APP_SRC) $(FW_CAN_SRC)
FW_HDR      := $(wildcard firmware/app/*.h firmware/hal/*.h firmware/port/common/*.h) \
               $(wildcard lib/assg/include/assg/*.h) $(FW_GEN)/ecu_param_defaults.h $(FW_GEN)/ctl_schema.h \
               firmware/can/gen/assg_can.h
FW_INC      := -Ifirmware/hal -Ifirmware/app -Ifirmware/can/gen -I$(FW_GEN)
FW_CMN_INC  := -Ifirmware/port/common -Ihost_sim/include
FW_PORT     := firmware/port/mps2_an386
FW_PORT_HDR := $(wildcard $(FW_PORT)/*.h)
FW_INI      := params/ctl_pid.ini params/ctl_fpid.ini params/ctl_smcpid.ini params/ctl_assg.ini \
               params/ctl_pid_ff.ini params/ctl_assg_ff.ini params/ctl_adrc.ini params/ctl_smithpid.ini \
               scenarios/sine.ini scenarios/trapezoid.ini

# ---- generated sources --------------------------------------------------------
$(FW_GEN)/ecu_param_defaults.h: firmware/tools/gen_params.py $(FW_INI)
	@mkdir -p $(@D)
	@echo "  GEN $@"
	$(Q)$(FW_PYTHON) $< $@ $(FW_INI)

# the controller parameters' tables (params/schema.toml; docs/architecture.md, "The parameter schema")
$(FW_GEN)/ctl_schema.h: firmware/tools/gen_schema.py params/schema.toml
	@mkdir -p $(@D)
	@echo "  GEN $@"
	$(Q)$(FW_PYTHON) $< $@ params/schema.toml

$(FW_GEN)/ecu_scn_builtin.c: firmware/tools/gen_scenario.py firmware/tools/gen_params.py scenarios/sine.ini
	@mkdir -p $(@D)
	@echo "  GEN $@"
	$(Q)$(FW_PYTHON) $< $@ scenarios/sine.ini

# ---- Cortex-M builds ----------------------------------------------------------
# Library flags as the top-level ARM rules (ARM_FLAGS, ARM_M0), plus the stack
# usage and the call graph of every function for the stack report.
FW_ARM_CC   := $(CROSS)gcc
FW_ARM_XTRA := -g -fstack-usage -fcallgraph-info=su
FW_ARM_LD   := -nostartfiles --specs=nano.specs -L$(FW_PORT) -Wl,--gc-sections
# The images leave the parameter names out (ecu_params.c: ECU_PARAM_NAMES).
FW_CFL_m4-fixed := $(ARM_FLAGS) -DASSG_FIXED=1 -DECU_PARAM_NAMES=0 -DASSG_NO_FORCE_INLINE
FW_CFL_m4-float := $(ARM_FLAGS) -DECU_PARAM_NAMES=0
FW_CFL_m0-fixed := $(ARM_M0) -DASSG_FIXED=1 -DECU_PARAM_NAMES=0
# The exception frame an interrupt pushes: 26 words with the FPU context, 8 without.
FW_XFRAME_m4-fixed := 104
FW_XFRAME_m4-float := 104
FW_XFRAME_m0-fixed := 32

# By layer: the application sees the library, hal.h, its own headers and the generated
# codec and defaults (FW_APP_INC); the ports see the rest (FW_ARM_INC).
FW_APP_INC  := $(LIB_INC) $(FW_INC)
FW_ARM_INC  := $(FW_APP_INC) -Ifirmware/port/common -Ihost_sim/include
FW_PORT_PRODUCT := startup semihost hal_mps2 board_io_loopback main_mps2
FW_SIM_SRC      := host_sim/src/eha_plant.c host_sim/src/eha_sensor.c
# Functions reached through the HAL table (indirect calls of the application).
FW_INDIRECT := mps2_time_us,board_pos_read,board_motor_set,mps2_wdg_feed,mps2_reset_cause,mps2_nv_read,mps2_nv_write,mps2_status_out

define FW_ARM_VARIANT
$(1)_FWD   := $(FW_ARM)/$(1)
$(1)_FWLIB := $$(patsubst lib/assg/src/%.c,$$($(1)_FWD)/lib/%.o,$$(call lib_src,$(1)))
$(1)_FWAPP := $$(patsubst firmware/app/%.c,$$($(1)_FWD)/app/%.o,$(FW_APP_SRC)) $$($(1)_FWD)/can/assg_can.o

$$($(1)_FWD)/can/%.o: firmware/can/gen/%.c firmware/can/gen/%.h
	@mkdir -p $$(@D)
	@echo "  CC [arm-$(1)] $$<"
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) -c $$< -o $$@

$$($(1)_FWD)/lib/%.o: lib/assg/src/%.c $(LIB_HDR)
	@mkdir -p $$(@D)
	@echo "  CC [arm-$(1)] $$<"
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) $(LIB_INC) -c $$< -o $$@

# The application runs once per tick around the controller: size before speed
# (the library's inner loops keep their forced inlining: lib/assg/include/assg/scalar.h).
$$($(1)_FWD)/app/%.o: firmware/app/%.c $(FW_HDR)
	@mkdir -p $$(@D)
	@echo "  CC [arm-$(1)] $$<"
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) -DASSG_NO_FORCE_INLINE $(FW_APP_INC) -c $$< -o $$@

$$($(1)_FWD)/port/%.o: $(FW_PORT)/%.c $(FW_HDR) $(FW_PORT_HDR)
	@mkdir -p $$(@D)
	@echo "  CC [arm-$(1)] $$<"
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) $(FW_ARM_INC) -I$(FW_PORT) -c $$< -o $$@

$$($(1)_FWD)/common/%.o: firmware/port/common/%.c $(FW_HDR)
	@mkdir -p $$(@D)
	@echo "  CC [arm-$(1)] $$<"
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) $(FW_ARM_INC) -c $$< -o $$@

$$($(1)_FWD)/gen/ecu_scn_builtin.o: $(FW_GEN)/ecu_scn_builtin.c $(FW_HDR)
	@mkdir -p $$(@D)
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) $(FW_ARM_INC) -c $$< -o $$@

$$($(1)_FWD)/sim/%.o: host_sim/src/%.c $$(wildcard host_sim/include/sim/*.h)
	@mkdir -p $$(@D)
	@echo "  CC [arm-$(1)] $$<"
	$$(Q)$(FW_ARM_CC) $(WARN) $$(FW_CFL_$(1)) $(FW_ARM_XTRA) $(SIM_INC) -c $$< -o $$@

$$($(1)_FWD)/pil/records.o: $(FW_PIL)/records.S
	@mkdir -p $$(@D)
	$$(Q)$(FW_ARM_CC) $$(FW_CFL_$(1)) -c $$< -o $$@

$(1)_PRODUCT_OBJ := $$(addprefix $$($(1)_FWD)/port/,$$(addsuffix .o,$(FW_PORT_PRODUCT))) $$($(1)_FWAPP) $$($(1)_FWLIB)
$(1)_PIL_BASE    := $$($(1)_FWD)/port/startup.o $$($(1)_FWD)/port/semihost.o $$($(1)_FWD)/gen/ecu_scn_builtin.o \
                    $$($(1)_FWD)/common/ecu_scn.o $$($(1)_FWD)/common/ecu_replay.o $$($(1)_FWAPP) $$($(1)_FWLIB)
endef
$(foreach v,m4-fixed m4-float m0-fixed,$(eval $(call FW_ARM_VARIANT,$(v))))

# link: objects, linker script, output; prints the map and the size
define FW_LINK
	@mkdir -p $(@D)
	@echo "  LD $@"
	$(Q)$(FW_ARM_CC) $(2) $(FW_ARM_LD) -T $(3) -Wl,-Map=$(basename $@).map $(1) -lm -o $@
endef

FW_PRODUCT_M4    := $(FW_ARM)/assg_ecu.elf
FW_PRODUCT_M4FL  := $(FW_ARM)/assg_ecu-float.elf
FW_PRODUCT_M0    := $(FW_ARM)/assg_ecu-m0plus.elf

$(FW_PRODUCT_M4): $(m4-fixed_PRODUCT_OBJ) $(FW_PORT)/product.ld $(FW_PORT)/sections.ld
	$(call FW_LINK,$(m4-fixed_PRODUCT_OBJ),$(FW_CFL_m4-fixed),product.ld)
$(FW_PRODUCT_M4FL): $(m4-float_PRODUCT_OBJ) $(FW_PORT)/product.ld $(FW_PORT)/sections.ld
	$(call FW_LINK,$(m4-float_PRODUCT_OBJ),$(FW_CFL_m4-float),product.ld)
$(FW_PRODUCT_M0): $(m0-fixed_PRODUCT_OBJ) $(FW_PORT)/product-m0.ld $(FW_PORT)/sections.ld
	$(call FW_LINK,$(m0-fixed_PRODUCT_OBJ),$(FW_CFL_m0-fixed),product-m0.ld)

%.bin: %.elf
	$(Q)$(CROSS)objcopy -O binary $< $@
%.hex: %.elf
	$(Q)$(CROSS)objcopy -O ihex $< $@

# Stack report: every function's frame from -fstack-usage / -fcallgraph-info, the
# worst path from main plus every interrupt handler on top (docs/firmware.md).
$(FW_ARM)/stack_report.txt: $(FW_PRODUCT_M4) $(FW_PRODUCT_M0) scripts/stack_report.py
	$(Q)$(FW_PYTHON) scripts/stack_report.py --elf $(FW_PRODUCT_M4) --objdump $(CROSS)objdump --nm $(CROSS)nm \
	  --ci $(m4-fixed_PRODUCT_OBJ:.o=.ci) --indirect $(FW_INDIRECT) --isr SysTick_Handler,NMI_Handler --extra ecu_app_tick \
	  --exception-frame $(FW_XFRAME_m4-fixed) --check-stack > $@.m4
	$(Q)$(FW_PYTHON) scripts/stack_report.py --elf $(FW_PRODUCT_M0) --objdump $(CROSS)objdump --nm $(CROSS)nm \
	  --ci $(m0-fixed_PRODUCT_OBJ:.o=.ci) --indirect $(FW_INDIRECT) --isr SysTick_Handler,NMI_Handler --extra ecu_app_tick \
	  --exception-frame $(FW_XFRAME_m0-fixed) --check-stack > $@.m0
	$(Q)cat $@.m4 $@.m0 > $@ && rm -f $@.m4 $@.m0

.PHONY: firmware fw-size fw-linux test-target test-firmware
firmware: ## ECU images for the Cortex-M4F and M0+ in build/arm/, sizes, stack
firmware: $(FW_PRODUCT_M4) $(FW_PRODUCT_M4:.elf=.bin) $(FW_PRODUCT_M4:.elf=.hex) \
          $(FW_PRODUCT_M0) $(FW_PRODUCT_M0:.elf=.bin) $(FW_PRODUCT_M0:.elf=.hex) $(FW_PRODUCT_M4FL) \
          $(FW_ARM)/stack_report.txt
	@$(CROSS)size $(FW_PRODUCT_M4) $(FW_PRODUCT_M0) $(FW_PRODUCT_M4FL)
	@$(FW_PYTHON) scripts/stack_report.py --budget $(FW_PRODUCT_M4) $(FW_PRODUCT_M0):64 $(FW_PRODUCT_M4FL) \
	  --size $(CROSS)size --nm $(CROSS)nm
	@grep -h "^WORST" $(FW_ARM)/stack_report.txt
	@echo "  firmware: $(FW_PRODUCT_M4) (.bin .hex .map), $(FW_PRODUCT_M0); stack report $(FW_ARM)/stack_report.txt"

# ---- Linux port: the virtual ECU ------------------------------------------------
# the CAN transports of the port (can_port.h): socketcan and python-can's udp_multicast (msgpack-c)
FW_LNX_CAN := firmware/port/linux/can_port.c firmware/port/linux/can_socketcan.c \
              firmware/port/linux/can_udpmc.c firmware/port/linux/can_udpmc_codec.c
FW_LNX_HDR := $(wildcard firmware/port/linux/*.h)
FW_LNX_SRC := $(FW_APP_ALL) firmware/port/common/ecu_scn.c firmware/port/common/ecu_sim.c \
              firmware/port/common/ecu_replay.c firmware/port/linux/main_linux.c firmware/port/linux/nv_file.c \
              $(FW_LNX_CAN) host_sim/sil/scenario.c host_sim/src/ini_lines.c
FW_LNX_CFL := $(WARN) -O2 -g -D_POSIX_C_SOURCE=200809L $(INC) -Ihost_sim/sil $(FW_INC) -Ifirmware/port/common \
              -Ifirmware/port/linux
FW_LNX_LIBS := -lmsgpackc -lm

$(FW_LNX)/assg_ecu: $(FW_LNX_SRC) $(FW_GEN)/ecu_scn_builtin.c $(FW_HDR) $(FW_LNX_HDR) $(gcc-fixed_LIB) $(gcc-float_SIM)
	@mkdir -p $(@D)
	@echo "  LD $@"
	$(Q)$(CC) $(FW_LNX_CFL) -DASSG_FIXED=1 $(FW_LNX_SRC) $(FW_GEN)/ecu_scn_builtin.c $(gcc-float_SIM) $(gcc-fixed_LIB) $(FW_LNX_LIBS) -o $@
$(FW_LNX)/assg_ecu-float: $(FW_LNX_SRC) $(FW_GEN)/ecu_scn_builtin.c $(FW_HDR) $(FW_LNX_HDR) $(gcc-float_LIB) $(gcc-float_SIM)
	@mkdir -p $(@D)
	@echo "  LD $@"
	$(Q)$(CC) $(FW_LNX_CFL) $(FW_LNX_SRC) $(FW_GEN)/ecu_scn_builtin.c $(gcc-float_SIM) $(gcc-float_LIB) $(FW_LNX_LIBS) -o $@

fw-linux: $(FW_LNX)/assg_ecu $(FW_LNX)/assg_ecu-float ## the Linux virtual ECU build/linux/assg_ecu (and -float)

# ---- processor in the loop (QEMU) ------------------------------------------------
FW_QEMU := $(QEMU) -M mps2-an386 -nographic -monitor none -semihosting-config enable=on,target=native

# 1. the host records the sinusoid, per controller (fixed build, virtual clock)
$(FW_PIL)/rec_%.bin $(FW_PIL)/host_%.json: $(FW_LNX)/assg_ecu
	@mkdir -p $(@D)
	$(Q)$(FW_LNX)/assg_ecu --controller $* --accel 0 --metrics --record $(FW_PIL)/rec_$*.bin > $(FW_PIL)/host_$*.json

# the float build's host runs, for the float closed-loop image
$(FW_PIL)/host_float_%.json: $(FW_LNX)/assg_ecu-float
	@mkdir -p $(@D)
	$(Q)$(FW_LNX)/assg_ecu-float --controller $* --accel 0 --metrics > $@

$(FW_PIL)/records.S: $(foreach c,$(FW_PIL_CTLS),$(FW_PIL)/rec_$(c).bin) mk/firmware.mk
	@mkdir -p $(@D)
	$(Q){ echo "/* Generated by mk/firmware.mk: the host's records, linked as constant tables. */"; \
	  for c in $(FW_PIL_CTLS); do \
	    printf '\t.section .rodata.rec_%s,"a"\n\t.balign 4\nrec_%s:\n\t.incbin "%s"\nrec_%s_end:\n' $$c $$c $(abspath $(FW_PIL))/rec_$$c.bin $$c; \
	  done; \
	  printf '\t.section .rodata.pil_records,"a"\n\t.balign 4\n\t.global pil_records\npil_records:\n'; \
	  for c in $(FW_PIL_CTLS); do printf '\t.word rec_%s, rec_%s_end - rec_%s\n' $$c $$c $$c; done; \
	  printf '\t.word 0, 0\n'; } > $@

FW_PIL_REPLAY_M4 := $(FW_PIL)/replay-m4.elf
FW_PIL_REPLAY_M0 := $(FW_PIL)/replay-m0plus.elf
FW_PIL_CLOSED    := $(FW_PIL)/closed-m4.elf
FW_PIL_CLOSED_FL := $(FW_PIL)/closed-m4-float.elf
FW_PIL_BENCH_FX  := $(FW_PIL)/bench-m4-fixed.elf
FW_PIL_BENCH_FL  := $(FW_PIL)/bench-m4-float.elf
FW_PIL_BENCH_M0  := $(FW_PIL)/bench-m0plus-fixed.elf

$(FW_PIL_REPLAY_M4): $(m4-fixed_FWD)/port/pil_replay.o $(m4-fixed_FWD)/pil/records.o $(m4-fixed_PIL_BASE) $(FW_PORT)/pil.ld
	$(call FW_LINK,$(filter %.o,$^),$(FW_CFL_m4-fixed),pil.ld)
$(FW_PIL_REPLAY_M0): $(m0-fixed_FWD)/port/pil_replay.o $(m0-fixed_FWD)/pil/records.o $(m0-fixed_PIL_BASE) $(FW_PORT)/pil.ld
	$(call FW_LINK,$(filter %.o,$^),$(FW_CFL_m0-fixed),pil.ld)
$(FW_PIL_CLOSED): $(m4-fixed_FWD)/port/pil_closed.o $(m4-fixed_FWD)/common/ecu_sim.o \
                  $(addprefix $(m4-fixed_FWD)/sim/,eha_plant.o eha_sensor.o) $(m4-fixed_PIL_BASE) $(FW_PORT)/pil.ld
	$(call FW_LINK,$(filter %.o,$^),$(FW_CFL_m4-fixed),pil.ld)
$(FW_PIL_CLOSED_FL): $(m4-float_FWD)/port/pil_closed.o $(m4-float_FWD)/common/ecu_sim.o \
                     $(addprefix $(m4-float_FWD)/sim/,eha_plant.o eha_sensor.o) $(m4-float_PIL_BASE) $(FW_PORT)/pil.ld
	$(call FW_LINK,$(filter %.o,$^),$(FW_CFL_m4-float),pil.ld)
$(FW_PIL_BENCH_FX): $(m4-fixed_FWD)/port/pil_bench.o $(m4-fixed_FWD)/pil/records.o $(m4-fixed_PIL_BASE) $(FW_PORT)/pil.ld
	$(call FW_LINK,$(filter %.o,$^),$(FW_CFL_m4-fixed),pil.ld)
$(FW_PIL_BENCH_M0): $(m0-fixed_FWD)/port/pil_bench.o $(m0-fixed_FWD)/pil/records.o $(m0-fixed_PIL_BASE) $(FW_PORT)/pil.ld
	$(call FW_LINK,$(filter %.o,$^),$(FW_CFL_m0-fixed),pil.ld)
# The float bench replays the fixed build's records: the sensor and reference
# values of the record are converted (Q16.16 -> float) by the float build of pil_bench.
$(FW_PIL_BENCH_FL): $(m4-float_FWD)/port/pil_bench.o $(m4-float_FWD)/pil/records.o $(m4-float_PIL_BASE) $(FW_PORT)/pil.ld
	$(call FW_LINK,$(filter %.o,$^),$(FW_CFL_m4-float),pil.ld)

FW_PIL_IMAGES := $(FW_PIL_REPLAY_M4) $(FW_PIL_REPLAY_M0) $(FW_PIL_CLOSED) $(FW_PIL_CLOSED_FL) $(FW_PIL_BENCH_FX) $(FW_PIL_BENCH_FL) $(FW_PIL_BENCH_M0)

# Each QEMU run writes its console to a log; a run that fails prints it and says how it ended.
# QEMU_TIMEOUT only catches a hang: a run takes 5-30 s on a quiet machine and several times that on
# a loaded one (the instruction counts under -icount do not depend on the load).
QEMU_TIMEOUT ?= 900
# $(call FW_QEMU_RUN,qemu command line): runs it, console to $@ (also used by mk/stm32.mk)
define FW_QEMU_RUN
	$(Q)timeout $(QEMU_TIMEOUT) $(1) > $@.tmp 2>&1; rc=$$?; cat $@.tmp; \
	  if [ $$rc = 124 ]; then echo "*** $< still running after $(QEMU_TIMEOUT) s (QEMU_TIMEOUT)"; exit 1; fi; \
	  if [ $$rc != 0 ]; then echo "*** $< exited with $$rc"; exit 1; fi; mv $@.tmp $@
endef
$(FW_PIL)/replay-%.log: $(FW_PIL)/replay-%.elf
	@echo "  QEMU $<"
	$(call FW_QEMU_RUN,$(FW_QEMU) -kernel $<)
$(FW_PIL)/closed-%.log: $(FW_PIL_CLOSED)
	@echo "  QEMU $< (controller $*)"
	$(call FW_QEMU_RUN,$(FW_QEMU) -kernel $< -append "ctl=$*")
$(FW_PIL)/closed-float-%.log: $(FW_PIL_CLOSED_FL)
	@echo "  QEMU $< (controller $*)"
	$(call FW_QEMU_RUN,$(FW_QEMU) -kernel $< -append "ctl=$*")
$(FW_PIL)/bench-%.log: $(FW_PIL)/bench-%.elf
	@echo "  QEMU -icount shift=0 $<"
	$(call FW_QEMU_RUN,$(FW_QEMU) -icount shift=0 -kernel $<)
$(FW_PIL)/product-m4.log: $(FW_PRODUCT_M4)
	@echo "  QEMU -icount shift=0 $< (2000 ticks at 1 kHz)"
	$(call FW_QEMU_RUN,$(FW_QEMU) -icount shift=0 -kernel $< -append "ticks=2000")

FW_PIL_LOGS := $(FW_PIL)/replay-m4.log $(FW_PIL)/replay-m0plus.log \
               $(foreach c,$(FW_CLOSED_CTLS),$(FW_PIL)/closed-$(c).log $(FW_PIL)/closed-float-$(c).log) \
               $(FW_PIL)/bench-m4-fixed.log $(FW_PIL)/bench-m4-float.log $(FW_PIL)/bench-m0plus-fixed.log \
               $(FW_PIL)/product-m4.log

test-target: ## QEMU mps2-an386: bit-exact replay, closed loop, instructions per step
test-target: $(FW_PIL_LOGS) $(foreach c,$(FW_PIL_CTLS),$(FW_PIL)/host_$(c).json) \
             $(foreach c,$(FW_CLOSED_CTLS),$(FW_PIL)/host_float_$(c).json) firmware/tools/pil_check.py \
             $(FW_PRODUCT_M4) $(FW_PRODUCT_M0) $(FW_PRODUCT_M4FL)
	$(Q)$(FW_PYTHON) firmware/tools/pil_check.py --pil $(FW_PIL) --ctls "$(FW_PIL_CTLS)" \
	  --closed "$(FW_CLOSED_CTLS)" --sizes $(FW_PRODUCT_M4),$(FW_PRODUCT_M0),$(FW_PRODUCT_M4FL) \
	  --size-tool $(CROSS)size --stack $(FW_ARM)/stack_report.txt --out results/bench_target.md

$(FW_PIL_LOGS): | $(FW_ARM)/stack_report.txt

# ---- cmocka tests of the application, HAL mocked --------------------------------------
FW_TEST_SRC  := $(sort $(wildcard tests/firmware/test_*.c))
FW_TEST_SUP  := $(filter-out $(FW_TEST_SRC),$(wildcard tests/firmware/*.c))
FW_TEST_HDR  := $(wildcard tests/firmware/*.h)
FW_TVARIANTS := gcc-float gcc-fixed clang-float clang-fixed asan-float asan-fixed
# test programs that need more than the app: the SIL's parameter loader, the virtual hardware
FW_TEXTRA_test_params_sil := host_sim/sil/ctl_params.c host_sim/src/ini_lines.c
FW_TEXTRA_test_param_schema := $(FW_TEXTRA_test_params_sil)
# (the pattern rule's prerequisites do not name the extras: these two depend on the SIL's reader)
$(foreach v,$(FW_TVARIANTS),$(FW_TEST)/$(v)/test_params_sil $(FW_TEST)/$(v)/test_param_schema): \
  $(FW_TEXTRA_test_params_sil) host_sim/sil/ctl_params.h
# the output check's test replaces the controller's command (tests/firmware/test_output_check.c)
FW_TLIBS_test_output_check := -Wl,--wrap=ecu_ctl_step_info
FW_TLIBS_test_ctl_kinds := -Wl,--wrap=ecu_ctl_step_info
FW_TEXTRA_test_sim_replay := firmware/port/common/ecu_scn.c firmware/port/common/ecu_sim.c \
                             firmware/port/common/ecu_replay.c $(FW_GEN)/ecu_scn_builtin.c
FW_TSIM_test_sim_replay   := 1
FW_TEXTRA_test_scn_passive := $(FW_TEXTRA_test_sim_replay)
FW_TSIM_test_scn_passive   := 1

# The application and the mock are compiled once per variant (objects in obj/, the same flags as the
# programs) and linked into every test program of the variant, not compiled again for each program.
FW_TEST_CFL = $(WARN) -D_POSIX_C_SOURCE=200809L $(INC) -Ihost_sim/sil $(FW_INC) -Ifirmware/port/common -Itests/firmware
define FW_TEST_VARIANT
$(1)_FWT := $$(patsubst tests/firmware/%.c,$(FW_TEST)/$(1)/%,$(FW_TEST_SRC))
$(1)_FWTO := $$(patsubst %.c,$(FW_TEST)/$(1)/obj/%.o,$(FW_TEST_SUP) $(FW_APP_ALL))
$$($(1)_FWTO): $(FW_TEST)/$(1)/obj/%.o: %.c $(FW_TEST_HDR) $(FW_HDR)
	@mkdir -p $$(@D)
	$$(Q)$$(VCC_$(1)) $$(FW_TEST_CFL) $$(VFL_$(1)) -c $$< -o $$@
$(FW_TEST)/$(1)/%: tests/firmware/%.c $$($(1)_FWTO) $(FW_TEST_HDR) $(FW_HDR) $$($(1)_LIB) $(gcc-float_SIM) $(FW_GEN)/ecu_scn_builtin.c
	@mkdir -p $$(@D)
	@echo "  LD [fw-$(1)] $$@"
	$$(Q)$$(VCC_$(1)) $$(FW_TEST_CFL) $$(VFL_$(1)) \
	  $$< $$($(1)_FWTO) $$(FW_TEXTRA_$$*) $$(if $$(FW_TSIM_$$*),$(gcc-float_SIM)) $$($(1)_LIB) $$(VLD_$(1)) \
	  $$(FW_TLIBS_$$*) -lcmocka -lm -o $$@
endef
$(foreach v,$(FW_TVARIANTS),$(eval $(call FW_TEST_VARIANT,$(v))))

# clang also compiles the Linux port (warnings are errors there too)
FW_LNX_CLANG := $(patsubst firmware/port/linux/%.c,$(FW_TEST)/clang-check/%.o,firmware/port/linux/main_linux.c $(FW_LNX_CAN))
$(FW_TEST)/clang-check/%.o: firmware/port/linux/%.c $(FW_HDR) $(FW_LNX_HDR)
	@mkdir -p $(@D)
	$(Q)$(CLANG) $(FW_LNX_CFL) -DASSG_FIXED=1 -c $< -o $@

test-firmware: $(foreach v,$(FW_TVARIANTS),$($(v)_FWT)) $(FW_LNX_CLANG) ## cmocka tests of the ECU application, HAL mocked
	@fail=0; for t in $(foreach v,$(FW_TVARIANTS),$($(v)_FWT)); do \
	  echo "=== $$t"; \
	  $$t || { echo "*** FAILED: $$t"; fail=1; }; \
	done; exit $$fail

# make profile-target: where the instructions of the bench image go, per function
# (QEMU exec trace, scripts/qemu_profile.py; about a minute; not part of make test)
.PHONY: profile-target
profile-target: $(FW_PIL_BENCH_FX) ## per-function instruction profile of the M4 bench image
	$(Q)mkdir -p results
	$(Q)QEMU=$(QEMU) CROSS=$(CROSS) $(FW_PYTHON) scripts/qemu_profile.py $(FW_PIL_BENCH_FX) --top 40 --annotate assg__gm11_fit \
	  --out results/profile_m4_fixed.md > /dev/null
	@echo "profile-target: wrote results/profile_m4_fixed.md"
