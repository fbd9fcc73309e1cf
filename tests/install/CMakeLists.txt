# install_consumer: cmake --install of this build tree into a scratch prefix, then a project outside
# the tree (consumer/) configured, built and run against it with find_package(rins), and the
# installed tools (install_test.cmake). Needs the whole build (every installed target) first.
get_directory_property(rins_compile_options DIRECTORY ${PROJECT_SOURCE_DIR} COMPILE_OPTIONS)
get_directory_property(rins_link_options DIRECTORY ${PROJECT_SOURCE_DIR} LINK_OPTIONS)
list(JOIN rins_compile_options " " rins_compile_options)
list(JOIN rins_link_options " " rins_link_options)
add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND}
                 -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
                 -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DVERSION=${PROJECT_VERSION}
                 -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
                 -DBINDIR=${CMAKE_INSTALL_BINDIR}
                 -DDATADIR=${CMAKE_INSTALL_DATADIR}
                 -DGENERATOR=${CMAKE_GENERATOR}
                 -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                 -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                 -DCXX_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
                 "-DCXX_FLAGS=${rins_compile_options}"
                 "-DLINK_FLAGS=${rins_link_options}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(install_consumer PROPERTIES LABELS fast TIMEOUT 300)
