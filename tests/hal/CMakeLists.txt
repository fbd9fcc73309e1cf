rins_add_gtest(hal_test SOURCES hal_test.cpp LIBS rins_hal_emu rins_fw_common)
