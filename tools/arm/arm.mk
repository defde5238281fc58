# arm.mk - the Cortex-M4 builds (included by the top Makefile after firmware.mk).
#
#   make firmware-arm   the STM32F4 image: .elf .bin .hex, size report and
#                       the budgets checked (tools/arm/budget.py)
#   make flash          write it with openocd (default) or st-flash:
#                       make flash FLASH_TOOL=stlink
#   make mps2-replay    the core and app under QEMU's mps2-an386 (semihosting),
#                       used by tests/py/test_arm_qemu.py and make bench
#
# Build configuration: CAN_BITRATE=500000 (default) or 1000000.

ARM_PREFIX  ?= arm-none-eabi-
ARM_CC      := $(ARM_PREFIX)gcc
ARM_OBJCOPY := $(ARM_PREFIX)objcopy
ARM_DIR     := $(BUILD)/arm
CAN_BITRATE ?= 500000
# -fno-schedule-insns: GCC's first scheduling pass (before register
# allocation) lengthens live ranges for a pipeline the single-issue M4 does
# not have; without it the tick spills less: 5,251 -> 5,173 instructions
# (tools/arm/arm_bench.py --quick), the second pass (after allocation) kept.
# -fno-tree-pre: partial redundancy elimination keeps values live across the
# corner loop for the same effect: 5,043 -> 4,995, and less flash.
# -fsplit-paths (of -O3): a join whose two paths are each short is duplicated
# into them: core 2,124 -> 2,114, tick 4,080 -> 4,070, no flash.  (Of -O3,
# -fpeel-loops would unroll the corner loop four times: -39 a tick for
# +1.4 KB of flash then; with the effect set fixed, which freed 3.7 KB, the
# loop is unrolled in wt_model_step itself: -57 for 3.3 KB.)
ARM_OPT     ?= -O2 -fno-schedule-insns -fno-tree-pre -fsplit-paths
# Soft-float ABI and no FPU instructions: the firmware is fixed-point, and
# budget.py checks that no floating-point symbol made it into the image.
ARM_CPU     := -mcpu=cortex-m4 -mthumb -mfloat-abi=soft
# WT_EFFECTS_FIXED_TABLE: the effect set fixed at the generated table's
# (firmware/core/wt_params.h): the effects' tests fold and the terms and
# nodes of the effects that are off go; a parameter sector of another set is
# refused (wt_stm32_params.c).
ARM_CFLAGS  := $(CWARN) $(ARM_OPT) -g $(ARM_CPU) -ffunction-sections -fdata-sections -fno-common \
               -fstack-usage -fcallgraph-info=su -DWT_EFFECTS_FIXED_TABLE
# Link-time optimisation for the app and the generated CAN code only: the
# cantools pack functions (one call per output frame, each reading its
# message struct again after every byte it stores, a uint8_t store aliasing
# it) inline into the tick, whose messages are locals: 4,355 -> 4,289
# instructions a tick (tools/arm/arm_bench.py --quick), 1.2 KB less flash.
# The core, the CRC and the ports stay out of it, so the functions the
# bench and the tests count (wt_app_tick, wt_model_step, wt_port_send ...)
# stay functions.  Their frames and call edges come from the link (the
# ltrans .su/.ci files, written beside the objects for budget.py).
# max-inline-insns-auto=40 (15 at -O2): two of the packs, which IPA-CP had
# cloned and left out of line, and some small helpers inline too: 4,191 ->
# 4,080 a tick, +384 B of flash (the same from 25 to 60; 80 inlines more
# and is slower).
ARM_LTO     := -flto --param max-inline-insns-auto=40
ARM_LTO_SRC := firmware/app/wt_app.c $(GEN)/wheeltherm_can.c
arm_lto     = $(if $(filter $(1),$(ARM_LTO_SRC)),$(ARM_LTO))
arm_lto_link = $(ARM_OPT) $(ARM_LTO) -g -ffunction-sections -fdata-sections -fno-common -fstack-usage \
               -fcallgraph-info=su -dumpdir $(1)/
ARM_INC     := -Ifirmware/core -Ifirmware/app -I$(GEN)
ARM_GEN     := $(CAN_GEN) $(GEN)/wt_can_scale.h $(GEN)/wt_params_table.c $(GEN)/wt_params_effects.h
ARM_HDR     := firmware/core/*.h $(APP_HDR)
ARM_FW_SRC  := $(CORE_SRC) $(APP_SRC) $(GEN)/wheeltherm_can.c $(GEN)/wt_params_table.c

STM32_DIR   := $(ARM_DIR)/stm32f4
STM32_SRC   := $(wildcard firmware/ports/stm32f4/*.c)
STM32_LD    := firmware/ports/stm32f4/stm32f405.ld
STM32_ELF   := $(STM32_DIR)/wheeltherm-stm32f4.elf
STM32_DEFS  := -DWT_CAN_BITRATE=$(CAN_BITRATE)u
STM32_LDFLAGS := -T $(STM32_LD) -nostartfiles --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections
# The budgets of issue 9, checked after every link.
ARM_BUDGET  := --flash-max 32768 --ram-max 8192 --stack-max 1024

MPS2_DIR    := $(ARM_DIR)/mps2
MPS2_SRC    := $(wildcard firmware/ports/mps2/*.c)
MPS2_ELF    := $(MPS2_DIR)/wt_mps2_replay.elf
MPS2_LDFLAGS := -T firmware/ports/mps2/mps2_an386.ld --specs=rdimon.specs --specs=nano.specs -Wl,--gc-sections

ARM_ICOUNT  := $(ARM_DIR)/wt_icount.so

.PHONY: firmware-arm flash mps2-replay arm-icount

# obj(dir, source, object name, extra flags): one object with its .su and .ci beside it
define arm_obj
$(1)/obj/$(3).o: $(2) $(ARM_HDR) $(ARM_GEN) $(wildcard $(dir $(2))*.h) tools/arm/arm.mk | setup
	@mkdir -p $$(@D)
	@rm -f $$(basename $$@).su $$(basename $$@).ci
	$(ARM_CC) $(ARM_CFLAGS) $(call arm_lto,$(2)) $(4) $(ARM_INC) -I$(dir $(2)) -c $$< -o $$@
endef
arm_objname = $(basename $(notdir $(1)))

$(foreach s,$(ARM_FW_SRC) $(STM32_SRC),$(eval $(call arm_obj,$(STM32_DIR),$(s),$(call arm_objname,$(s)),$(STM32_DEFS))))
# The table again, under its own name, for the parameter sector (wt_stm32_params.h).
$(eval $(call arm_obj,$(STM32_DIR),$(GEN)/wt_params_table.c,wt_params_sector,-Dwt_params_default=wt_stm32_params_sector_table))
STM32_OBJ := $(foreach s,$(ARM_FW_SRC) $(STM32_SRC),$(STM32_DIR)/obj/$(call arm_objname,$(s)).o) \
             $(STM32_DIR)/obj/wt_params_sector.o

$(foreach s,$(ARM_FW_SRC) $(MPS2_SRC),$(eval $(call arm_obj,$(MPS2_DIR),$(s),$(call arm_objname,$(s)),)))
MPS2_OBJ := $(foreach s,$(ARM_FW_SRC) $(MPS2_SRC),$(MPS2_DIR)/obj/$(call arm_objname,$(s)).o)

# The build configuration as a file whose date changes only with its value,
# so that `make firmware-arm CAN_BITRATE=1000000` rebuilds what depends on it.
STM32_CONFIG := $(STM32_DIR)/config.txt
$(STM32_CONFIG): FORCE
	@mkdir -p $(@D)
	@echo "CAN_BITRATE=$(CAN_BITRATE)" > $@.new; cmp -s $@.new $@ || mv $@.new $@; rm -f $@.new
$(STM32_DIR)/obj/wt_stm32_can.o: $(STM32_CONFIG)
.PHONY: FORCE
FORCE:

# Linked, the sector's CRC written in, then .bin/.hex and the budgets.
$(STM32_ELF): $(STM32_OBJ) $(STM32_LD) tools/arm/params_crc.py tools/arm/budget.py
	$(ARM_CC) $(ARM_CPU) $(call arm_lto_link,$(STM32_DIR)/obj) $(STM32_LDFLAGS) -Wl,-Map=$(STM32_DIR)/wheeltherm-stm32f4.map \
	    $(STM32_OBJ) -o $@.tmp
	$(PY) tools/arm/params_crc.py $@.tmp
	$(PY) tools/arm/budget.py $@.tmp --objdir $(STM32_DIR)/obj $(ARM_BUDGET) \
	    --entry wt_stm32_reset --isr wt_stm32_systick_irq,wt_stm32_can_tx_irq,wt_stm32_can_rx0_irq,wt_stm32_can_sce_irq,wt_stm32_fault
	mv $@.tmp $@

$(STM32_DIR)/wheeltherm-stm32f4.bin: $(STM32_ELF)
	$(ARM_OBJCOPY) -O binary $< $@
$(STM32_DIR)/wheeltherm-stm32f4.hex: $(STM32_ELF)
	$(ARM_OBJCOPY) -O ihex $< $@

firmware-arm: $(STM32_ELF) $(STM32_DIR)/wheeltherm-stm32f4.bin $(STM32_DIR)/wheeltherm-stm32f4.hex
	@$(PY) tools/arm/budget.py $(STM32_ELF) --objdir $(STM32_DIR)/obj $(ARM_BUDGET) --quiet-ok \
	    --entry wt_stm32_reset --isr wt_stm32_systick_irq,wt_stm32_can_tx_irq,wt_stm32_can_rx0_irq,wt_stm32_can_sce_irq,wt_stm32_fault

# No board here: documented, not run by any test.  The .hex carries the
# parameter sector at 0x0800C000 with the code; st-flash takes the .bin at
# the start of flash.
FLASH_TOOL ?= openocd
flash: firmware-arm
ifeq ($(FLASH_TOOL),stlink)
	st-flash --reset write $(STM32_DIR)/wheeltherm-stm32f4.bin 0x08000000
else
	openocd -f interface/stlink.cfg -f target/stm32f4x.cfg \
	    -c "program $(STM32_ELF) verify reset exit"
endif

$(MPS2_ELF): $(MPS2_OBJ) firmware/ports/mps2/mps2_an386.ld
	$(ARM_CC) $(ARM_CPU) $(call arm_lto_link,$(MPS2_DIR)/obj) $(MPS2_LDFLAGS) $(MPS2_OBJ) -o $@

mps2-replay: $(MPS2_ELF)

# The instruction-counting TCG plugin (host code, loaded by qemu-system-arm).
$(ARM_ICOUNT): tools/arm/wt_icount.c tools/arm/qemu_plugin_api.h
	@mkdir -p $(@D)
	$(CC) -std=c11 -Wall -Wextra -Werror -O2 -fPIC -shared -fvisibility=hidden $< -o $@

arm-icount: $(ARM_ICOUNT)

# Test image: the task hangs at tick 50, so that the watchdog is seen to
# stop being reloaded (tests/py/test_arm_stm32.py).
STM32_HANG_ELF := $(STM32_DIR)/test/wheeltherm-stm32f4-hang.elf
$(eval $(call arm_obj,$(STM32_DIR)/test,firmware/ports/stm32f4/wt_stm32_main.c,wt_stm32_main,$(STM32_DEFS) -DWT_STM32_TEST_HANG_AT_TICK=50))
$(STM32_HANG_ELF): $(filter-out %/wt_stm32_main.o,$(STM32_OBJ)) $(STM32_DIR)/test/obj/wt_stm32_main.o $(STM32_LD) tools/arm/params_crc.py
	$(ARM_CC) $(ARM_CPU) $(call arm_lto_link,$(@D)) $(STM32_LDFLAGS) $(filter %.o,$^) -o $@
	$(PY) tools/arm/params_crc.py $@

# Test image: an undefined instruction at tick 50, for the fault handler.
STM32_FAULT_ELF := $(STM32_DIR)/test/wheeltherm-stm32f4-fault.elf
$(eval $(call arm_obj,$(STM32_DIR)/test,firmware/ports/stm32f4/wt_stm32_main.c,wt_stm32_main_fault,$(STM32_DEFS) -DWT_STM32_TEST_FAULT_AT_TICK=50))
$(STM32_FAULT_ELF): $(filter-out %/wt_stm32_main.o,$(STM32_OBJ)) $(STM32_DIR)/test/obj/wt_stm32_main_fault.o $(STM32_LD) tools/arm/params_crc.py
	$(ARM_CC) $(ARM_CPU) $(call arm_lto_link,$(@D)) $(STM32_LDFLAGS) $(filter %.o,$^) -o $@
	$(PY) tools/arm/params_crc.py $@

# The M4's SMLAL/SMMULR products against wt_num.h's portable forms, on the
# M4 under QEMU (tests/py/test_arm_num.py; tools/mutate.py for wt_num.h).
NUM_CHECK_ELF := $(MPS2_DIR)/test/wt_num_dsp_check.elf
$(eval $(call arm_obj,$(MPS2_DIR)/test,tests/arm/wt_num_dsp_check.c,wt_num_dsp_check,-DWT_NUM_SATURATE_HOOK=wt_num_check_saturated))
$(NUM_CHECK_ELF): $(MPS2_DIR)/test/obj/wt_num_dsp_check.o $(MPS2_DIR)/obj/wt_mps2_vectors.o firmware/ports/mps2/mps2_an386.ld
	$(ARM_CC) $(ARM_CPU) $(MPS2_LDFLAGS) $(filter %.o,$^) -o $@

# What the tests under tests/py/test_arm_*.py run.
ARM_TEST_IMAGES := $(STM32_ELF) $(STM32_HANG_ELF) $(STM32_FAULT_ELF) $(MPS2_ELF) $(NUM_CHECK_ELF) $(ARM_ICOUNT)
arm-test-images: $(ARM_TEST_IMAGES)
test-py: $(ARM_TEST_IMAGES)
bench: $(ARM_TEST_IMAGES)
.PHONY: arm-test-images
