rins_add_gtest(host_client_test SOURCES client_tcp_test.cpp can_test.cpp LIBS rins_host Threads::Threads)
find_package(Threads REQUIRED)
