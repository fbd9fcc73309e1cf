# Helpers that apply the project's compile rules.
#
# rins_project_warnings(tgt): -Wall -Wextra -Werror and friends for the project's own code.
# rins_firmware_target(tgt):  firmware rules: C++14 (the TI cl6x dialect), no exceptions, no RTTI,
#                             and EIGEN_NO_MALLOC so that any Eigen heap allocation asserts.
function(rins_project_warnings tgt)
  target_compile_options(${tgt} PRIVATE
    $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-Wall -Wextra -Werror -Wshadow=local -Wnon-virtual-dtor
      -Wcast-align -Wpointer-arith -Wno-error=deprecated-declarations>
    $<$<COMPILE_LANG_AND_ID:C,GNU,Clang>:-Wall -Wextra -Werror>)
endfunction()

function(rins_firmware_target tgt)
  rins_project_warnings(${tgt})
  set_target_properties(${tgt} PROPERTIES CXX_STANDARD 14 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
  # GNU/Clang spelling; TI cl6x has exceptions and RTTI off by default (toolchains/ti-c6000.cmake).
  target_compile_options(${tgt} PRIVATE $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-fno-exceptions -fno-rtti>)
  target_compile_definitions(${tgt} PRIVATE EIGEN_NO_MALLOC EIGEN_NO_IO RINS_FIRMWARE=1)
endfunction()
