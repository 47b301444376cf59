#!/usr/bin/env bash
# Sets up (installs packages, builds in build/) and runs every test with ctest.
#   scripts/test.sh              everything
#   scripts/test.sh -R Costmap   extra arguments go to ctest
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh"
cd "$here/build"
exec ctest --output-on-failure -j "${FUSION_TEST_JOBS:-$(nproc)}" "$@"
