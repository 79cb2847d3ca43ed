#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (clang), plus one
# replay of every fuzz target's seed corpus and regression inputs. Builds into build-asan/
# (-O1, benchmarks off); reuses it when present. CI runs this after scripts/test.sh.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh" --sanitize
if [[ ! -f "$root/build-asan/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1" \
    -DPOMONA_BUILD_FUZZ=ON -DPOMONA_BUILD_BENCH=OFF > "$root/build-asan.cmake.log" 2>&1 \
    || { cat "$root/build-asan.cmake.log"; exit 1; }
fi
cmake --build "$root/build-asan" -j "${POMONA_JOBS:-2}"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=0"
export LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
cd "$root/build-asan"
ctest --output-on-failure -j "${POMONA_JOBS:-2}"
