# Firmware modules. Each module is one static library; firmware code rules apply to all of them
# (see docs/conventions.md "Firmware code rules"). A module directory without CMakeLists.txt is
# not built yet.
foreach(mod common nav io calib app link)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${mod}/CMakeLists.txt)
    add_subdirectory(${mod})
  endif()
endforeach()
