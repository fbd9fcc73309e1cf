# targets/c6748: the navigation board image, app::Firmware over hal/c6748, linked with cl6x
# (toolchains/ti-c6000.cmake) and the port's linker command file. Elsewhere tests/target compiles and
# links the same sources on the host against the port's RINS_C6748_HOSTCHECK stand-ins.
add_executable(rins-c6748 main.cpp installation.cpp)
rins_firmware_target(rins-c6748)
target_include_directories(rins-c6748 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rins-c6748 PRIVATE rins_hal_c6748 rins_app rins_link rins_calib rins_nav rins_io rins_fw_common)
target_link_options(rins-c6748 PRIVATE ${RINS_C6748_LINKER_CMD})
set_target_properties(rins-c6748 PROPERTIES LINK_DEPENDS ${RINS_C6748_LINKER_CMD})
