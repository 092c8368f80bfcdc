#!/usr/bin/env bash
# Fuzzes the configuration readers (tests/fuzz/fuzz_config.cpp: the direct shear configuration and the
# scenario, with --set overrides) with libFuzzer for SECONDS (default 60), under the address and
# undefined-behaviour sanitizers: builds the CMake preset "fuzz" (clang++-14), grows the corpus in
# build/fuzz/corpus (seeded from examples/*.toml, read in place) and exits with libFuzzer's status, non-zero
# on a crash, a sanitizer report, a leak, a timeout (5 s per input) or an undocumented exception. The
# input that failed is written to build/fuzz/artifacts/ (rerun it: build/fuzz/tests/fuzz/fuzz_config FILE).
# Skipped (exit 0) where clang++-14, its libFuzzer runtime or its OpenMP runtime is missing.
# The mutations follow SIGRAN_FUZZ_SEED (default 1; 0 draws one), and SIGRAN_FUZZ_RUNS (default: no limit)
# stops after that many inputs: with both, a run replays the same inputs wherever it runs (the test suite
# does that), without them it explores. Inputs of earlier findings (tests/fuzz/regressions/) always run.
# Usage: scripts/run-fuzz.sh [SECONDS]    (SIGRAN_JOBS: build jobs, default nproc)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
[[ "$seconds" =~ ^[0-9]+$ ]] || { echo "usage: scripts/run-fuzz.sh [SECONDS]" >&2; exit 2; }

skip() {
  echo "run-fuzz: skipped: $* (Debian packages: clang-14 libclang-rt-14-dev libomp-14-dev; scripts/install-deps.sh)"
  exit 0
}
compiler=clang++-14
command -v "$compiler" >/dev/null || skip "no $compiler"
probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
printf '%s\n' '#include <cstddef>' '#include <cstdint>' \
  'extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) { return 0; }' > "$probe/probe.cpp"
"$compiler" -fsanitize=fuzzer,address,undefined "$probe/probe.cpp" -o "$probe/probe" 2>/dev/null ||
  skip "$compiler cannot link a libFuzzer target with the sanitizers (no libFuzzer runtime)"
printf '%s\n' '#include <omp.h>' 'int main() { return omp_get_max_threads() > 0 ? 0 : 1; }' > "$probe/omp.cpp"
"$compiler" -fopenmp "$probe/omp.cpp" -o "$probe/omp" 2>/dev/null || skip "$compiler has no OpenMP runtime (libomp)"

jobs=${SIGRAN_JOBS:-$(nproc)}
echo "run-fuzz: building preset fuzz (target fuzz_config, $jobs jobs)"
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz --target fuzz_config -j "$jobs" >/dev/null

seed=${SIGRAN_FUZZ_SEED:-1}
runs=${SIGRAN_FUZZ_RUNS:--1}
[[ "$seed" =~ ^[0-9]{1,9}$ && "$runs" =~ ^-?[0-9]+$ ]] || { echo "run-fuzz: SIGRAN_FUZZ_SEED (0-999999999) and SIGRAN_FUZZ_RUNS must be integers" >&2; exit 2; }
# A replay (SIGRAN_FUZZ_RUNS set) starts from the seeds alone, as on a clean clone, so that it is the same
# everywhere; exploring grows build/fuzz/corpus from run to run.
if [ "$runs" -gt 0 ]; then corpus=build/fuzz/corpus-replay; rm -rf "$corpus"; else corpus=build/fuzz/corpus; fi
artifacts=build/fuzz/artifacts
mkdir -p "$corpus" "$artifacts"
# Besides the examples themselves (read in place, never written to), the same files without their comments:
# smaller inputs, and the largest example fits in -max_len whole.
for f in examples/*.toml; do
  sed -E -e 's/^[[:space:]]*#.*$//' -e 's/[[:space:]]+#[^"]*$//' -e '/^[[:space:]]*$/d' "$f" \
    > "$corpus/seed-$(basename "$f")"
done
# And two with --set overrides (each after a NUL byte, as fuzz_config.cpp reads its input).
with_overrides() {  # SEED OVERRIDE...
  local seed=$corpus/seed-$1.toml out=$corpus/seed-$1-set.toml
  shift
  [ -f "$seed" ] || return 0
  cat "$seed" > "$out"
  for o in "$@"; do printf '\0%s' "$o" >> "$out"; done
}
with_overrides direct_shear_quick box.length=0.02 'test.normal_stresses=[100e3]'
with_overrides two_sphere_impact 'particles.1.velocity=[0.0, 0.0, -0.1]' output.directory=runs/x

log=build/fuzz/last-run.log
echo "run-fuzz: build/fuzz/tests/fuzz/fuzz_config for ${seconds} s at most, seed $seed, runs $runs ($corpus, seeds examples/ and tests/fuzz/regressions/)"
set +e
OMP_NUM_THREADS=1 \
ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:allocator_may_return_null=0 \
UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  build/fuzz/tests/fuzz/fuzz_config -max_total_time="$seconds" -max_len=4096 -timeout=5 -rss_limit_mb=2048 \
    -dict=tests/fuzz/config.dict -artifact_prefix="$artifacts/" -print_final_stats=1 \
    -seed="$seed" -runs="$runs" "$corpus" examples tests/fuzz/regressions > "$log" 2>&1
status=$?
set -e
execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
elapsed=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log")
drawn=$(sed -n 's/^INFO: Seed: \([0-9]*\).*/\1/p' "$log" | head -n 1)
if [ "$status" -eq 0 ] && [ "$runs" -gt 0 ] && [ "${execs:-0}" -lt "$runs" ]; then
  echo "run-fuzz: warning: the time limit came first: ${execs:-0} of the $runs inputs replayed (a slow machine: raise SECONDS)" >&2
fi
if [ "$status" -ne 0 ]; then
  tail -n 60 "$log"
  echo "run-fuzz: FAILED (libFuzzer exit status $status, seed ${drawn:-$seed}) after ${execs:-?} executions; the input is in $artifacts/, the log in $log" >&2
  exit "$status"
fi
echo "run-fuzz: no finding: ${execs:-?} executions in ${elapsed:-$seconds} s, seed ${drawn:-$seed}, corpus $(ls "$corpus" | wc -l) inputs (log: $log)"
