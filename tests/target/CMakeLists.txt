# tests/target: the Cortex-M7 firmware images under QEMU (mps2-an500) against the host build.
#   target_m7_build                builds the cortex-m7 preset into <build>/m7 (fixture; size + symbol
#                                  checks run as post-link steps, so a forbidden symbol fails here)
#   target_m7_symbol_check_fails   the check rejects an image that links malloc / operator new
#   target_m7_selftest             boot, FPU (CPACR), binary64, SysTick 200 Hz, time stamp vs -icount
#   target_m7_replay_matches_host  app::Firmware on the replay board (targets/replay, hal/replay) over
#                                  a 92 s recording (coarse and fine alignment, a two-stage rotation
#                                  path with the self-calibration, navigation): QEMU vs host
#                                  (tolerance from a control host build, see compare_results.py), the
#                                  mode machine against the timeline, and truth
#   target_m7_replay_bad_frame     12 s (coarse alignment, 2 s of fine) with one corrupted frame:
#                                  counted and bridged identically, the alignment agrees
#   target_m7_replay_emu_recording the emulator's recording of scenarios/short-static.toml (240 s:
#                                  coarse, fine alignment, navigation)
#   target_host_replay             host build only (no cross tools; label fast, runs under ASan):
#                                  12 s with a corrupted frame, deterministic, truth checks
# All need arm-none-eabi-gcc and qemu-system-arm (scripts/deps.sh). Label "target"; the build takes
# a few minutes, so they are also "slow" (Release CI pass only).
find_package(Python3 REQUIRED COMPONENTS Interpreter)

# Host side of the comparison: the same replay application (targets/replay), the same board port
# (hal/replay) and the same firmware sources (app::Firmware and its modules), built with the firmware
# rules plus the target's arithmetic: -ffp-contract=off and EIGEN_DONT_VECTORIZE (the Cortex-M7 has
# no SIMD, so Eigen is scalar there; SSE2 packet code sums in another order). The sources are
# compiled again here (not linked from rins_app & co.) so that no Eigen code of different
# vectorization is mixed in one program.
set(_ref_src ${PROJECT_SOURCE_DIR}/targets/replay/replay.cpp)
foreach(lib rins_hal_replay rins_app rins_link rins_calib rins_io rins_nav rins_fw_common)
  get_target_property(_src ${lib} SOURCES)
  get_target_property(_dir ${lib} SOURCE_DIR)
  foreach(s IN LISTS _src)
    list(APPEND _ref_src ${_dir}/${s})
  endforeach()
endforeach()
add_library(rins_replay_host STATIC ${_ref_src})
target_include_directories(rins_replay_host PUBLIC ${PROJECT_SOURCE_DIR}/targets/replay
                           ${PROJECT_SOURCE_DIR}/hal/replay/include
                           ${PROJECT_SOURCE_DIR}/firmware ${PROJECT_SOURCE_DIR}/hal/include)
target_link_libraries(rins_replay_host PUBLIC Eigen3::Eigen)
target_compile_definitions(rins_replay_host PUBLIC EIGEN_DONT_VECTORIZE)
target_compile_options(rins_replay_host PRIVATE -ffp-contract=off)
rins_firmware_target(rins_replay_host)

add_executable(rins-replay-host replay_host.cpp)
target_link_libraries(rins-replay-host PRIVATE rins_replay_host)
rins_project_warnings(rins-replay-host)

add_executable(rins-target-scenario scenario_gen.cpp)
target_include_directories(rins-target-scenario PRIVATE ${PROJECT_SOURCE_DIR}/targets/replay)
target_link_libraries(rins-target-scenario PRIVATE rins_nav rins_fw_common)
rins_project_warnings(rins-target-scenario)

set(RINS_M7_DIR ${CMAKE_BINARY_DIR}/m7 CACHE INTERNAL "Cortex-M7 build used by the target tests")
set(_py ${Python3_EXECUTABLE})
set(_d ${CMAKE_CURRENT_SOURCE_DIR})

add_test(NAME target_m7_build
         COMMAND bash ${_d}/build_m7.sh ${PROJECT_SOURCE_DIR} ${RINS_M7_DIR})
set_tests_properties(target_m7_build PROPERTIES FIXTURES_SETUP m7_images LABELS "target;slow"
                     TIMEOUT 900 RESOURCE_LOCK m7_build)

add_test(NAME target_m7_symbol_check_fails
         COMMAND bash ${_d}/expect_bad_image_fails.sh ${RINS_M7_DIR})
set_tests_properties(target_m7_symbol_check_fails PROPERTIES FIXTURES_REQUIRED m7_images
                     LABELS "target;slow" TIMEOUT 300 RESOURCE_LOCK m7_build)

find_program(RINS_ARM_OBJDUMP arm-none-eabi-objdump)
add_test(NAME target_m7_selftest
         COMMAND ${_py} ${_d}/check_selftest.py ${RINS_M7_DIR}/bin/rins-m7-selftest.elf
                 ${RINS_ARM_OBJDUMP})
set_tests_properties(target_m7_selftest PROPERTIES FIXTURES_REQUIRED m7_images
                     LABELS "target;slow" TIMEOUT 120)

add_test(NAME target_m7_replay_matches_host
         COMMAND ${_py} ${_d}/run_replay_compare.py $<TARGET_FILE:rins-target-scenario>
                 $<TARGET_FILE:rins-replay-host> $<TARGET_FILE:rins-replay-host-simd>
                 ${RINS_M7_DIR}/bin/rins-m7-replay.elf
                 ${CMAKE_CURRENT_BINARY_DIR}/replay 92)
set_tests_properties(target_m7_replay_matches_host PROPERTIES FIXTURES_REQUIRED m7_images
                     LABELS "target;slow" TIMEOUT 600)

add_test(NAME target_m7_replay_bad_frame
         COMMAND ${_py} ${_d}/run_replay_compare.py $<TARGET_FILE:rins-target-scenario>
                 $<TARGET_FILE:rins-replay-host> $<TARGET_FILE:rins-replay-host-simd>
                 ${RINS_M7_DIR}/bin/rins-m7-replay.elf
                 ${CMAKE_CURRENT_BINARY_DIR}/replay_bad 12 1234)
set_tests_properties(target_m7_replay_bad_frame PROPERTIES FIXTURES_REQUIRED m7_images
                     LABELS "target;slow" TIMEOUT 300)

# The same agreement on a recording made by the emulator (rins-emu generate, the emulator's block
# format read by the firmware's heap-free rec::BlockReader on both sides) with the scenario's site
# and timeline as the firmware configuration: 240 s static, 60 s coarse and 60 s fine alignment, then
# navigation (no rotation path: the self-calibration does not run).
if(TARGET rins-emu AND EXISTS ${PROJECT_SOURCE_DIR}/scenarios/short-static.toml)
  add_test(NAME target_m7_replay_emu_recording
           COMMAND ${_py} ${_d}/run_replay_compare.py
                   emu:$<TARGET_FILE:rins-emu>:${PROJECT_SOURCE_DIR}/scenarios/short-static.toml:$<TARGET_FILE:rins-target-scenario>
                   $<TARGET_FILE:rins-replay-host> $<TARGET_FILE:rins-replay-host-simd>
                   ${RINS_M7_DIR}/bin/rins-m7-replay.elf ${CMAKE_CURRENT_BINARY_DIR}/replay_emu 0)
  set_tests_properties(target_m7_replay_emu_recording PROPERTIES FIXTURES_REQUIRED m7_images
                       LABELS "target;slow" TIMEOUT 600)
endif()

add_test(NAME target_host_replay
         COMMAND ${_py} ${_d}/run_replay_compare.py $<TARGET_FILE:rins-target-scenario>
                 $<TARGET_FILE:rins-replay-host> - - ${CMAKE_CURRENT_BINARY_DIR}/replay_host 12 1234)
set_tests_properties(target_host_replay PROPERTIES LABELS "fast;target" TIMEOUT 120)

# Control build for the agreement test: the replay application linked against the ordinary host
# libraries (SSE2 Eigen, the project's normal flags). Two host builds whose only difference is legal
# floating-point rounding (summation order) show how much the closed-loop filter amplifies rounding;
# the Cortex-M7 run must not differ from the host by more than a bounded multiple of that.
add_library(rins_replay_host_simd STATIC ${PROJECT_SOURCE_DIR}/targets/replay/replay.cpp)
target_include_directories(rins_replay_host_simd PUBLIC ${PROJECT_SOURCE_DIR}/targets/replay)
target_link_libraries(rins_replay_host_simd PUBLIC rins_hal_replay rins_app rins_calib rins_io rins_nav
                      rins_fw_common rins_hal)
rins_firmware_target(rins_replay_host_simd)
add_executable(rins-replay-host-simd replay_host.cpp)
target_link_libraries(rins-replay-host-simd PRIVATE rins_replay_host_simd)
rins_project_warnings(rins-replay-host-simd)

# The C6748 image (targets/c6748: main + installation over hal/c6748) compiled and linked by the host
# compiler as a syntax, interface and link check (RINS_C6748_HOSTCHECK replaces the C674x control
# registers by variables): every hal::Board peripheral implemented, valid C++14 under the firmware
# warnings, and the whole image (app::Firmware, self-calibration, all firmware modules) resolves.
# Never run (its register accesses are the board's addresses); cl6x builds the real thing.
add_executable(rins-c6748-hostcheck ${PROJECT_SOURCE_DIR}/hal/c6748/board_c6748.cpp
               ${PROJECT_SOURCE_DIR}/hal/c6748/hostcheck.cpp ${PROJECT_SOURCE_DIR}/targets/c6748/main.cpp
               ${PROJECT_SOURCE_DIR}/targets/c6748/installation.cpp)
target_include_directories(rins-c6748-hostcheck PRIVATE ${PROJECT_SOURCE_DIR}/hal/c6748
                           ${PROJECT_SOURCE_DIR}/targets/c6748)
target_link_libraries(rins-c6748-hostcheck PRIVATE rins_app rins_calib rins_nav rins_io rins_fw_common rins_hal)
target_compile_definitions(rins-c6748-hostcheck PRIVATE RINS_C6748_HOSTCHECK)
rins_firmware_target(rins-c6748-hostcheck)
