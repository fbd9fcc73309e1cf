# hal/emu: the emulated navigation board (host C++17): virtual clock, FPGA model with latch FIFO,
# GPIO edge, UART + emulated motion controller, flash with power cuts, watchdog (docs/hal.md).
if(NOT RINS_BUILD_HOST_TOOLS)
  return()
endif()
add_library(rins_hal_emu STATIC fpga_model.cpp emu_flash.cpp motion_controller.cpp emu_board.cpp)
rins_public_include_dir(rins_hal_emu ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rins_hal_emu PUBLIC rins_hal rins_fw_common)
rins_project_warnings(rins_hal_emu)
