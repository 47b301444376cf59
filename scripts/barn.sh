#!/usr/bin/env bash
# BARN-2D (issue 8): the 300 BARN worlds (datasets/barn/, Perille et al. 2020) as worlds of
# cylinders, the BARN Challenge task (start (-2.25, 3) facing +y, goal (-2.25, 13), success within
# 1 m, timeout 100 s) driven by fusion-sim with the LiDAR-only planner at 0.5 and 1.0 m/s, as the
# Jackal (`--robot jackal`, default: its 0.508 x 0.430 m rectangle in the planner and in the
# collision judge) or as a 0.2 m-radius disc (`--robot disc`, the half width: a smaller robot). Reports success / collision / timeout rates and the challenge score (2022: a = 4,
# 2024: a = 2), overall and for the 50 hardest worlds by the paper's difficulty metrics, beside
# the published Gazebo DWA baseline. A kinematic simulation: "BARN-2D", never a challenge score.
# Writes results/barn-2d.md, results/barn-2d.csv and results/figures/barn/ (failed runs); the csv's
# rows of the other robot are kept, so the table shows both robots' latest runs.
# Usage: scripts/barn.sh [--robot jackal|disc] [--worlds all|hard50|public50|"i j k"] [--speeds "0.5 1.0"] [--jobs 2] [--bin DIR] [--work DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
worlds=all speeds="0.5 1.0" jobs=2 bin="$root/build/bin" work="${TMPDIR:-/tmp}/fusion-barn" robot=jackal
while [[ $# -gt 0 ]]; do
  case "$1" in
    --robot) robot="$2"; shift 2 ;;
    --worlds) worlds="$2"; shift 2 ;;
    --speeds) speeds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "barn.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
case "$robot" in
  jackal) robot_args="--robot jackal" ;;
  disc) robot_args="--robot-radius 0.2" ;;
  *) echo "barn.sh: --robot must be jackal or disc, got '$robot'" >&2; exit 2 ;;
esac
sim="$bin/fusion-sim"
[[ -x "$sim" ]] || { echo "barn.sh: $sim not found (build fusion-sim or pass --bin)" >&2; exit 2; }
mkdir -p "$work/worlds" "$root/results/figures/barn"
data="$root/datasets/barn"

# Worlds: YAML files of cylinders (the sim's world format), and the list to run.
python3 - "$data" "$work/worlds" "$worlds" > "$work/world_list.txt" <<'PY'
import csv, sys, os
data, out, sel = sys.argv[1:4]
stats = {int(r["world_idx"]): r for r in csv.DictReader(open(os.path.join(data, "barn_world_stats.csv")))}
cyl = {}
for r in csv.DictReader(open(os.path.join(data, "barn_cylinders_world_frame.csv"))):
    cyl.setdefault(int(r["world_idx"]), []).append((r["x_m"], r["y_m"], r["radius_m"]))
for i, cs in cyl.items():
    with open(os.path.join(out, f"barn_{i}.yaml"), "w") as f:
        f.write(f"# BARN world {i} (Perille et al. 2020; datasets/barn/MANIFEST.md), cylinders 2 m high\n")
        f.write("rig: paper_robot\nstart: [-2.25, 3.0, 89.954373]\ngoal: [-2.25, 13.0, 90]\ncylinders:\n")
        for x, y, r in cs: f.write(f"  - {{center: [{x}, {y}], radius: {r}, z: [0, 2.0]}}\n")
def difficulty(r):  # larger = harder: near obstacles, low visibility, dispersed, narrow, tortuous
    return (-float(r["nm_dist_closest_obstacle"]) - float(r["nm_avg_visibility"]) + float(r["nm_dispersion"])
            - float(r["nm_characteristic_dimension"]) + float(r["nm_tortuosity"]))
if sel == "all": ids = sorted(cyl)
elif sel == "hard50": ids = sorted(sorted(cyl, key=lambda i: -difficulty(stats[i]))[:50])
elif sel == "public50": ids = [6 * k for k in range(50)]
else: ids = [int(x) for x in sel.split()]
print("\n".join(str(i) for i in ids))
PY
jobfile="$work/jobs.txt"
: > "$jobfile"
for v in $speeds; do while read -r i; do echo "$i $v" >> "$jobfile"; done < "$work/world_list.txt"; done
echo "barn.sh: $(wc -l < "$jobfile") runs, $jobs at a time, work dir $work" >&2
start=$(date +%s)
export sim work robot robot_args BARN_JOBS="$jobs"
xargs -P "$jobs" -L 1 bash -c '
  i=$0 v=$1 out="$work/$robot/run_${0}_v$1"
  [[ -f "$out/result.json" ]] && exit 0
  "$sim" --world "$work/worlds/barn_$i.yaml" --out "$out" --planner lidar --static-map none $robot_args \
    --v-max "$v" --timeout 100 --success-radius 1.0 --no-depth-log -q || { echo "barn.sh: world $i at $v m/s failed" >&2; exit 255; }' < "$jobfile"
elapsed=$(( $(date +%s) - start ))

python3 - "$data" "$work" "$root/results" "$elapsed" "$worlds" "$robot" $speeds <<'PY'
import csv, json, os, shutil, sys, statistics as st
data, work, results, elapsed, sel, robot, speeds = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5], sys.argv[6], sys.argv[7:]
stats = {int(r["world_idx"]): r for r in csv.DictReader(open(os.path.join(data, "barn_world_stats.csv")))}
ids = [int(x) for x in open(os.path.join(work, "world_list.txt")).read().split()]
def difficulty(r):
    return (-float(r["nm_dist_closest_obstacle"]) - float(r["nm_avg_visibility"]) + float(r["nm_dispersion"])
            - float(r["nm_characteristic_dimension"]) + float(r["nm_tortuosity"]))
hard = set(sorted(stats, key=lambda i: -difficulty(stats[i]))[:50])
def score(r, ot, a):
    if not r["success"]: return 0.0
    t = r["time_s"] - max(r["first_motion_s"], 0.0)
    return ot / min(max(t, a * ot), 8 * ot)
rows = []
for v in speeds:
    for i in ids:
        r = json.load(open(os.path.join(work, robot, f"run_{i}_v{v}", "details.json")))
        ot = float(stats[i]["challenge_optimal_time_s"])
        rows.append(dict(robot=robot, world=i, v_max=float(v), hard=i in hard, success=r["success"], collided=r["collided"], timed_out=r["timed_out"],
                         time_s=r["time_s"] - max(r["first_motion_s"], 0.0), min_clearance_m=r["min_clearance_m"],
                         score_2022=score(r, ot, 4.0), score_2024=score(r, ot, 2.0), hit=r["collision_object"],
                         state=r["planner_state"], recoveries=r["recoveries"], left_m=r["final_goal_distance_m"]))
keys = ["robot","world","v_max","hard","success","collided","timed_out","time_s","min_clearance_m","score_2022","score_2024"]
# Rows of the other robot from the previous csv (a csv without the robot column holds disc runs).
kept = []
csv_path = os.path.join(results, "barn-2d.csv")
if os.path.exists(csv_path):
    for r in csv.DictReader(open(csv_path)):
        if r.get("robot", "disc") == robot: continue
        kept.append(dict(robot=r.get("robot", "disc"), world=int(r["world"]), v_max=float(r["v_max"]), hard=r["hard"] == "true",
                         success=r["success"] == "true", collided=r["collided"] == "true", timed_out=r["timed_out"] == "true",
                         time_s=float(r["time_s"]), min_clearance_m=float(r["min_clearance_m"]),
                         score_2022=float(r["score_2022"]), score_2024=float(r["score_2024"])))
allrows = rows + kept
with open(csv_path, "w") as f:
    f.write(",".join(keys) + "\n")
    for r in allrows: f.write(",".join(("true" if r[k] else "false") if isinstance(r[k], bool) else (f"{r[k]:.4f}" if isinstance(r[k], float) else str(r[k])) for k in keys) + "\n")
def summary(rs):
    n = len(rs); ok = [r for r in rs if r["success"]]
    pct = lambda k: 100.0 * sum(r[k] for r in rs) / n
    return (f"{n} | {pct('success'):.1f} % | {pct('collided'):.1f} % | {pct('timed_out'):.1f} % | "
            f"{(st.mean(r['time_s'] for r in ok) if ok else float('nan')):.1f} | {st.mean(r['score_2022'] for r in rs):.4f} | {st.mean(r['score_2024'] for r in rs):.4f}")
label = {"jackal": "Jackal 0.508 x 0.430 m rectangle", "disc": "0.2 m disc (half the Jackal's width: a smaller robot)"}
md = ["# BARN-2D: the BARN worlds in fusion-sim (kinematic), beside the published Gazebo figures", "",
      "Generated by `scripts/barn.sh --robot jackal` and `scripts/barn.sh --robot disc`: the BARN Challenge task (start",
      "(-2.25, 3) facing +y, goal (-2.25, 13), success within 1 m, no collision, 100 s timeout), fusion-sim's LiDAR-only",
      "planner (plan module navigator: A* + DWA + recoveries) on the costmap of its simulated 240-degree LiDAR, no prior",
      "map. Two robots: the **Jackal** (Clearpath's 0.508 m x 0.430 m outline centred on base_link, the footprint of the",
      "published Gazebo runs) as a rectangle in the planner (the DWA's polygon clearance, the global path at its inscribed",
      "radius) and in the collision judge (the exact rectangle-to-cylinder distance), and a **0.2 m disc**, a smaller",
      "robot, kept for comparison with earlier sessions. Collision = the footprint touched a true cylinder. T = time from",
      "the first motion. Score per trial = 1[success] OT / clip(T, a OT, 8 OT) (2022: a = 4, max 0.25; 2024: a = 2, max",
      "0.5). Hardest 50 = the 50 worlds with the largest sum of the paper's z-scored difficulty metrics (closer",
      "obstacles, less visibility, more dispersion, narrower, more tortuous). **BARN-2D is a kinematic simulation (no",
      "wheel slip, no odometry error, exact LiDAR model): compare with care, never as a challenge score.**", "",
      "| robot | set | v_max [m/s] | worlds | success | collision | timeout | mean T of successes [s] | score (2022, a=4) | score (2024, a=2) |",
      "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
for rb in ["jackal", "disc"]:
    mine = [r for r in allrows if r["robot"] == rb]
    for v in sorted({r["v_max"] for r in mine}):
        rs = [r for r in mine if r["v_max"] == v]
        md.append(f"| {label[rb]} | {'all 300' if len(rs) == 300 else 'all run'} | {v:g} | " + summary(rs) + " |")
        hr = [r for r in rs if r["hard"]]
        if hr: md.append(f"| {label[rb]} | hardest 50 (of those run) | {v:g} | " + summary(hr) + " |")
md += ["| Jackal, DWA baseline, Gazebo (the-barn-challenge README, 2022) | all 300 | 0.5 | 300 | 88 % | 4.8 % | 7.2 % | 33.5 | 0.1693 | - |", "",
       f"## Failures ({label[robot]}, this run)", ""]
fails = [r for r in rows if not r["success"]]
for r in fails:
    what = f"collided with {r['hit']}" if r["collided"] else f"timed out ({r['state']}, {r['left_m']:.1f} m from the goal, {r['recoveries']} recoveries)"
    md.append(f"- world {r['world']} at {r['v_max']} m/s{' (hard)' if r['hard'] else ''}: {what}")
if not fails: md.append("- none")
for rb in sorted({r["robot"] for r in kept}):
    kf = [r for r in kept if r["robot"] == rb and not r["success"]]
    md += ["", f"## Failures ({label[rb]}, kept from the previous csv)", ""]
    md += [f"- world {r['world']} at {r['v_max']} m/s{' (hard)' if r['hard'] else ''}: {'collided' if r['collided'] else 'timed out'}" for r in kf] or ["- none"]
fig_dir = os.path.join(results, "figures", "barn")
os.makedirs(fig_dir, exist_ok=True)
for f in os.listdir(fig_dir):  # this robot's figures are this run's failures only
    if f.startswith(f"barn_{robot}_") and f.endswith(".png"): os.remove(os.path.join(fig_dir, f))
for r in fails[:16]:
    src = os.path.join(work, robot, f"run_{r['world']}_v{r['v_max']:g}", "run.png")
    if not os.path.exists(src): src = os.path.join(work, robot, f"run_{r['world']}_v{r['v_max']}", "run.png")
    if os.path.exists(src): shutil.copyfile(src, os.path.join(results, "figures", "barn", f"barn_{robot}_{r['world']}_v{r['v_max']:g}.png"))
md += ["", f"Figures of (up to 16) failed runs of this run: `results/figures/barn/barn_{robot}_<world>_v<speed>.png`.", "",
       f"This run ({label[robot]}): {len(rows)} runs in {elapsed} s of wall time ({os.environ.get('BARN_JOBS', '2')} processes on the shared 2-core machine).", "",
       "Reproduce: `scripts/barn.sh --robot jackal` and `scripts/barn.sh --robot disc` (all 300 worlds, both speeds; `--worlds hard50` for the hardest 50)."]
open(os.path.join(results, "barn-2d.md"), "w").write("\n".join(md) + "\n")
print("\n".join(l for l in md if l.startswith("| ")))
PY
