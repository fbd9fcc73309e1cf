cmake_minimum_required(VERSION 3.25)
project(rins VERSION 0.1.0 LANGUAGES C CXX)

# rins: firmware and tools for a dual-axis rotational INS that self-calibrates its IMU online.
# Layout: firmware/ (target code, strict rules), hal/ (HAL interface + board ports), targets/ (the
# firmware images per board, target builds only), emulator/ (board and sensor emulation, rins-emu),
# host/ (link transports, rins CLI), tests/.

option(RINS_BUILD_TESTS "Build the unit and system tests" ON)
option(RINS_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(RINS_BUILD_HOST_TOOLS "Build emulator and host tools (off for bare-metal targets)" ON)
option(RINS_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# Boards built for development accept the public development link key (docs/firmware.md "Link
# service"); the emulated board (rins-emu) is one. Off by default for cross-compiled target images.
if(CMAKE_CROSSCOMPILING)
  set(RINS_DEVELOPMENT_BOARD_DEFAULT OFF)
else()
  set(RINS_DEVELOPMENT_BOARD_DEFAULT ON)
endif()
option(RINS_DEVELOPMENT_BOARD "Boards of this build accept the public development link key" ${RINS_DEVELOPMENT_BOARD_DEFAULT})

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(RinsFirmware)
include(RinsInstall)

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

if(RINS_SANITIZE)
  # -fno-sanitize=vptr: the firmware is built without RTTI (cmake/RinsFirmware.cmake), so a firmware
  # class whose vtable is emitted in firmware code (app::SelfCalibration) has no typeinfo for UBSan's
  # dynamic-type check in the host code that calls it; every other UBSan check stays on.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=vptr -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined -fno-sanitize=vptr)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Firmware: built for the host here, for a target with a toolchain file (toolchains/).
add_subdirectory(firmware)
add_subdirectory(hal)
add_subdirectory(targets)

if(RINS_BUILD_HOST_TOOLS)
  add_subdirectory(emulator)
  add_subdirectory(host)
endif()

# cmake --install: tools, firmware libraries + headers, find_package(rins) config (docs/install.md).
rins_install_package()

if(RINS_BUILD_TESTS AND RINS_BUILD_HOST_TOOLS)
  enable_testing()
  add_subdirectory(tests)
endif()
