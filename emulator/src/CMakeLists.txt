# rins_emulator: truth model, sensor models, FPGA frame generator, scenarios, recordings (host C++17).
find_package(tomlplusplus REQUIRED)
find_package(Threads REQUIRED)
add_library(rins_emulator STATIC scenario.cpp truth.cpp sensors.cpp frame_generator.cpp recording.cpp increment_log.cpp)
target_include_directories(rins_emulator PUBLIC ${PROJECT_SOURCE_DIR}/emulator/include)
target_link_libraries(rins_emulator PUBLIC rins_fw_common Eigen3::Eigen Threads::Threads PRIVATE tomlplusplus::tomlplusplus)
rins_project_warnings(rins_emulator)
