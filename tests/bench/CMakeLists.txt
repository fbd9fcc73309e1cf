# Google Benchmark programs: each bench_<name>.cpp here becomes build/bin/bench_<name>.
# Each links every project library that exists. A smoke run of each (one short repetition) is
# registered as a ctest with label "bench", so a benchmark that crashes fails the suite; the figures
# themselves are read from a full run (see the module's closing notes), never asserted on time.
file(GLOB RINS_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
set(RINS_BENCH_LIBS)
foreach(lib rins_harness rins_emulator rins_hal_emu rins_app rins_calib rins_nav rins_io rins_link rins_host rins_fw_common)
  if(TARGET ${lib})
    list(APPEND RINS_BENCH_LIBS ${lib})
  endif()
endforeach()
foreach(src ${RINS_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  rins_project_warnings(${name})
  target_link_libraries(${name} PRIVATE ${RINS_BENCH_LIBS} benchmark::benchmark benchmark::benchmark_main)
  add_test(NAME ${name}.smoke COMMAND ${name} --benchmark_min_time=0.01)
  set_tests_properties(${name}.smoke PROPERTIES LABELS bench TIMEOUT 300)
endforeach()
