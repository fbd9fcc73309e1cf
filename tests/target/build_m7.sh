#!/usr/bin/env bash
# Configures and builds the Cortex-M7 firmware images (preset cortex-m7, toolchains/
# arm-none-eabi-cortex-m7.cmake) into BINARY_DIR: the ctest fixture of tests/target and tests/timing.
# Usage: build_m7.sh SOURCE_DIR BINARY_DIR [extra cmake -D arguments...]
set -euo pipefail
src=$1
bin=$2
shift 2
if ! command -v arm-none-eabi-g++ >/dev/null || ! command -v qemu-system-arm >/dev/null; then
  echo "build_m7.sh: arm-none-eabi-g++ or qemu-system-arm missing (scripts/deps.sh installs them)" >&2
  exit 1
fi
cmake -S "$src" -B "$bin" --preset cortex-m7 "$@" >"$bin.configure.log" 2>&1 ||
  { cat "$bin.configure.log" >&2; exit 1; }
# Everything under firmware/ must compile for the target (its own Makefile directory), then the
# targets/m7 images (each links the firmware libraries, hal/replay and hal/mps2; post-link size +
# forbidden-symbol checks). hal/emu is host code and not configured here.
make -C "$bin/firmware" -j 2 --no-print-directory
cmake --build "$bin" -j 2 --target rins-m7-selftest rins-m7-replay rins-m7-replay-slowed \
  rins-m7-replay-slowed-growth
for f in "$bin"/bin/*.size.json; do cat "$f"; done
