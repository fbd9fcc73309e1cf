# nav_test: fast (ASan-friendly). nav_long_test: 1-2 h simulated runs (slow).
rins_add_gtest(nav_test SOURCES earth_attitude_test.cpp coning_test.cpp strapdown_test.cpp
               alignment_test.cpp LIBS rins_nav)
rins_add_gtest(nav_long_test SOURCES strapdown_long_test.cpp LIBS rins_nav LABELS slow TIMEOUT 900)
