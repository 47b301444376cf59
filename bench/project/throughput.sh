#!/bin/sh
# Whole-log throughput of fusion-project (issue 5: >= 20x real time on a 60 s log of 2 x 30 Hz
# depth + 40 Hz scan). Writes the log once with the sim module's log writer, then times the tool
# RUNS times (default 3) and prints wall and CPU seconds, the real-time factor of each run, their
# median, and the load average before and after (the machine is shared: CPU time / cores is what
# an idle machine would give at best).
#   bench/project/throughput.sh BUILD_DIR [WORK_DIR] [RUNS] [PNG_LEVEL]
# PNG_LEVEL (of the depth payloads, when the log is made): 0 (default) stored and unfiltered, as
# fusion-sim and fusion-import write depth; -1 OpenCV's level 1 (fusion-sim --png-level -1).
set -eu
build=${1:?usage: throughput.sh BUILD_DIR [WORK_DIR] [RUNS] [PNG_LEVEL]}
work=${2:-/tmp/fusion_project_throughput}
runs=${3:-3}
png_level=${4:-0}
mkdir -p "$work"
if [ ! -f "$work/log/rig.yaml" ]; then
  "$build/bin/make_sim_log" "$work/log" 60 "$png_level"
fi
frames=$(($(wc -l < "$work/log/cam_left/data.csv") - 1))
scans=$(($(wc -l < "$work/log/laser/data.csv") - 1))
echo "log: $frames depth frames per camera, $scans scans (60 s), $(du -sh "$work/log" | cut -f1)"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
factors=""
run=1
while [ "$run" -le "$runs" ]; do
  /usr/bin/time -f "%e %U %S" -o "$work/time.txt" \
    "$build/bin/fusion-project" --log "$work/log" --out "$work/out" --quiet
  read -r wall user sys < "$work/time.txt"
  factor=$(awk -v w="$wall" 'BEGIN { printf "%.1f", 60 / w }')
  factors="$factors $factor"
  awk -v r="$run" -v w="$wall" -v u="$user" -v s="$sys" -v f="$factor" \
    'BEGIN { printf "run %d: %.2f s wall, %.2f s CPU (%.2f user + %.2f sys), x%s real time\n", r, w, u + s, u, s, f }'
  run=$((run + 1))
done
echo "$factors" | tr ' ' '\n' | grep . | sort -n | awk '{ a[NR] = $1 } END { printf "median: x%s real time (target: x20)\n", a[int((NR + 1) / 2)] }'
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
