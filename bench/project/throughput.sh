#!/bin/sh
# Whole-log throughput of fusion-project (issue 5: >= 20x real time on a 60 s log of 2 x 30 Hz
# depth + 40 Hz scan). Writes the log once with the sim module's log writer, then times the tool.
#   bench/project/throughput.sh BUILD_DIR [WORK_DIR]
set -eu
build=${1:?usage: throughput.sh BUILD_DIR [WORK_DIR]}
work=${2:-/tmp/fusion_project_throughput}
mkdir -p "$work"
if [ ! -f "$work/log/rig.yaml" ]; then
  "$build/bin/make_sim_log" "$work/log" 60
fi
frames=$(($(wc -l < "$work/log/cam_left/data.csv") - 1))
scans=$(($(wc -l < "$work/log/laser/data.csv") - 1))
echo "log: $frames depth frames per camera, $scans scans (60 s)"
for run in 1 2 3; do
  start=$(date +%s.%N)
  "$build/bin/fusion-project" --log "$work/log" --out "$work/out" --quiet
  end=$(date +%s.%N)
  echo "run $run: $(echo "$end - $start" | bc) s wall, x$(echo "60 / ($end - $start)" | bc) real time"
done
