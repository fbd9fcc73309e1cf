# hal/c6748: register-level port for the TI C6748 navigation DSP board (EMIFA CS2 window to the FPGA,
# GPIO bank interrupt for the 200 Hz edge, UART2 to the motion controller, SPI NOR flash, Timer64P1
# watchdog, TSC). Built as a library only with TI's cl6x (toolchains/ti-c6000.cmake, RINS_TARGET_CPU
# c6748). On the host (and in the Cortex-M7 build) nothing is built here; tests/target compiles the
# port with RINS_C6748_HOSTCHECK as a syntax/interface check.
if(RINS_TARGET_CPU STREQUAL "c6748")
  enable_language(ASM)
  add_library(rins_hal_c6748 STATIC board_c6748.cpp vectors.asm)
  target_include_directories(rins_hal_c6748 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(rins_hal_c6748 PUBLIC rins_hal)
  set(RINS_C6748_LINKER_CMD ${CMAKE_CURRENT_SOURCE_DIR}/c6748.cmd CACHE INTERNAL "")
endif()
