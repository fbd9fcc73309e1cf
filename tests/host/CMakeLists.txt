find_package(nlohmann_json 3.11 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
rins_add_gtest(host_client_test SOURCES client_tcp_test.cpp can_test.cpp LIBS rins_host Threads::Threads)
# The report tests; host_report_browser_test renders the HTML in headless Chromium (Debian `chromium`, scripts/deps.sh) and
# fails when it is missing. zlib decodes the screenshot.
find_package(ZLIB REQUIRED)
find_program(RINS_CHROMIUM_EXE chromium)
if(NOT RINS_CHROMIUM_EXE)
  set(RINS_CHROMIUM_EXE chromium)
endif()
rins_add_gtest(host_report_test SOURCES report_test.cpp LIBS rins_host)
# ~15 s (gnuplot, then chromium): "slow"
rins_add_gtest(host_report_browser_test SOURCES report_browser_test.cpp LIBS rins_host ZLIB::ZLIB LABELS slow)
target_compile_definitions(host_report_browser_test PRIVATE RINS_CHROMIUM="${RINS_CHROMIUM_EXE}")


# libusb backend against umockdev (runs under umockdev-wrapper, which preloads libumockdev-preload).
pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
find_program(UMOCKDEV_WRAPPER umockdev-wrapper)
if(UMOCKDEV_FOUND AND UMOCKDEV_WRAPPER)
  add_executable(host_usb_test usb_umockdev_test.cpp)
  rins_project_warnings(host_usb_test)
  target_link_libraries(host_usb_test PRIVATE rins_host PkgConfig::UMOCKDEV GTest::gtest GTest::gtest_main)
  add_test(NAME host_usb_umockdev COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:host_usb_test>)
  # glib/umockdev keep global allocations; the preload library comes before the ASan runtime
  set_tests_properties(host_usb_umockdev PROPERTIES LABELS fast TIMEOUT 120
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:verify_asan_link_order=0:abort_on_error=1")
else()
  message(STATUS "umockdev not found: the libusb backend test is not built")
endif()

# CLI and end-to-end tests run the real binaries.
if(TARGET rins-emu)
  rins_add_gtest(host_cli_test SOURCES cli_test.cpp LIBS nlohmann_json::nlohmann_json TIMEOUT 120)
  rins_add_gtest(host_e2e_test SOURCES e2e_hil_test.cpp LIBS nlohmann_json::nlohmann_json LABELS slow TIMEOUT 600)
  # The link in the firmware: params in flash, image slots, calibration == calibrate/run (short scenario).
  rins_add_gtest(host_hil_link_test SOURCES hil_link_test.cpp LIBS nlohmann_json::nlohmann_json TIMEOUT 300)
  # The TCP server of rins-emu hil: several clients, busy writers, lockstep, timeouts, resync.
  rins_add_gtest(host_hil_bridge_test SOURCES hil_bridge_test.cpp LIBS rins_link TIMEOUT 120)
  foreach(t host_cli_test host_e2e_test host_hil_link_test host_hil_bridge_test)
    add_dependencies(${t} rins rins-emu)
    target_compile_definitions(${t} PRIVATE RINS_BIN="$<TARGET_FILE:rins>" RINS_EMU_BIN="$<TARGET_FILE:rins-emu>"
                               RINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endforeach()
endif()
