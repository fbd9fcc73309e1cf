# Fuzz targets, one per parser: frame decoder, message payloads (+ image header), the board's link
# server, ISO-TP, the recording format. With clang and RINS_FUZZ=ON (scripts/fuzz.sh) they are libFuzzer
# binaries; otherwise each entry point is linked with replay_main.cpp and replays its committed corpus
# (tests/fuzz/corpus/<name>/) as a ctest.
option(RINS_FUZZ "Build libFuzzer targets (clang only; see scripts/fuzz.sh)" OFF)
set(RINS_FUZZ_TARGETS frame messages server isotp recording)
set(RINS_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

add_executable(fuzz_make_corpus make_corpus.cpp)
target_link_libraries(fuzz_make_corpus PRIVATE rins_link rins_fw_common)
rins_project_warnings(fuzz_make_corpus)

foreach(t ${RINS_FUZZ_TARGETS})
  if(RINS_FUZZ AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    add_executable(fuzz_${t} fuzz_${t}.cpp replay_main.cpp)
    add_test(NAME fuzz_replay_${t} COMMAND fuzz_${t} ${RINS_FUZZ_CORPUS}/${t})
    set_tests_properties(fuzz_replay_${t} PROPERTIES LABELS fast TIMEOUT 120)
  endif()
  target_link_libraries(fuzz_${t} PRIVATE rins_link rins_fw_common)
  target_include_directories(fuzz_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  rins_project_warnings(fuzz_${t})
endforeach()

# Bounded libFuzzer run in the Release CI pass (label slow): scripts/fuzz.sh in its own clang build dir.
find_program(RINS_CLANGXX clang++)
if(RINS_CLANGXX AND NOT RINS_FUZZ AND NOT RINS_SANITIZE)
  add_test(NAME fuzz_bounded_libfuzzer_run
           COMMAND ${CMAKE_COMMAND} -E env FUZZ_SECONDS=60 FUZZ_RUNS=200000 FUZZ_SEED=1 bash ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh
                   ${CMAKE_BINARY_DIR}/fuzz-clang)
  set_tests_properties(fuzz_bounded_libfuzzer_run PROPERTIES LABELS slow TIMEOUT 900)
endif()
