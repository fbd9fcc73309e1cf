# tests/timing: the 200 Hz cycle's instruction-count budget on the Cortex-M7 image (docs/timing.md).
#   timing_m7_budget                    app::Firmware on the replay board: worst cycle of every mode
#                                       <= 10 % of 5 ms at 480 MHz (160,000 instructions at CPI 1.5)
#                                       and no mode's stage > 10 % over tests/timing/baseline.json
#   timing_m7_budget_fails_when_slowed  the same check on rins-m7-replay-slowed must fail (budget)
#   timing_m7_growth_fails_when_slowed  ... on rins-m7-replay-slowed-growth must fail (baseline)
#   timing_host_callgrind               host build under callgrind: per-module instruction counts,
#                                       cross-checked against the QEMU counts (second signal)
# Uses the Cortex-M7 build of tests/target (fixture m7_images).
if(NOT TARGET rins-target-scenario)
  return()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(_py ${Python3_EXECUTABLE})
set(_d ${CMAKE_CURRENT_SOURCE_DIR})
set(_w ${CMAKE_CURRENT_BINARY_DIR}/work)

add_test(NAME timing_m7_budget
         COMMAND ${_py} ${_d}/check_budget.py $<TARGET_FILE:rins-target-scenario>
                 ${RINS_M7_DIR}/bin/rins-m7-replay.elf ${_w} ${_d}/baseline.json
                 --report ${CMAKE_CURRENT_BINARY_DIR}/timing_report.json)
add_test(NAME timing_m7_budget_fails_when_slowed
         COMMAND ${_py} ${_d}/check_budget.py $<TARGET_FILE:rins-target-scenario>
                 ${RINS_M7_DIR}/bin/rins-m7-replay-slowed.elf ${_w}_slowed ${_d}/baseline.json
                 --expect-fail budget --scenario-s 10)
add_test(NAME timing_m7_growth_fails_when_slowed
         COMMAND ${_py} ${_d}/check_budget.py $<TARGET_FILE:rins-target-scenario>
                 ${RINS_M7_DIR}/bin/rins-m7-replay-slowed-growth.elf ${_w}_growth
                 ${_d}/baseline.json --expect-fail growth --scenario-s 10)
set_tests_properties(timing_m7_budget timing_m7_budget_fails_when_slowed
                     timing_m7_growth_fails_when_slowed PROPERTIES
                     FIXTURES_REQUIRED m7_images LABELS "timing;target;slow" TIMEOUT 600)

find_program(RINS_VALGRIND valgrind)
if(RINS_VALGRIND)
  add_test(NAME timing_host_callgrind
           COMMAND ${_py} ${_d}/callgrind_vs_qemu.py $<TARGET_FILE:rins-target-scenario>
                   $<TARGET_FILE:rins-replay-host> ${RINS_M7_DIR}/bin/rins-m7-replay.elf ${_w}_callgrind)
  set_tests_properties(timing_host_callgrind PROPERTIES FIXTURES_REQUIRED m7_images
                       LABELS "timing;target;slow" TIMEOUT 600)
endif()
