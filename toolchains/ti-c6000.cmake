# Toolchain: TI C6000 code generation tools (cl6x) for the navigation DSP, TI TMS320C6748 (C674x core,
# 456 MHz). Builds firmware/, hal/c6748 and the image targets/c6748 (rins-c6748); the TI compiler is
# not installed on the project's development and CI machines, so this file is exercised only where it
# is (see docs/target.md).
#
#   cmake -S . -B build-c6748 --toolchain toolchains/ti-c6000.cmake -DTI_CGT_C6000=/opt/ti/c6000_8.3.x \
#         -DRINS_BUILD_HOST_TOOLS=OFF -DRINS_BUILD_TESTS=OFF -DCMAKE_BUILD_TYPE=Release
#
# Options: -mv6740 (C674x ISA, floating point in hardware), --abi=eabi (ELF), --c++14 (the firmware's
# dialect; the TI compiler is the reason the firmware stays at C++14), --fp_mode=strict (no
# reassociation), no exceptions / RTTI (the TI defaults; --exceptions is not given).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR c6000)
set(RINS_TARGET_CPU c6748 CACHE INTERNAL "rins target CPU (selects hal/c6748)")

set(TI_CGT_C6000 "$ENV{TI_CGT_C6000}" CACHE PATH "TI C6000 code generation tools root (contains bin/cl6x)")
find_program(RINS_CL6X cl6x HINTS ${TI_CGT_C6000}/bin REQUIRED)
set(CMAKE_C_COMPILER ${RINS_CL6X})
set(CMAKE_CXX_COMPILER ${RINS_CL6X})
set(CMAKE_ASM_COMPILER ${RINS_CL6X})
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(_rins_ti "-mv6740 --abi=eabi --fp_mode=strict --display_error_number --diag_warning=225")
set(CMAKE_C_FLAGS_INIT "${_rins_ti}")
set(CMAKE_CXX_FLAGS_INIT "${_rins_ti} --c++14")
set(CMAKE_ASM_FLAGS_INIT "${_rins_ti}")
set(CMAKE_CXX_FLAGS_RELEASE_INIT "-O3 -DNDEBUG")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-z --rom_model --heap_size=0 --stack_size=0x10000 --warn_sections")

set(CMAKE_FIND_ROOT_PATH ${TI_CGT_C6000})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# Eigen is header-only: use the host's copy directly (cl6x accepts Eigen 3.4 with EIGEN_DONT_VECTORIZE).
if(NOT Eigen3_DIR AND EXISTS /usr/share/eigen3/cmake/Eigen3Config.cmake)
  set(Eigen3_DIR /usr/share/eigen3/cmake CACHE PATH "Eigen3 config (header-only)")
endif()
add_compile_definitions(EIGEN_DONT_VECTORIZE)
