# The maglev DAQ firmware (docs/firmware.md).
#
#   make host     build/host/libmaglev_daq.so: the portable core for the host, with host/layout.c
#                 (the device emulator loads it with ctypes; the firmware tests hold it against the
#                 Python protocol)
#   make stm32    build/stm32f4/maglev_daq.elf and .bin: the image for an STM32F405/F407 board
#                 (Debian's gcc-arm-none-eabi and libnewlib-arm-none-eabi)
#   make clean
#
# Board settings (make stm32 RATE_HZ=5000 ...): see stm32f4/board.h.

CORE_SOURCES := core/protocol.c core/device.c
CORE_HEADERS := core/protocol.h core/device.h
WARNINGS := -Wall -Wextra -Werror -pedantic -Wconversion -Wshadow
BUILD := build

HOST_CC ?= gcc
HOST_CFLAGS ?= -std=c11 -O2 $(WARNINGS) -fPIC

.PHONY: all host stm32 clean
all: host

host: $(BUILD)/host/libmaglev_daq.so

$(BUILD)/host/libmaglev_daq.so: $(CORE_SOURCES) $(CORE_HEADERS) host/layout.c Makefile
	@mkdir -p $(dir $@)
	$(HOST_CC) $(HOST_CFLAGS) -shared -o $@.tmp $(CORE_SOURCES) host/layout.c
	@mv $@.tmp $@

-include stm32f4/stm32f4.mk

clean:
	rm -rf $(BUILD)
