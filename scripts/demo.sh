#!/usr/bin/env bash
# The main job end to end on the data embedded in datasets/ (sets up first):
#   1. calibrate the paper's rig (two D435i cameras through a reference camera) on a rendered
#      calibration set with known truth, and compare with the truth; then camera to LiDAR on a
#      rendered ChArUco plate cut by the scan plane;
#   2. drive the paper's room scenario in closed loop (rendered depth + LiDAR -> fused costmap
#      -> DWA) and log it;
#   3. replay that log: project depth onto the scan plane and build the multilayer costmap;
#   4. replay it through the planner open loop (fused vs LiDAR-only layers).
#   5. check the logged rig (transform tree, warnings, top and side views).
# Usage: scripts/demo.sh [OUT_DIR]   (default: out/demo)
#   FUSION_BIN=DIR scripts/demo.sh   uses the tools already built in DIR (no setup, no build)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$here/out/demo}"
if [ -z "${FUSION_BIN:-}" ]; then "$here/scripts/setup.sh"; fi
bin="${FUSION_BIN:-$here/build/bin}"
mkdir -p "$out"
step() { printf '\n== %s\n' "$*" >&2; }

step "1/5 calibration: render a calibration set of the paper's rig, then fusion-calibrate"
"$bin/fusion-sim" calibration-set --out "$out/calib_set" --truth "$out/calib_truth" --seed 1 --quiet
"$bin/fusion-calibrate" --log "$out/calib_set" --reference ref --cameras cam_left,cam_right --out "$out/calib" --quiet
"$bin/fusion-sim" calibration-error --calibration "$out/calib/calibration.yaml" --truth "$out/calib_truth" \
  --json "$out/calib/error_vs_truth.json"
"$bin/fusion-sim" lidar-calibration-set --out "$out/lidar_set" --truth "$out/lidar_truth" --seed 1 --quiet
"$bin/fusion-calibrate" lidar --log "$out/lidar_set" --camera cam_left --laser laser --board-border 0.14 \
  --out "$out/lidar_calib"

# The paper's room (A to B 5 m past a row of shelves with a table in it). In the corridor
# scenarios the crossing person walks into the braking robot in some seeds (seed 1 among them at
# the default depth resolution): results/paper-experiments.md has every scenario and seed.
world="$here/datasets/worlds/paper_room_5m.yaml"
step "2/5 closed loop: the paper's room (A to B 5 m) with the fused planner"
"$bin/fusion-sim" --world "$world" --out "$out/run" --planner fused --seed 1 --quiet
cat "$out/run/result.json"

step "3/5 projection + multilayer costmap from the run's log"
"$bin/fusion-project" --log "$out/run" --out "$out/project" --costmap --min-height 0.05 --max-height 1.2 --quiet

# fusion-plan and fusion-project print a one-line summary each unless --quiet.
step "4/5 open-loop planning on the log: fused and LiDAR-only layers"
# The scenario's goal (x, y) from its `goal: [x, y, theta]` line.
goal=$(sed -n 's/^ *goal: *\[ *\([-0-9.]*\) *, *\([-0-9.]*\).*/\1,\2/p' "$world" | head -n 1)
# With the run's planner.yaml the fused replay is the run itself (commands.png: planned = logged).
"$bin/fusion-plan" --log "$out/run" --goal "$goal" --out "$out/plan_fused" --layers fused --config "$out/run/planner.yaml" --quiet
"$bin/fusion-plan" --log "$out/run" --goal "$goal" --out "$out/plan_lidar" --layers lidar --config "$out/run/planner.yaml" --quiet

step "5/5 the logged rig: transform tree, warnings, top and side views"
"$bin/fusion-rig" --log "$out/run" --out "$out/rig" --min-height 0.05 --max-height 1.2

cat <<EOT

Results under $out:
  calibration   $out/calib/calibration.yaml  report.json  (truth: $out/calib_truth/)
  camera-LiDAR  $out/lidar_calib/lidar_calibration.yaml  (truth: $out/lidar_truth/truth.yaml)
  closed loop   $out/run/result.json  (log: depth, scan, pose, odometry, cmd_vel)
  projection    $out/project/camera_scan/data.csv  fused_scan/data.csv
                $out/project/virtual_scan.png  (the depth frames of one scan, the height band, the pixel setting each beam)
                $out/project/scan_polar.png  (.csv: laser / camera_scan / fused_scan of that scan)
  costmap       $out/project/costmap/final/{static,lidar,camera,fused}.yaml/.pgm, *_cost.yaml/.png (mode: scale)  + colour PNG
                $out/project/costmap/final/layers.png  (the four layers side by side)
  planning      $out/plan_fused/{plan.csv,plan.png,summary.json}  $out/plan_lidar/...
                $out/plan_fused/commands.png  (planned vs logged v and omega over time)
EOT
echo "Figures (PNG):"
find "$out" -name '*.png' -not -path '*/data/*' -not -path '*/map/*' | sort | sed 's/^/  /'
cat <<EOT

To run the tools by name (as README.md and docs/your-robot.md do), from $here:
  export PATH=$bin:\$PATH
or install them: cmake --install build --prefix ~/.local   (then ~/.local/bin on PATH)
Next: docs/your-robot.md (your own rig, calibration set, log, node).
EOT
