add_library(rins_fw_common STATIC crc32.cpp fpga_frame.cpp imu_params.cpp recording.cpp)
rins_public_include_dir(rins_fw_common ${PROJECT_SOURCE_DIR}/firmware)
target_link_libraries(rins_fw_common PUBLIC Eigen3::Eigen)
rins_firmware_target(rins_fw_common)
