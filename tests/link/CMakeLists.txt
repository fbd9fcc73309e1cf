find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
rins_add_gtest(link_test SOURCES sha256_test.cpp frame_test.cpp server_test.cpp isotp_test.cpp
               LIBS rins_link PkgConfig::SODIUM)
