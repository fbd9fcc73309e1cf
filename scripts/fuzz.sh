#!/usr/bin/env bash
# Bounded libFuzzer run of every parser target (tests/fuzz): configures a clang build dir with
# -fsanitize=fuzzer,address,undefined, builds the fuzz targets, runs each for FUZZ_SECONDS (default 30)
# or FUZZ_RUNS inputs over its committed corpus (tests/fuzz/corpus/<name>/, read-only: new inputs go to
# BUILD/corpus-new/<name>/). Exit status non-zero when a target crashes, leaks or trips a sanitizer;
# the reproducer is left in BUILD/artifacts/<name>/.
#   scripts/fuzz.sh [BUILD_DIR]        env: FUZZ_SECONDS, FUZZ_RUNS, FUZZ_SEED, FUZZ_TARGETS="frame messages ..."
# FUZZ_SEED=N with FUZZ_RUNS makes a run reproducible (CI uses it so a merge is judged on the same
# inputs every time); without FUZZ_SEED libFuzzer picks a fresh seed, which is how to explore.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-fuzz}
seconds=${FUZZ_SECONDS:-30}
targets=${FUZZ_TARGETS:-"frame messages server isotp recording"}
command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not installed (scripts/deps.sh)" >&2; exit 1; }
mkdir -p "$build"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DRINS_FUZZ=ON -DRINS_BUILD_BENCHMARKS=OFF \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -Wno-unknown-warning-option" >"$build/configure.log" 2>&1 \
  || { tail -20 "$build/configure.log"; exit 1; }
for t in $targets; do cmake --build "$build" --target "fuzz_$t" -j 2 >"$build/build.log" 2>&1 || { tail -20 "$build/build.log"; exit 1; }; done
status=0
for t in $targets; do
  mkdir -p "$build/corpus-new/$t" "$build/artifacts/$t"
  args=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=1024 -print_final_stats=1
        -artifact_prefix="$build/artifacts/$t/")
  [ -n "${FUZZ_RUNS:-}" ] && args+=(-runs="$FUZZ_RUNS")
  [ -n "${FUZZ_SEED:-}" ] && args+=(-seed="$FUZZ_SEED")
  echo "fuzz.sh: fuzz_$t for ${seconds}s over tests/fuzz/corpus/$t"
  if ! "$build/bin/fuzz_$t" "${args[@]}" "$build/corpus-new/$t" "tests/fuzz/corpus/$t" >"$build/fuzz_$t.log" 2>&1; then
    echo "fuzz.sh: fuzz_$t FAILED, see $build/fuzz_$t.log and $build/artifacts/$t/" >&2
    tail -30 "$build/fuzz_$t.log" >&2
    status=1
  else
    grep -E "stat::number_of_executed_units|cov:" "$build/fuzz_$t.log" | tail -2
  fi
done
exit $status
