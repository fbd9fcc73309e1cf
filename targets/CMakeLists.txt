# targets/: the firmware images, one folder per board: m7 (QEMU mps2-an500: the timing replay of
# app::Firmware on hal/replay, the boot self-test), c6748 (app::Firmware on hal/c6748, TI cl6x only).
# Each image links the firmware libraries built for the target by its toolchain file.
if(RINS_TARGET_CPU STREQUAL "cortex-m7")
  add_subdirectory(m7)
elseif(RINS_TARGET_CPU STREQUAL "c6748")
  add_subdirectory(c6748)
endif()
