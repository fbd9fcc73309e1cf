# Tests: one directory per module, GoogleTest, registered with gtest_discover_tests.
# Labels: "fast" (< 10 s each), "slow" (long runs, Monte Carlo); "long" (Monte Carlo studies of 2-17 min,
# run by `ctest --preset host-long`, not by the README's test command); "bench" for benchmark smoke runs.
find_package(GTest REQUIRED)
include(GoogleTest)

# rins_add_gtest(NAME src... LIBS lib... [LABELS l...] [TIMEOUT s])
function(rins_add_gtest name)
  cmake_parse_arguments(A "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  rins_project_warnings(${name})
  target_link_libraries(${name} PRIVATE ${A_LIBS} GTest::gtest GTest::gtest_main)
  if(NOT A_LABELS)
    set(A_LABELS fast)
  endif()
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 300)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${A_LABELS}" TIMEOUT ${A_TIMEOUT}
                       DISCOVERY_TIMEOUT 60)
endfunction()

foreach(dir common nav emulator hal io app calib link host target timing fuzz integration data install)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

if(RINS_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# No tracked file names a path outside the repository (docs/interfaces.md: the project stands on its own).
add_test(NAME repo_no_outside_paths COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/no_outside_paths.py ${PROJECT_SOURCE_DIR})
set_tests_properties(repo_no_outside_paths PROPERTIES LABELS fast)
