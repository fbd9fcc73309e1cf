rins_add_gtest(common_test SOURCES crc32_test.cpp fpga_frame_test.cpp imu_params_test.cpp LIBS rins_fw_common)
