#!/usr/bin/env bash
# The unit and engine tests (tests/unit and tests/engine; not the long validation tests) under the address
# and undefined-behaviour sanitizers: builds the CMake preset "asan" (g++, -O1, warnings as errors) and runs
# them with leak detection; any sanitizer report or failed test ends it with a non-zero status.
# Usage: scripts/run-sanitizers.sh [GTEST_FILTER]    (SIGRAN_JOBS: build jobs, default nproc)
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${SIGRAN_JOBS:-$(nproc)}
echo "run-sanitizers: building preset asan (targets unit_tests and engine_tests, $jobs jobs)"
cmake --preset asan >/dev/null
cmake --build --preset asan --target unit_tests engine_tests -j "$jobs" >/dev/null

# ASan + UBSan with leak detection, on one OpenMP thread as ctest runs them (tests about threading set
# their own count). libgomp reports no leak here (checked with 1 and 2 threads), so LeakSanitizer runs
# without suppressions.
for tests in unit_tests engine_tests; do
  echo "run-sanitizers: build/asan/tests/$tests"
  OMP_NUM_THREADS=1 \
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "build/asan/tests/$tests" --gtest_brief=1 ${1:+--gtest_filter="$1"}
done
echo "run-sanitizers: no sanitizer report, every unit and engine test passed"
