#!/usr/bin/env bash
# Builds the tools with AddressSanitizer + UBSan (FUSION_SANITIZE=ON) in build-sanitize/ and runs
# them over the hostile-input corpus: the fuzzing harness's cases (tests/fuzz/fuzz.py, fixed seed)
# and, when given, the reproducers a longer run kept. Any sanitizer report is a finding.
#   scripts/sanitize.sh [CASES [SEED]]      default 300 cases of seed 1
# Environment: SANITIZE_BUILD (build-sanitize), SANITIZE_JOBS (2), SANITIZE_WORK
# (SANITIZE_BUILD/fuzz-SEED), SANITIZE_TIMEOUT (90 s a run: the instrumented tools are slower).
# ASan reserves terabytes of address space, so no ulimit -v here: its allocator refuses any one
# allocation above 4 GB instead (max_allocation_size_mb), which the tools must survive as well.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cases="${1:-300}"
seed="${2:-1}"
build="${SANITIZE_BUILD:-$here/build-sanitize}"
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFUSION_SANITIZE=ON -DFUSION_BUILD_TESTS=OFF \
  -DFUSION_BUILD_BENCH=OFF -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >/dev/null
cmake --build "$build" -j "${SANITIZE_JOBS:-2}"
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:allocator_may_return_null=1:max_allocation_size_mb=4096"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
exec python3 "$here/tests/fuzz/fuzz.py" --bin "$build/bin" --source "$here" \
  --work "${SANITIZE_WORK:-$build/fuzz-$seed}" --cases "$cases" --seed "$seed" --jobs "${SANITIZE_JOBS:-2}" \
  --timeout "${SANITIZE_TIMEOUT:-90}" --mem-gb 0

