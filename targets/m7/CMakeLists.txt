# targets/m7: the Cortex-M7 images for QEMU mps2-an500 (board support hal/mps2, rins_mps2_image()).
option(RINS_TIMING_SLOWDOWN "Add a busy loop to every 200 Hz ISR of rins-m7-replay (to see the timing test fail)" OFF)

rins_mps2_image(rins-m7-selftest SOURCES selftest.cpp LIBS rins_fw_common)

# Replay image: app::Firmware on the replay board (hal/replay) over a recording (semihosting in/out),
# used by the QEMU-vs-host agreement test and the timing budget (tests/target, tests/timing). The
# application source is compiled per image (its slowdown define); the firmware comes as libraries.
set(_src ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp ${PROJECT_SOURCE_DIR}/targets/replay/replay.cpp)
set(_libs rins_hal_replay rins_app rins_link rins_calib rins_nav rins_io rins_fw_common)
set(_defs "")
if(RINS_TIMING_SLOWDOWN)
  set(_defs RINS_TIMING_SLOWDOWN=200000)
endif()
rins_mps2_image(rins-m7-replay SOURCES ${_src} LIBS ${_libs} DEFINES ${_defs})
# The same image with deliberate busy loops, always built: tests/timing proves with them that the
# budget check fails on a slowed build: ~1.2 M extra instructions per cycle (over the budget) and
# ~48 k (under the budget, but over the baseline + 10 %).
rins_mps2_image(rins-m7-replay-slowed SOURCES ${_src} LIBS ${_libs} DEFINES RINS_TIMING_SLOWDOWN=200000)
rins_mps2_image(rins-m7-replay-slowed-growth SOURCES ${_src} LIBS ${_libs} DEFINES RINS_TIMING_SLOWDOWN=8000)
foreach(t rins-m7-replay rins-m7-replay-slowed rins-m7-replay-slowed-growth)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/targets/replay)
endforeach()

# Deliberately bad image (malloc + operator new): only built on request, by the test that proves the
# post-link symbol check fails (tests/target: target_m7_symbol_check_fails).
rins_mps2_image(rins-m7-bad-heap SOURCES bad_heap.cpp bad_throw.cpp LIBS rins_fw_common)
set_source_files_properties(bad_throw.cpp PROPERTIES COMPILE_OPTIONS -fexceptions)
set_target_properties(rins-m7-bad-heap PROPERTIES EXCLUDE_FROM_ALL ON)
