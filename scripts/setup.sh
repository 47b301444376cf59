#!/usr/bin/env bash
# Installs every Debian 12 package the toolkit needs (idempotent, non-interactive, quick when
# all is present), then configures and builds the project in build/ (Release).
#   scripts/setup.sh            install + build
#   FUSION_SKIP_BUILD=1 scripts/setup.sh   install only
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

packages=(
  build-essential cmake pkg-config git ccache
  libeigen3-dev libopencv-dev libopencv-contrib-dev libceres-dev libpcl-dev
  libapriltag-dev libyaml-cpp-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev libtbb-dev libdeflate-dev
  libzstd-dev liblz4-dev libsqlite3-dev sqlite3
  librosbag-storage-dev libroscpp-dev libsensor-msgs-dev libnav-msgs-dev libgeometry-msgs-dev
  libtf2-ros-dev libtf2-msgs-dev libstd-msgs-dev ros-core python3-rosbag
  python3-sensor-msgs python3-nav-msgs python3-geometry-msgs python3-tf2-msgs
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} packages: ${missing[*]}" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# Node.js for the ROS 2 interoperability tests (tests/rosbag2/node: @mcap/core,
# @foxglove/rosmsg2-serialization, ...): Debian's nodejs and npm when the machine has none, then
# the locked packages with `npm ci`, skipped when node_modules already matches the lock file.
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  echo "setup: installing nodejs npm" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
fi
node_dir="$here/tests/rosbag2/node"
if ! cmp -s "$node_dir/package-lock.json" "$node_dir/node_modules/.fusion-lock" 2>/dev/null; then
  echo "setup: npm ci in tests/rosbag2/node" >&2
  (cd "$node_dir" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
  cp "$node_dir/package-lock.json" "$node_dir/node_modules/.fusion-lock"
fi

if [ "${FUSION_SKIP_BUILD:-0}" = "1" ]; then exit 0; fi
jobs="${FUSION_JOBS:-$(nproc)}"
cmake -S "$here" -B "$here/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$here/build" -j "$jobs"
