# Post-link check of a firmware image (run with cmake -P):
#   -DIMAGE=<elf> -DNM=<arm-none-eabi-nm> -DSIZE=<arm-none-eabi-size> -DREPORT=<json out>
#   -DFLASH_BYTES=<n> -DRAM_BYTES=<n>
# Fails when the image links dynamic memory or C++ exception support (firmware rule: no heap, no
# exceptions), or when it does not fit the board's memories; writes flash/RAM use as JSON and prints
# them. Flash = .vectors + .text + .rodata + .ARM.exidx + .init_array + .data (load image);
# RAM = .data + .bss + .stack; static RAM = .data + .bss.
execute_process(COMMAND ${NM} --defined-only -g -C --no-demangle ${IMAGE}
                OUTPUT_VARIABLE syms RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "check_image: nm failed on ${IMAGE}")
endif()
execute_process(COMMAND ${NM} --no-demangle ${IMAGE} OUTPUT_VARIABLE allsyms)
set(forbidden
  malloc free calloc realloc _malloc_r _free_r _calloc_r _realloc_r memalign _sbrk _sbrk_r
  "_Znw[jm]" "_Zna[jm]" "_Zdl[Pv]" "_Zda[Pv]"
  __cxa_throw __cxa_allocate_exception __cxa_begin_catch __cxa_end_catch __cxa_rethrow
  __gxx_personality_v0 "__aeabi_unwind_cpp_pr[0-9]" "_Unwind_[A-Za-z_]+" __cxa_demangle
  _ZTI __dynamic_cast __cxa_guard_acquire printf _printf_r _vfprintf_r
  _svfprintf_r fopen)
set(bad "")
string(REPLACE "\n" ";" lines "${allsyms}")
foreach(line IN LISTS lines)
  if(line MATCHES "^[0-9a-fA-F]* *[A-Za-z] ([^ ]+)$")
    set(sym ${CMAKE_MATCH_1})
    foreach(f IN LISTS forbidden)
      if(sym MATCHES "^${f}")
        list(APPEND bad ${sym})
      endif()
    endforeach()
  endif()
endforeach()
if(bad)
  list(REMOVE_DUPLICATES bad)
  message(FATAL_ERROR "check_image: ${IMAGE} links forbidden symbols (heap, exceptions, RTTI, "
                      "stdio): ${bad}")
endif()

execute_process(COMMAND ${SIZE} -A ${IMAGE} OUTPUT_VARIABLE sizes RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "check_image: size failed on ${IMAGE}")
endif()
set(flash 0)
set(ram 0)
set(static_ram 0)
string(REPLACE "\n" ";" lines "${sizes}")
foreach(line IN LISTS lines)
  if(line MATCHES "^(\\.[A-Za-z_.]+) +([0-9]+) +([0-9]+)")
    set(sec ${CMAKE_MATCH_1})
    set(sz ${CMAKE_MATCH_2})
    if(sec MATCHES "^\\.(vectors|text|rodata|ARM\\.exidx|ARM\\.extab|init_array)$")
      math(EXPR flash "${flash} + ${sz}")
    elseif(sec STREQUAL ".data")
      math(EXPR flash "${flash} + ${sz}")
      math(EXPR ram "${ram} + ${sz}")
      math(EXPR static_ram "${static_ram} + ${sz}")
    elseif(sec STREQUAL ".bss")
      math(EXPR ram "${ram} + ${sz}")
      math(EXPR static_ram "${static_ram} + ${sz}")
    elseif(sec STREQUAL ".stack")
      math(EXPR ram "${ram} + ${sz}")
    endif()
  endif()
endforeach()
get_filename_component(name ${IMAGE} NAME)
message(STATUS "${name}: flash ${flash} bytes, RAM ${ram} bytes (incl. stack; static .data + .bss "
               "${static_ram} bytes); "
               "no heap/exception/RTTI/stdio symbols")
if(flash GREATER FLASH_BYTES OR ram GREATER RAM_BYTES)
  message(FATAL_ERROR "check_image: ${name} does not fit: flash ${flash}/${FLASH_BYTES}, "
                      "RAM ${ram}/${RAM_BYTES}")
endif()
file(WRITE ${REPORT} "{\"image\": \"${name}\", \"flash_bytes\": ${flash}, \"ram_bytes\": ${ram}, "
                     "\"static_ram_bytes\": ${static_ram}}\n")
