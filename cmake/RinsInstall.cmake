# Installation and the CMake package (docs/install.md).
#
# rins_public_include_dir(tgt dir): dir is tgt's public include root in the build tree; installed,
#                                   the root is <prefix>/include/rins (same #include "mod/x.h" paths).
# rins_install_package():           install rules for the tools, the firmware libraries with their
#                                   headers, the scenarios and the package config (find_package(rins)).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(RINS_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR}/rins)
set(RINS_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/rins)

# The keyword for tgt's usage requirements: INTERFACE for a header-only library, else PUBLIC.
function(rins_usage_scope tgt out)
  get_target_property(type ${tgt} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    set(${out} INTERFACE PARENT_SCOPE)
  else()
    set(${out} PUBLIC PARENT_SCOPE)
  endif()
endfunction()

function(rins_public_include_dir tgt dir)
  rins_usage_scope(${tgt} scope)
  target_include_directories(${tgt} ${scope} $<BUILD_INTERFACE:${dir}> $<INSTALL_INTERFACE:${RINS_INSTALL_INCLUDEDIR}>)
endfunction()

function(rins_install_package)
  # Installed library target -> exported name rins::<name> and its header directories
  # (source dir -> directory under include/rins).
  set(libs rins_fw_common common rins_nav nav rins_io io rins_calib calib rins_link link rins_app app
           rins_hal hal rins_hal_emu hal_emu)
  set(headers firmware/common common firmware/nav nav firmware/io io firmware/calib calib
              firmware/link link firmware/app app hal/include/hal hal hal/emu/include/hal_emu hal_emu)
  set(installed "")
  while(libs)
    list(POP_FRONT libs tgt name)
    list(POP_FRONT headers src dst)
    if(NOT TARGET ${tgt})
      continue()  # rins_hal_emu exists only with the host tools
    endif()
    set_target_properties(${tgt} PROPERTIES EXPORT_NAME ${name})
    # The firmware headers are C++14 (docs/conventions.md); the emulated board's are C++17.
    rins_usage_scope(${tgt} scope)
    if(name STREQUAL "hal_emu")
      target_compile_features(${tgt} ${scope} cxx_std_17)
    else()
      target_compile_features(${tgt} ${scope} cxx_std_14)
    endif()
    list(APPEND installed ${tgt})
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/${src}/ DESTINATION ${RINS_INSTALL_INCLUDEDIR}/${dst}
            FILES_MATCHING PATTERN "*.h")
  endwhile()
  install(TARGETS ${installed} EXPORT rinsTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT rinsTargets NAMESPACE rins:: DESTINATION ${RINS_INSTALL_CMAKEDIR})

  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/rinsConfig.cmake.in
                                ${PROJECT_BINARY_DIR}/rinsConfig.cmake INSTALL_DESTINATION ${RINS_INSTALL_CMAKEDIR})
  # 0.x: a new minor version may change the interface, so only the same MAJOR.MINOR is compatible.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/rinsConfigVersion.cmake
                                   VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/rinsConfig.cmake ${PROJECT_BINARY_DIR}/rinsConfigVersion.cmake
          DESTINATION ${RINS_INSTALL_CMAKEDIR})

  foreach(tool rins-emu rins)
    if(TARGET ${tool})
      install(TARGETS ${tool} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    endif()
  endforeach()
  if(TARGET rins-emu)
    # The example scenarios (scenarios/bad-typo.toml is a test input and stays out).
    install(FILES ${PROJECT_SOURCE_DIR}/scenarios/paper-table2.toml
                  ${PROJECT_SOURCE_DIR}/scenarios/paper-table2-stable-bias.toml
                  ${PROJECT_SOURCE_DIR}/scenarios/short-static.toml
                  ${PROJECT_SOURCE_DIR}/scenarios/turntable-19pos.toml
                  ${PROJECT_SOURCE_DIR}/scenarios/turntable-19pos-log.toml
            DESTINATION ${CMAKE_INSTALL_DATADIR}/rins/scenarios)
  endif()
  install(FILES ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/CHANGELOG.md
          DESTINATION ${CMAKE_INSTALL_DOCDIR})
endfunction()
