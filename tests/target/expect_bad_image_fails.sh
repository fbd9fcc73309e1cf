#!/usr/bin/env bash
# ctest driver: building the deliberately bad image (malloc + operator new) must fail in the
# post-link symbol check and name the forbidden symbols. Usage: expect_bad_image_fails.sh M7_BINARY_DIR
set -uo pipefail
bin=$1
rm -f "$bin/bin/rins-m7-bad-heap.elf"
out=$(cmake --build "$bin" --target rins-m7-bad-heap 2>&1)
rc=$?
flat=$(echo "$out" | tr '\n' ' ' | tr -s ' ')
echo "$out" | grep -E "check_image|forbidden" || true
if [ $rc -eq 0 ]; then echo "FAIL: the bad image built (rc 0)"; exit 1; fi
for sym in malloc _Znaj __cxa_throw __aeabi_unwind_cpp_pr0 _Unwind_RaiseException _ZTIi; do
  echo "$flat" | grep -Eq "forbidden symbols[^:]*: [^ ]*\b$sym\b" ||
    { echo "FAIL: $sym not reported"; exit 1; }
done
echo "PASS: the symbol check rejected the image"
