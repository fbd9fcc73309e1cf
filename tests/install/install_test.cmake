# The install_consumer test (tests/install/CMakeLists.txt passes the -D values): fails (FATAL_ERROR)
# unless every step works.
#   1. cmake --install BUILD_DIR --prefix WORK_DIR/prefix;
#   2. the installed static libraries are exactly the firmware libraries (no test, emulator or
#      host library);
#   3. consumer/ configured with find_package(rins VERSION EXACT) from that prefix, built and run
#      (it checks firmware results against closed forms);
#   4. the installed rins-emu and rins print "rins-emu VERSION" / "rins VERSION" for --version;
#   5. the installed rins-emu synthesizes 2 s of the installed short-static scenario and inspects it.
cmake_minimum_required(VERSION 3.25)

function(run_step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "${what}:\n${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc})")
  endif()
  set(step_out "${out}" PARENT_SCOPE)
endfunction()

set(prefix ${WORK_DIR}/prefix)
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

run_step("install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})

file(GLOB libs RELATIVE ${prefix}/${LIBDIR} ${prefix}/${LIBDIR}/*.a)
list(SORT libs)
set(want librins_app.a librins_calib.a librins_fw_common.a librins_hal_emu.a librins_io.a librins_link.a librins_nav.a)
if(NOT libs STREQUAL want)
  message(FATAL_ERROR "installed libraries in ${prefix}/${LIBDIR}: '${libs}', want '${want}'")
endif()

set(configure ${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/consumer -G ${GENERATOR}
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DRINS_EXPECTED_VERSION=${VERSION}
    -DCMAKE_BUILD_TYPE=${BUILD_TYPE} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
    "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${LINK_FLAGS}")
if(CXX_LAUNCHER)
  list(APPEND configure -DCMAKE_CXX_COMPILER_LAUNCHER=${CXX_LAUNCHER})
endif()
run_step("configure the consumer" ${configure})
file(STRINGS ${WORK_DIR}/consumer/CMakeCache.txt rins_dir REGEX "^rins_DIR:")
if(NOT rins_dir MATCHES "^rins_DIR:PATH=${prefix}/")
  message(FATAL_ERROR "the consumer found rins outside the install prefix ${prefix}: ${rins_dir}")
endif()
run_step("build the consumer" ${CMAKE_COMMAND} --build ${WORK_DIR}/consumer)
run_step("run the consumer" ${WORK_DIR}/consumer/rins_consumer)

foreach(tool rins-emu rins)
  run_step("${tool} --version" ${prefix}/${BINDIR}/${tool} --version)
  string(STRIP "${step_out}" got)
  if(NOT got STREQUAL "${tool} ${VERSION}")
    message(FATAL_ERROR "${tool} --version printed '${got}', want '${tool} ${VERSION}'")
  endif()
endforeach()

set(rec ${WORK_DIR}/short-static.rrec)
run_step("rins-emu generate" ${prefix}/${BINDIR}/rins-emu generate
         --scenario ${prefix}/${DATADIR}/rins/scenarios/short-static.toml --out ${rec} --duration-s 2 --quiet)
run_step("rins-emu inspect" ${prefix}/${BINDIR}/rins-emu inspect ${rec})
