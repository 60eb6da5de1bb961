# The STM32F405/F407 image (included by firmware/Makefile; docs/firmware.md).
#
#   make stm32 [RATE_HZ=1000] [BAUD=2000000] [HSE_HZ=8000000] [WATCHDOG_MS=30]
#
# builds build/stm32f4/maglev_daq.elf and .bin (flash at 0x08000000) with Debian's
# gcc-arm-none-eabi and newlib (nano: only memcpy, memmove and memset are linked from it).
# A change of the variables rebuilds (build/stm32f4/settings); STM32_BUILD=build/other puts an image
# built with other settings beside the default one (the QEMU tests build 100 and 500 Hz images so).
# WATCHDOG_MS (unset: board.h's 30 ms) is for test images only (board.h).

ARM_CC ?= arm-none-eabi-gcc
ARM_OBJCOPY ?= arm-none-eabi-objcopy
ARM_SIZE ?= arm-none-eabi-size
RATE_HZ ?= 1000
BAUD ?= 2000000
HSE_HZ ?= 8000000

STM32_BUILD ?= $(BUILD)/stm32f4
STM32_SOURCES := stm32f4/startup.c stm32f4/hal.c stm32f4/main.c $(CORE_SOURCES)
STM32_HEADERS := stm32f4/board.h stm32f4/registers.h stm32f4/hal.h $(CORE_HEADERS)
STM32_ARCH := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
STM32_CFLAGS := -std=c11 $(STM32_ARCH) -O2 -ffreestanding -ffunction-sections -fdata-sections -g \
    $(WARNINGS) -Icore -Istm32f4 -DMLV_RATE_HZ=$(RATE_HZ)u -DMLV_BAUD=$(BAUD)u -DMLV_HSE_HZ=$(HSE_HZ)u \
    $(if $(WATCHDOG_MS),-DMLV_WATCHDOG_MS=$(WATCHDOG_MS)u)
STM32_LDFLAGS := -nostartfiles --specs=nano.specs -T stm32f4/stm32f405.ld -Wl,--gc-sections \
    -Wl,-Map=$(STM32_BUILD)/maglev_daq.map

.PHONY: stm32 FORCE
stm32: $(STM32_BUILD)/maglev_daq.elf $(STM32_BUILD)/maglev_daq.bin
	$(ARM_SIZE) $(STM32_BUILD)/maglev_daq.elf

# The flags as a file that changes only when they do.
$(STM32_BUILD)/settings: FORCE
	@mkdir -p $(dir $@)
	@echo '$(ARM_CC) $(STM32_CFLAGS) $(STM32_LDFLAGS)' | cmp -s - $@ \
	    || echo '$(ARM_CC) $(STM32_CFLAGS) $(STM32_LDFLAGS)' > $@

$(STM32_BUILD)/maglev_daq.elf: $(STM32_SOURCES) $(STM32_HEADERS) stm32f4/stm32f405.ld stm32f4/stm32f4.mk \
    $(STM32_BUILD)/settings
	@mkdir -p $(dir $@)
	$(ARM_CC) $(STM32_CFLAGS) $(STM32_LDFLAGS) -o $@.tmp $(STM32_SOURCES)
	@mv $@.tmp $@

$(STM32_BUILD)/maglev_daq.bin: $(STM32_BUILD)/maglev_daq.elf
	$(ARM_OBJCOPY) -O binary $< $@
