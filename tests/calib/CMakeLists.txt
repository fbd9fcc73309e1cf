rins_add_gtest(calib_test SOURCES model_fd_test.cpp filter_linear_test.cpp robustness_test.cpp
               LIBS rins_calib rins_nav rins_emulator rins_io)
rins_add_gtest(calib_e2e_test SOURCES end_to_end_test.cpp
               LIBS rins_calib rins_nav rins_emulator rins_io LABELS slow TIMEOUT 600)
