# rins_harness: the emulation harness every rins-emu command, test and benchmark runs the firmware
# through (emulated board + frame source + truth + app::Firmware), and the result files (host C++17).
if(NOT RINS_BUILD_HOST_TOOLS)
  return()
endif()
find_package(nlohmann_json REQUIRED)
add_library(rins_harness STATIC src/harness.cpp src/results.cpp src/flash_file.cpp src/path_check.cpp src/synthesis_pipeline.cpp)
target_include_directories(rins_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rins_harness PUBLIC rins_emulator rins_hal_emu rins_app rins_calib rins_nav rins_io
                      nlohmann_json::nlohmann_json)
rins_project_warnings(rins_harness)
