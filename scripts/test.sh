#!/usr/bin/env bash
# Builds and runs the test suite: a native Release build, a portable Release build (no
# -march=native, as users' AVX2-only machines get; skip with RESOS_SKIP_PORTABLE=1), then an
# ASan+UBSan build (skip with RESOS_SKIP_SANITIZE=1), each through ctest; then each libFuzzer target of fuzz/ for
# RESOS_FUZZ_SECONDS (default 60) with ASan+UBSan (skip with RESOS_SKIP_FUZZ=1). The mpirun tests
# run in the native build only (the portable and sanitizer builds test the farm's scheduler
# without MPI: Open MPI's own allocations would trip LeakSanitizer).
set -euo pipefail
cd "$(dirname "$0")/.."
RESOS_TEST_TOOLS=1 bash scripts/install-deps.sh  # also the Python tools of tests/python
jobs=$(nproc)
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DRESOS_BUILD_TESTS=ON
cmake --build build -j "$jobs"
(cd build && ctest --output-on-failure -j "$jobs" --timeout 900)
if [ "${RESOS_SKIP_PORTABLE:-0}" != 1 ]; then
  cmake -S . -B build-portable -G Ninja -DCMAKE_BUILD_TYPE=Release -DRESOS_NATIVE=OFF -DRESOS_BUILD_BENCH=OFF -DRESOS_MPI=OFF
  cmake --build build-portable -j "$jobs"
  (cd build-portable && ctest --output-on-failure -j "$jobs" --timeout 900)
fi
if [ "${RESOS_SKIP_SANITIZE:-0}" != 1 ]; then
  cmake -S . -B build-sanitize -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRESOS_SANITIZE=ON -DRESOS_BUILD_BENCH=OFF -DRESOS_MPI=OFF
  cmake --build build-sanitize -j "$jobs"
  (cd build-sanitize && ASAN_OPTIONS=abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     ctest --output-on-failure -j "$jobs" --timeout 900)
fi
if [ "${RESOS_SKIP_FUZZ:-0}" != 1 ]; then
  bash fuzz/run_fuzzers.sh "${RESOS_FUZZ_SECONDS:-60}"
fi
