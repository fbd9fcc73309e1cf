rins_add_gtest(nav_test SOURCES earth_attitude_test.cpp coning_test.cpp strapdown_test.cpp
               LIBS rins_nav)
