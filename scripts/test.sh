#!/usr/bin/env bash
# The README's test command: install what is missing, build, run every test; non-zero on failure.
#   1. host preset (Release): the whole suite, slow tests included;
#   2. host-asan preset (Debug -O1, ASan + UBSan): everything but the "slow" label.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
jobs=$(nproc)
cmake --preset host
cmake --build --preset host -j "$jobs"
ctest --preset host
if [ "${RINS_SKIP_ASAN:-0}" != 1 ]; then
  cmake --preset host-asan
  cmake --build --preset host-asan -j "$jobs"
  ctest --preset host-asan
fi
echo "scripts/test.sh: all test configurations passed"
