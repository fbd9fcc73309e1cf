# Emulator: truth model, sensor models, FPGA frames, recordings, and the rins-emu CLI.
# Library sources live in emulator/src, CLI subcommands in emulator/cli/cmd_*.cpp (one file each,
# picked up automatically; each defines a registration function listed in cli/commands.h).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/CMakeLists.txt)
  add_subdirectory(src)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/CMakeLists.txt)
  add_subdirectory(cli)
endif()
