# hal/mps2: the Cortex-M7 port for QEMU's mps2-an500 board (ARM AN500), built only with
# toolchains/arm-none-eabi-cortex-m7.cmake (preset cortex-m7). On the host this folder builds nothing;
# tests/target compiles the platform-neutral replay core (replay/) for the host reference run.
if(NOT RINS_TARGET_CPU STREQUAL "cortex-m7")
  return()
endif()

option(RINS_TIMING_SLOWDOWN "Add a busy loop to every 200 Hz cycle of rins-m7-replay (to see the timing test fail)" OFF)
set(RINS_MPS2_FLASH_BYTES 4194304 CACHE STRING "mps2-an500 code memory (ZBT SSRAM1), bytes")
set(RINS_MPS2_RAM_BYTES 4194304 CACHE STRING "mps2-an500 data memory (ZBT SSRAM2/3), bytes")

# Board support: start-up + vector table, semihosting, UART console, SysTick. An object library so the
# vector table is always linked.
add_library(rins_mps2_bsp OBJECT startup.cpp semihost.cpp console.cpp clock.cpp)
target_include_directories(rins_mps2_bsp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rins_mps2_bsp PUBLIC rins_hal)
rins_firmware_target(rins_mps2_bsp)

set(RINS_MPS2_LD ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an500.ld)

# rins_mps2_image(name SOURCES src... [LIBS lib...] [DEFINES d...]): an executable image name.elf
# linked with the board support, a map file, and the post-link check (forbidden symbols, flash/RAM
# fit, name.size.json).
function(rins_mps2_image name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS;DEFINES" ${ARGN})
  add_executable(${name} ${A_SOURCES} $<TARGET_OBJECTS:rins_mps2_bsp>)
  rins_firmware_target(${name})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE rins_hal ${A_LIBS})
  if(A_DEFINES)
    target_compile_definitions(${name} PRIVATE ${A_DEFINES})
  endif()
  target_link_options(${name} PRIVATE -T${RINS_MPS2_LD} -nostartfiles
                      -Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map -Wl,--print-memory-usage)
  set_target_properties(${name} PROPERTIES LINK_DEPENDS ${RINS_MPS2_LD})
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DIMAGE=$<TARGET_FILE:${name}> -DNM=${RINS_ARM_NM}
            -DSIZE=${CMAKE_SIZE} -DREPORT=$<TARGET_FILE_DIR:${name}>/${name}.size.json
            -DFLASH_BYTES=${RINS_MPS2_FLASH_BYTES} -DRAM_BYTES=${RINS_MPS2_RAM_BYTES}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_image.cmake
    VERBATIM)
endfunction()

rins_mps2_image(rins-m7-selftest SOURCES apps/selftest.cpp LIBS rins_fw_common)

# Replay image: the firmware cycle processing on a recording (semihosting in/out), used by the
# QEMU-vs-host agreement test and the timing budget (tests/target, tests/timing).
set(_replay_defs "")
if(RINS_TIMING_SLOWDOWN)
  set(_replay_defs RINS_TIMING_SLOWDOWN=200000)
endif()
set(RINS_REPLAY_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/replay/replay.cpp
    ${PROJECT_SOURCE_DIR}/firmware/app/self_calibration.cpp)
rins_mps2_image(rins-m7-replay SOURCES apps/replay_main.cpp ${RINS_REPLAY_SOURCES}
                LIBS rins_calib rins_io rins_nav rins_fw_common DEFINES ${_replay_defs})
# The same image with deliberate busy loops, always built: tests/timing proves with them that the
# budget check fails on a slowed build: ~1.2 M extra instructions per cycle (over the 25 % budget)
# and ~50 k (under the budget, but over the baseline + 10 %).
rins_mps2_image(rins-m7-replay-slowed SOURCES apps/replay_main.cpp ${RINS_REPLAY_SOURCES}
                LIBS rins_calib rins_io rins_nav rins_fw_common DEFINES RINS_TIMING_SLOWDOWN=200000)
rins_mps2_image(rins-m7-replay-slowed-growth SOURCES apps/replay_main.cpp ${RINS_REPLAY_SOURCES}
                LIBS rins_calib rins_io rins_nav rins_fw_common DEFINES RINS_TIMING_SLOWDOWN=8000)

# Deliberately bad image (malloc + operator new): only built on request, by the test that proves the
# post-link symbol check fails (tests/target: target_m7_symbol_check_fails).
rins_mps2_image(rins-m7-bad-heap SOURCES apps/bad_heap.cpp apps/bad_throw.cpp LIBS rins_fw_common)
set_source_files_properties(apps/bad_throw.cpp PROPERTIES COMPILE_OPTIONS -fexceptions)
set_target_properties(rins-m7-bad-heap PROPERTIES EXCLUDE_FROM_ALL ON)
