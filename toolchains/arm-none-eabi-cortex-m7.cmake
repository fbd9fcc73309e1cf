# Toolchain: bare-metal Cortex-M7 with double-precision FPU (FPv5-D16), Debian's gcc-arm-none-eabi
# (12.2) + newlib (nano), for QEMU's mps2-an500 board (hal/mps2) or any Cortex-M7 with an FPU.
#
#   cmake --preset cortex-m7            (CMakePresets.json: binaryDir build-m7, this file)
#   cmake -S . -B build-m7 --toolchain toolchains/arm-none-eabi-cortex-m7.cmake \
#         -DRINS_BUILD_HOST_TOOLS=OFF -DRINS_BUILD_TESTS=OFF
#
# Code generation:
#   -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb: hardware double precision (the firmware
#     is double throughout), hard-float calling convention, Thumb-2.
#   -ffp-contract=off: no fused multiply-add contraction, so the target rounds like the host build
#     (x86-64 baseline has no FMA either); needed for the QEMU-vs-host agreement test.
#   -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit: no unwinder, no typeinfo,
#     no guard locks, no atexit registry (static destructors never run on a bare-metal target).
#   -ffunction-sections -fdata-sections + --gc-sections: unused code is dropped from the image.
#   --specs=nano.specs: newlib-nano's libc/libm; the image must not link malloc (checked by
#     hal/mps2/check_image.cmake after every link).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(RINS_TARGET_CPU cortex-m7 CACHE INTERNAL "rins target CPU (selects hal/mps2 and the targets/m7 images)")

find_program(RINS_ARM_GCC arm-none-eabi-gcc REQUIRED)
find_program(RINS_ARM_GXX arm-none-eabi-g++ REQUIRED)
set(CMAKE_C_COMPILER ${RINS_ARM_GCC})
set(CMAKE_CXX_COMPILER ${RINS_ARM_GXX})
set(CMAKE_ASM_COMPILER ${RINS_ARM_GCC})
find_program(CMAKE_OBJCOPY arm-none-eabi-objcopy)
find_program(CMAKE_SIZE arm-none-eabi-size)
find_program(RINS_ARM_NM arm-none-eabi-nm)

# No host run of test programs: compiler checks only build a static library.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(_rins_cpu "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb")
set(_rins_common "${_rins_cpu} -ffunction-sections -fdata-sections -ffp-contract=off -fno-common")
set(CMAKE_C_FLAGS_INIT "${_rins_common}")
set(CMAKE_CXX_FLAGS_INIT
    "${_rins_common} -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit")
set(CMAKE_ASM_FLAGS_INIT "${_rins_cpu}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${_rins_cpu} --specs=nano.specs -Wl,--gc-sections")
set(CMAKE_EXECUTABLE_SUFFIX_C ".elf")
set(CMAKE_EXECUTABLE_SUFFIX_CXX ".elf")

# Libraries and headers come from the cross toolchain's sysroot only ...
set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-none-eabi)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# ... except Eigen, which is header-only and target-independent: point find_package straight at
# Debian's config package (an explicit <Pkg>_DIR is not re-rooted), which adds only
# -isystem /usr/include/eigen3 (never /usr/include, whose glibc headers must not leak in).
if(NOT Eigen3_DIR AND EXISTS /usr/share/eigen3/cmake/Eigen3Config.cmake)
  set(Eigen3_DIR /usr/share/eigen3/cmake CACHE PATH "Eigen3 config (header-only, host package)")
endif()
