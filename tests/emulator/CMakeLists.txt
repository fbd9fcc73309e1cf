# Emulator tests (issue 3): scenario loading, truth model, sensor models, frames, recordings, CLI.
# emulator_long_test: 30-min sums, 1-h pulse sums, Allan deviations over thousands of seconds (slow).
set(EMU_TESTS scenario truth sensors generator recording cli export imu_log long)
foreach(name ${EMU_TESTS})
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${name}_test.cpp)
  if(NOT EXISTS ${src})
    continue()
  endif()
  set(t emulator_${name}_test)
  if(name STREQUAL "long")
    rins_add_gtest(${t} SOURCES ${src} LIBS rins_emulator LABELS slow TIMEOUT 900)
  else()
    rins_add_gtest(${t} SOURCES ${src} LIBS rins_emulator)
  endif()
  target_compile_definitions(${t} PRIVATE RINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(name STREQUAL "generator")  # emu::SynthesisPipeline (the harness's frame source)
    target_link_libraries(${t} PRIVATE rins_harness)
  endif()
  if(name STREQUAL "imu_log")  # rins-emu export --increments + calibrate --imu-csv
    find_package(nlohmann_json 3.11 REQUIRED)
    target_compile_definitions(${t} PRIVATE RINS_EMU_BIN="$<TARGET_FILE:rins-emu>")
    target_link_libraries(${t} PRIVATE nlohmann_json::nlohmann_json)
    add_dependencies(${t} rins-emu)
  endif()
  if(name STREQUAL "cli")
    target_compile_definitions(${t} PRIVATE RINS_EMU_BIN="$<TARGET_FILE:rins-emu>")
    add_dependencies(${t} rins-emu)
  endif()
  if(name STREQUAL "export")  # rins-emu export, and link captures written with the host's format code
    target_compile_definitions(${t} PRIVATE RINS_EMU_BIN="$<TARGET_FILE:rins-emu>")
    target_link_libraries(${t} PRIVATE rins_link_capture)
    add_dependencies(${t} rins-emu)
  endif()
endforeach()
# The damaged-recording corpus (damage/manifest.csv, >= 80 variants): every variant detected,
# counted and reported with its documented exit status (damage/damage_corpus.py).
if(TARGET rins-emu)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME emulator_damage_corpus
           COMMAND sh -c "d=$(mktemp -d) && ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/damage/damage_corpus.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/short-static.toml ${CMAKE_CURRENT_SOURCE_DIR}/damage/manifest.csv $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(emulator_damage_corpus PROPERTIES LABELS fast TIMEOUT 600
                       ENVIRONMENT "ASAN_OPTIONS=abort_on_error=1")
  # Navigation across a duplicated and a swapped block: velocity vs the clean run within the bound
  # derived in damage/bridge_velocity.py, < 1 % of the cycles invalid.
  add_test(NAME emulator_bridge_velocity
           COMMAND sh -c "d=$(mktemp -d) && ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/damage/bridge_velocity.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/short-static.toml $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(emulator_bridge_velocity PROPERTIES LABELS fast TIMEOUT 300
                       ENVIRONMENT "ASAN_OPTIONS=abort_on_error=1")
  # rins-emu hil on a clean / damaged / bad recording and montecarlo on bad scenarios: exit 0 / 3 / 2.
  add_test(NAME emulator_tool_exit_status
           COMMAND sh -c "d=$(mktemp -d) && ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/damage/tool_exit_status.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/short-static.toml $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(emulator_tool_exit_status PROPERTIES LABELS fast TIMEOUT 300
                       ENVIRONMENT "ASAN_OPTIONS=abort_on_error=1")
endif()
# Alignment on a swaying base through rins-emu align (align_montecarlo.py; docs/nav.md 4.4).
# Short: 3 seeds, deterministic sway + vibration; RMS(err/sigma) of 3 samples lies in [0.15, 1.95]
# with 99 % probability (chi-square, 3 dof), the heading bounds are the figure's. Label slow: the
# Release suite only (9 s there, 156 s under ASan). Long: the 30-seed figure.
if(TARGET rins-emu)
  add_test(NAME emulator_align_sway_fast
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/align_montecarlo.py --rins-emu $<TARGET_FILE:rins-emu>
                   --seeds 3 --no-random --nees-lo 0.15 --nees-hi 1.95)
  set_tests_properties(emulator_align_sway_fast PROPERTIES LABELS slow TIMEOUT 300)
  add_test(NAME emulator_align_sway_montecarlo
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/align_montecarlo.py --rins-emu $<TARGET_FILE:rins-emu>
                   --seeds 30)
  set_tests_properties(emulator_align_sway_montecarlo PROPERTIES LABELS "slow;long" TIMEOUT 3600)
endif()
