# HAL interface (header-only) and its board ports: emu (emulated board, host only), replay (recorded
# frames through a RAM FIFO: the timing image and its host reference), mps2 (Cortex-M7 under
# QEMU), c6748 (TI C6748 navigation DSP board, TI compiler only).
add_library(rins_hal INTERFACE)
rins_public_include_dir(rins_hal ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rins_hal INTERFACE rins_fw_common)
foreach(port emu replay mps2 c6748)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${port}/CMakeLists.txt)
    add_subdirectory(${port})
  endif()
endforeach()
