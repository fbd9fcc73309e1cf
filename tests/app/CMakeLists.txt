rins_add_gtest(app_param_store_test SOURCES param_store_test.cpp LIBS rins_app rins_hal_emu)
rins_add_gtest(app_firmware_test SOURCES firmware_test.cpp LIBS rins_app rins_hal_emu rins_nav)
rins_add_gtest(app_no_heap_test SOURCES no_heap_test.cpp LIBS rins_app)
rins_add_gtest(app_self_calibration_test SOURCES self_calibration_test.cpp LIBS rins_app rins_nav)
rins_add_gtest(app_boot_slots_test SOURCES boot_slots_test.cpp LIBS rins_app rins_hal_emu rins_link)
# The firmware libraries must not reference the heap: no malloc/calloc/realloc/free, no operator
# new/delete among their undefined symbols.
add_test(NAME app_no_heap_symbols
         COMMAND sh -c "if nm -u --format=posix $<TARGET_FILE:rins_io> $<TARGET_FILE:rins_app> | grep -E '^(malloc|calloc|realloc|free|_Znwm|_Znam|_ZdlPv|_ZdaPv|_ZdlPvm|_ZdaPvm|_ZnwmRKSt9nothrow_t) '; then echo 'heap symbol referenced'; exit 1; fi; nm -u --format=posix $<TARGET_FILE:rins_app> | grep -q crc32_update || exit 1")
set_tests_properties(app_no_heap_symbols PROPERTIES LABELS fast)
# rins-emu run end to end: 130 s of short-static (coarse 60 s, fine 60 s, then navigation) in-process
# and the same from a recording; bad usage exits 2.
if(TARGET rins-emu)
  add_test(NAME app_run_cli
           COMMAND sh -c "set -e; d=$(mktemp -d); \
             $<TARGET_FILE:rins-emu> run --scenario ${PROJECT_SOURCE_DIR}/scenarios/short-static.toml --out $d/a --duration-s 130 --quiet; \
             grep -q 'mode navigating' $d/a/log.txt; grep -q '\"final_mode\": \"navigating\"' $d/a/counters.json; \
             test $(wc -l < $d/a/nav.csv) -eq 130; \
             $<TARGET_FILE:rins-emu> generate --scenario ${PROJECT_SOURCE_DIR}/scenarios/short-static.toml --out $d/r.rrec --duration-s 130 --quiet; \
             $<TARGET_FILE:rins-emu> run --scenario ${PROJECT_SOURCE_DIR}/scenarios/short-static.toml --recording $d/r.rrec --out $d/b --quiet; \
             grep -q '\"final_mode\": \"navigating\"' $d/b/counters.json; grep -q '\"missing\": 0,' $d/b/counters.json; \
             cmp $d/a/nav.csv $d/b/nav.csv >/dev/null || cut -d, -f1-17 $d/a/nav.csv | cmp - $d/b/nav.csv; \
             rc=0; $<TARGET_FILE:rins-emu> run --scenario $d/none.toml --out $d/c 2>/dev/null || rc=$?; test $rc -eq 2; \
             rm -rf $d")
  set_tests_properties(app_run_cli PROPERTIES LABELS fast TIMEOUT 120
                       ENVIRONMENT "ASAN_OPTIONS=abort_on_error=1")
endif()
# The firmware calibrates itself (app::SelfCalibration in app::Firmware, rins-emu run): consistent
# over 10 seeds from a stored set; a new board's second run from its first run's stored set; board
# faults during the path (--inject) counted, the result stored and within 0.3 sigma of the clean run.
if(TARGET rins-emu)
  add_test(NAME app_selfcal_consistency
           COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/selfcal_check.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/paper-table2.toml $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(app_selfcal_consistency PROPERTIES LABELS slow TIMEOUT 900
                       ENVIRONMENT "ASAN_OPTIONS=abort_on_error=1")
endif()
# One compensation implementation: app::Compensation == calib::SensorCompensation, bit for bit.
rins_add_gtest(app_compensation_equivalence_test SOURCES compensation_equivalence_test.cpp LIBS rins_app rins_calib)
# rins-emu calibrate --flash: the store the firmware boots with holds the calibration.json estimates,
# two runs keep two copies (the save is the firmware's; its power cuts: param_store_test).
if(TARGET rins-emu)
  find_package(nlohmann_json 3.11 REQUIRED)
  find_package(CLI11 REQUIRED)
  rins_add_gtest(app_calibrate_store_test SOURCES calibrate_store_test.cpp
                 LIBS rins_harness rins_app rins_hal_emu rins_nav nlohmann_json::nlohmann_json CLI11::CLI11 TIMEOUT 300)
  target_compile_definitions(app_calibrate_store_test PRIVATE RINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             RINS_EMU_BIN="$<TARGET_FILE:rins-emu>")
  add_dependencies(app_calibrate_store_test rins-emu)
endif()
# Soak: 1 h of navigation on the emulated board in the default suite, 24 h as a long test (ctest --preset host-long; label long only, the asan preset leaves out slow|long).
if(TARGET rins_harness)
  rins_add_gtest(app_soak_test SOURCES soak_test.cpp LIBS rins_harness rins_app rins_hal_emu TIMEOUT 300)
  target_compile_definitions(app_soak_test PRIVATE RINS_SOAK_HOURS=1.0 RINS_SOAK_SUITE=Soak1h RINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  rins_add_gtest(app_soak_24h_test SOURCES soak_test.cpp LIBS rins_harness rins_app rins_hal_emu LABELS long TIMEOUT 3600)
  target_compile_definitions(app_soak_24h_test PRIVATE RINS_SOAK_HOURS=24.0 RINS_SOAK_SUITE=Soak24h RINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
# The link service in the firmware across restarts: replay mark, parameter checks (fast).
rins_add_gtest(app_link_service_test SOURCES link_service_test.cpp LIBS rins_app rins_hal_emu rins_nav rins_link)
target_compile_definitions(app_link_service_test PRIVATE RINS_DEVELOPMENT_BOARD=$<BOOL:${RINS_DEVELOPMENT_BOARD}>)
# The same service compiled as a production board (no RINS_DEVELOPMENT_BOARD): its own copy of
# link_service.cpp takes the place of rins_app's.
rins_add_gtest(app_link_service_production_test SOURCES link_service_test.cpp ${PROJECT_SOURCE_DIR}/firmware/app/link_service.cpp
               LIBS rins_app rins_hal_emu rins_nav rins_link)
target_compile_definitions(app_link_service_production_test PRIVATE RINS_DEVELOPMENT_BOARD=0)
