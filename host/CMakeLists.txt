# Host tools: link transports (tcp, usb, can), the rins CLI, reports.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/CMakeLists.txt)
  add_subdirectory(src)
endif()
