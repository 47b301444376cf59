#!/usr/bin/env bash
# Fuzzes the built tools with hostile input at length (tests/fuzz/fuzz.py; CI runs 240 cases of
# seed 1 as the ctest FuzzShortRun).
#   scripts/fuzz.sh [CASES [SEED]]     default 2000 cases, seed 1
# Environment: FUZZ_JOBS (2), FUZZ_TIMEOUT (30 s a run), FUZZ_MEM_GB (4, the address-space cap),
# FUZZ_WORK (build/fuzz-SEED), FUZZ_TOOLS (comma-separated forms or tools; default all).
# Writes FUZZ_WORK/summary.json and summary.txt (findings by class, each with its stderr) and
# FUZZ_WORK/findings/<case>/ (the mutated inputs and repro.sh) for every finding.
# Exit status: 0 no finding, 1 findings.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cases="${1:-2000}"
seed="${2:-1}"
work="${FUZZ_WORK:-$here/build/fuzz-$seed}"
if [[ ! -x "$here/build/bin/fusion-project" ]]; then
  echo "fuzz.sh: build the tools first (cmake --build build)" >&2
  exit 2
fi
# The tools are copied: a rebuild while fuzzing must not swap binaries under a run.
bin="$work/bin"
rm -rf "$bin"
mkdir -p "$work"
cp -r "$here/build/bin" "$bin"
exec python3 "$here/tests/fuzz/fuzz.py" --bin "$bin" --source "$here" --work "$work" --cases "$cases" \
  --seed "$seed" --jobs "${FUZZ_JOBS:-2}" --timeout "${FUZZ_TIMEOUT:-30}" --mem-gb "${FUZZ_MEM_GB:-4}" \
  --tools "${FUZZ_TOOLS:-}"
