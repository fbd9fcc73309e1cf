rins_add_gtest(calib_test SOURCES model_fd_test.cpp filter_linear_test.cpp robustness_test.cpp
               LIBS rins_calib rins_nav rins_emulator rins_io)
# Monte Carlo and end-to-end runs: Release CI pass only.
rins_add_gtest(calib_slow_test SOURCES filter_linear_mc_test.cpp end_to_end_test.cpp
               LIBS rins_calib rins_nav rins_emulator rins_io LABELS slow TIMEOUT 900)
