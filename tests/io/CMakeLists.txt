rins_add_gtest(io_test SOURCES io_test.cpp LIBS rins_io rins_hal_emu)
# The same file with RINS_SLOW_TESTS: 1 h of pulse accounting (14.4 million samples).
rins_add_gtest(io_slow_test SOURCES io_test.cpp LIBS rins_io rins_hal_emu LABELS slow)
target_compile_definitions(io_slow_test PRIVATE RINS_SLOW_TESTS)
