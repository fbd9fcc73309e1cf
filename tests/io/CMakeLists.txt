rins_add_gtest(io_test SOURCES io_test.cpp LIBS rins_io rins_hal_emu)
rins_add_gtest(io_slow_test SOURCES io_slow_test.cpp LIBS rins_io rins_hal_emu LABELS slow TIMEOUT 900)
