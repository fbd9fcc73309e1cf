# hal/mps2: the Cortex-M7 board port for QEMU's mps2-an500 (ARM AN500): start-up + vector table,
# semihosting, UART console, SysTick, the linker script and the post-link image check. Built only with
# toolchains/arm-none-eabi-cortex-m7.cmake (preset cortex-m7); the images are in targets/m7.
if(NOT RINS_TARGET_CPU STREQUAL "cortex-m7")
  return()
endif()

set(RINS_MPS2_FLASH_BYTES 4194304 CACHE STRING "mps2-an500 code memory (ZBT SSRAM1), bytes")
set(RINS_MPS2_RAM_BYTES 4194304 CACHE STRING "mps2-an500 data memory (ZBT SSRAM2/3), bytes")
set(RINS_MPS2_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "hal/mps2 source directory")

# Board support as an object library, so the vector table is always linked.
add_library(rins_mps2_bsp OBJECT startup.cpp semihost.cpp console.cpp clock.cpp)
target_include_directories(rins_mps2_bsp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rins_mps2_bsp PUBLIC rins_hal)
rins_firmware_target(rins_mps2_bsp)

# rins_mps2_image(name SOURCES src... [LIBS lib...] [DEFINES d...]): an executable image name.elf
# linked with the board support, a map file, and the post-link check (forbidden symbols, flash/RAM
# fit, name.size.json).
function(rins_mps2_image name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS;DEFINES" ${ARGN})
  set(ld ${RINS_MPS2_DIR}/mps2_an500.ld)
  add_executable(${name} ${A_SOURCES} $<TARGET_OBJECTS:rins_mps2_bsp>)
  rins_firmware_target(${name})
  target_include_directories(${name} PRIVATE ${RINS_MPS2_DIR})
  target_link_libraries(${name} PRIVATE rins_hal ${A_LIBS})
  if(A_DEFINES)
    target_compile_definitions(${name} PRIVATE ${A_DEFINES})
  endif()
  target_link_options(${name} PRIVATE -T${ld} -nostartfiles
                      -Wl,-Map=$<TARGET_FILE_DIR:${name}>/${name}.map -Wl,--print-memory-usage)
  set_target_properties(${name} PROPERTIES LINK_DEPENDS ${ld})
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DIMAGE=$<TARGET_FILE:${name}> -DNM=${RINS_ARM_NM}
            -DSIZE=${CMAKE_SIZE} -DREPORT=$<TARGET_FILE_DIR:${name}>/${name}.size.json
            -DFLASH_BYTES=${RINS_MPS2_FLASH_BYTES} -DRAM_BYTES=${RINS_MPS2_RAM_BYTES}
            -P ${RINS_MPS2_DIR}/check_image.cmake
    VERBATIM)
endfunction()
