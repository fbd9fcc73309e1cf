rins_add_gtest(calib_test SOURCES model_fd_test.cpp filter_linear_test.cpp LIBS rins_calib rins_nav)
