rins_add_gtest(hal_test SOURCES hal_test.cpp LIBS rins_hal_emu rins_fw_common)
rins_add_gtest(hal_replay_test SOURCES replay_board_test.cpp LIBS rins_hal_replay rins_fw_common)
