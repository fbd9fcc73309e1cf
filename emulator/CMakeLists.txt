# Emulator: truth model, sensor models, FPGA frames, recordings (src/), the emulation harness that runs
# the firmware on the emulated board (harness/), and the rins-emu CLI (cli/: thin wrappers, one
# cmd_*.cpp per subcommand).
add_subdirectory(src)
add_subdirectory(harness)
add_subdirectory(cli)
