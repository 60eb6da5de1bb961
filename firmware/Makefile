# The maglev DAQ firmware (docs/firmware.md).
#
#   make stm32    build/stm32f4/maglev_daq.elf and .bin: the image for an STM32F405/F407 board
#                 (Debian's gcc-arm-none-eabi and libnewlib-arm-none-eabi)
#   make clean
#
# The core's host build (libmaglev_daq.so, which the device emulator loads) is this directory's
# CMakeLists.txt, an ament_cmake package that colcon builds with the workspace (./setup.sh).
#
# Board settings (make stm32 RATE_HZ=5000 ...): see stm32f4/board.h.

CORE_SOURCES := core/protocol.c core/device.c
CORE_HEADERS := core/protocol.h core/device.h
WARNINGS := -Wall -Wextra -Werror -pedantic -Wconversion -Wshadow
BUILD := build

.PHONY: all stm32 clean
all: stm32

-include stm32f4/stm32f4.mk

clean:
	rm -rf $(BUILD)
