# The firmware's portable core for the host: lib/libmaglev_daq.so in this package's prefix, where
# maglev_bringup.device.firmware finds it through the ament index.  The board's image is built by
# the Makefile (make stm32), with the cross toolchain.
cmake_minimum_required(VERSION 3.16)
project(maglev_firmware C)

find_package(ament_cmake REQUIRED)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

add_library(maglev_daq SHARED core/protocol.c core/device.c host/layout.c)
target_compile_options(maglev_daq PRIVATE -Wall -Wextra -Werror -pedantic -Wconversion -Wshadow)
install(TARGETS maglev_daq LIBRARY DESTINATION lib)

ament_package()
