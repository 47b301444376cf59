#!/usr/bin/env bash
# Closed-loop experiments: every scenario datasets/worlds/<PREFIX>*.yaml with the LiDAR-only and
# the fused planner, the paper's static DWA (--prediction off: every obstacle static) and the
# predictive one (--prediction on: people tracked and predicted), over N seeds. Writes
#   results/<NAME>.csv   one row per run: scenario,planner,prediction,seed,success,collided,timed_out,
#                        time_s,path_length_m,min_clearance_m,min_person_clearance_m,collision_object,collision_kind,
#                        collision_speed_mps (the robot's speed at the contact: 0 = a walker walked into it standing)
#   results/<NAME>.md    a table per scenario family, what was hit, how to reproduce
#   results/figures/<scenario>_<planner>_<prediction>_seed1.png   trajectory figures (seed 1)
# Usage: scripts/experiments.sh --prefix paper_ --name paper-experiments [--seeds N] [--jobs J]
#          [--depth-decimation K] [--planners "lidar fused"] [--predictions "off on"] [--bin DIR] [--work DIR]
#          [--summary-only]  (no runs: the tables and figures again from the runs already in the work dir)
# Defaults: 10 seeds, 2 parallel runs, depth at full resolution (848 x 480; --depth-decimation 4
# renders 1/4 of it with the same field of view and noise model, about 4x faster).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seeds=10 jobs=2 decimation=1 bin="$root/build/bin" work="" prefix="" name="" planners="lidar fused" predictions="off on" run=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --prefix) prefix="$2"; shift 2 ;;
    --name) name="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --depth-decimation) decimation="$2"; shift 2 ;;
    --planners) planners="$2"; shift 2 ;;
    --predictions) predictions="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --summary-only) run=0; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "experiments.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
[[ -n "$prefix" && -n "$name" ]] || { echo "experiments.sh: --prefix and --name are required (see --help)" >&2; exit 2; }
work="${work:-${TMPDIR:-/tmp}/fusion-$name}"
sim="$bin/fusion-sim"
[[ -x "$sim" ]] || { echo "experiments.sh: $sim not found (build fusion-sim or pass --bin)" >&2; exit 2; }
mkdir -p "$work" "$root/results/figures"
scenarios=()
for f in "$root"/datasets/worlds/"$prefix"*.yaml; do scenarios+=("$(basename "$f" .yaml)"); done
[[ ${#scenarios[@]} -gt 0 ]] || { echo "experiments.sh: no datasets/worlds/$prefix*.yaml" >&2; exit 2; }

jobfile="$work/jobs.txt"
: > "$jobfile"
for s in "${scenarios[@]}"; do
  for p in $planners; do
    for q in $predictions; do
      for ((seed = 1; seed <= seeds; ++seed)); do echo "$s $p $q $seed" >> "$jobfile"; done
    done
  done
done
echo "experiments.sh: $(wc -l < "$jobfile") runs, $jobs at a time, work dir $work" >&2
start=$(date +%s)
export sim work root decimation
[[ $run == 1 ]] && xargs -P "$jobs" -L 1 bash -c '
  s=$0 p=$1 q=$2 seed=$3 out="$work/$0_$1_$2_$3"
  if ! "$sim" --world "$root/datasets/worlds/$s.yaml" --out "$out" --planner "$p" --prediction "$q" --seed "$seed" \
       --no-depth-log --depth-decimation "$decimation" --overwrite -q; then
    echo "experiments.sh: run $s $p $q $seed failed" >&2; exit 255
  fi' < "$jobfile"
if [[ $run == 1 ]]; then
  elapsed=$(( $(date +%s) - start ))
  echo "$elapsed" > "$work/elapsed_s"
else
  elapsed=$(cat "$work/elapsed_s" 2>/dev/null || echo 0)  # the wall time of the runs summarized
fi

python3 - "$work" "$root/results" "$name" "$seeds" "$elapsed" "$decimation" "$planners" "$predictions" "$prefix" "${scenarios[@]}" <<'PY'
import json, sys, os, shutil, statistics as st
work, results, name, seeds, elapsed, decimation, planners, predictions, prefix = sys.argv[1:10]
scenarios = sys.argv[10:]
seeds, elapsed = int(seeds), int(elapsed)
planners, predictions = planners.split(), predictions.split()
cols = ["scenario", "planner", "prediction", "seed", "success", "collided", "timed_out", "time_s", "path_length_m",
        "min_clearance_m", "min_person_clearance_m", "collision_object", "collision_kind", "collision_speed_mps"]
REACTION_S = 0.3  # s: see "What was hit"
def unavoidable(r):  # a contact with a person no held command escaped REACTION_S after they set off
    return (r.get("collision_kind") == "person" and r.get("person_set_off_s", -1) >= 0 and
            r.get("escape_deadline_s", -1) < r["person_set_off_s"] + REACTION_S)
rows, runs = [], {}
sim_time = cpu_wall = 0.0
for s in scenarios:
    for p in planners:
        for q in predictions:
            for seed in range(1, seeds + 1):
                r = json.load(open(os.path.join(work, f"{s}_{p}_{q}_{seed}", "details.json")))
                runs[(s, p, q, seed)] = r
                rows.append([s, p, q, seed] + [r.get(k) for k in cols[4:]])
                sim_time += r["time_s"]; cpu_wall += r["wall_time_s"]
def fmt(v):
    if v is None: return ""
    return ("true" if v else "false") if isinstance(v, bool) else (f"{v:.4f}" if isinstance(v, float) else str(v))
with open(os.path.join(results, f"{name}.csv"), "w") as f:
    f.write(",".join(cols) + "\n")
    for r in rows: f.write(",".join(fmt(v) for v in r) + "\n")
res = "848 x 480 (the D435's real resolution)" if decimation == "1" else f"1/{decimation} of 848 x 480 (same field of view, full-resolution noise model)"
md = [f"# Closed-loop experiments: datasets/worlds/{prefix}*.yaml", "",
      f"Generated by `scripts/experiments.sh --prefix {prefix} --name {name}` (fusion-sim: the rendered world drives the",
      "robot's own pipeline, `fusion::pipeline::RobotPipeline`, as fusion_node does). Planners: `lidar` (static + LiDAR",
      "layers) and `fused` (static + LiDAR + camera layers); prediction `off` = the paper's DWA, every obstacle static;",
      "`on` = people tracked from the sensors (fusion::track) and predicted in the DWA (hard constraint, time to",
      f"collision) and the global path. Seeds 1..{seeds} move the furniture and set when and how fast each person",
      "walks, or how close the robot must come before they set off (`set_off_within`); once walking, people are",
      "not reactive: they walk their way whatever the robot does, the worst case. Robot: a",
      "0.25 m-radius disc, 1.0 m tall; collision = its footprint touched the true 3D shape of an obstacle below",
      f"1.0 m or a person. Depth rendered at {res}.", "",
      "| scenario | planner | prediction | runs | success | collision | timeout | min clearance [m] mean / worst | min clearance to people [m] mean / worst | time [s] (successes) |",
      "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
def summary(rs):
    n = len(rs); ok = [r for r in rs if r["success"]]
    pct = lambda key: f"{100 * sum(1 for r in rs if r[key]) / n:.0f} %"
    clear = [r["min_clearance_m"] for r in rs]
    pc = [r["min_person_clearance_m"] for r in rs if r.get("min_person_clearance_m") is not None]
    pcs = f"{st.mean(pc):.2f} / {min(pc):.2f}" if pc else "-"
    t = f"{st.mean(r['time_s'] for r in ok):.1f}" if ok else "-"
    return n, pct("success"), pct("collided"), pct("timed_out"), f"{st.mean(clear):.2f} / {min(clear):.2f}", pcs, t
for s in scenarios:
    for p in planners:
        for q in predictions:
            n, a, b, c, d, e, t = summary([runs[(s, p, q, k)] for k in range(1, seeds + 1)])
            md.append(f"| {s} | {p} | {q} | {n} | {a} | {b} | {c} | {d} | {e} | {t} |")
md += ["", "## All scenarios together", "", "Avoidable collisions: every collision but those with a person that no held command escaped 0.3 s after they set off (see What was hit).", "",
       "| planner | prediction | runs | success | collision | avoidable collisions | timeout | min clearance to people [m] mean / worst |",
       "| --- | --- | --- | --- | --- | --- | --- | --- |"]
for p in planners:
    for q in predictions:
        n, a, b, c, d, e, t = summary([r for (s, pp, qq, k), r in runs.items() if pp == p and qq == q])
        rs = [r for (s, pp, qq, k), r in runs.items() if pp == p and qq == q]
        avoidable = sum(1 for r in rs if r["collided"] and not unavoidable(r))
        md.append(f"| {p} | {q} | {n} | {a} | {b} | {avoidable} | {c} | {e} |")
md += ["", "## What was hit", "",
       "Each contact with the robot's speed at that instant: a robot that had stopped and was walked into by a",
       "(non-reactive) walker is listed as standing; it still counts as a collision above. For a person, the",
       "judge's escape analysis on the truth (`fusion::sim::LatestEscapeS`): the latest instant from which one held",
       "command (9 x 11 over the robot's limits, at its acceleration limits) still kept the robot clear of everything;",
       f"when that lies before {REACTION_S} s after the person set off (the time to see a walk begin: the tracker's 0.15 m at",
       "1.1 m/s is 0.14 s, plus a scan and a control period), no robot reacting to the person's motion could have avoided them.", ""]
hits = {}
for (s, p, q, seed), r in sorted(runs.items()):
    if r["collided"]:
        v = r.get("collision_speed_mps", 0.0)
        how = "the robot standing: walked into" if v < 0.05 and r.get("collision_kind") == "person" else f"the robot at {v:.2f} m/s"
        if r.get("collision_kind") == "person" and r.get("person_set_off_s", -1) >= 0:
            d, off = r.get("escape_deadline_s", -1), r["person_set_off_s"]
            if unavoidable(r):
                how += f"; unavoidable once they set off {r['time_s'] - off:.1f} s before (no held command escaped {REACTION_S} s after that)"
            else:
                how += f"; avoidable: a held command still escaped {r['time_s'] - d:.1f} s before, {d - off:.1f} s after they set off"
        hits.setdefault((s, p, q), []).append(f"seed {seed}: {r['collision_object']} ({r['collision_kind']}) at {r['time_s']:.1f} s, {how}")
for (s, p, q), v in sorted(hits.items()): md.append(f"- {s} / {p} / prediction {q}: " + "; ".join(v))
if not hits: md.append("- nothing")
fails = [(k, r) for k, r in sorted(runs.items()) if r["timed_out"]]
md += ["", "## Timeouts", ""] + ([f"- {s} / {p} / prediction {q} / seed {seed}: planner {r['planner_state']}, {r['final_goal_distance_m']:.2f} m from the goal, {r['recoveries']} recoveries" for (s, p, q, seed), r in fails] or ["- none"])
md += ["", "## Figures", "",
       f"`results/figures/<scenario>_<planner>_<prediction>_seed1.png`: the robot's costmap at the end and its path (legend in each figure).", "",
       "## Reproduce", "", "```", f"scripts/experiments.sh --prefix {prefix} --name {name} --seeds {seeds} --depth-decimation {decimation}", "```", "",
       f"{len(rows)} runs, {sim_time:.0f} simulated seconds in {elapsed} s of wall time, 2 runs in parallel on the shared 2-core machine",
       f"(sum of per-run wall times {cpu_wall:.0f} s: {sim_time / max(cpu_wall, 1e-9):.1f}x real time per run, under the machine's load)."]
open(os.path.join(results, f"{name}.md"), "w").write("\n".join(md) + "\n")
for s in scenarios:
    for p in planners:
        for q in predictions:
            shutil.copyfile(os.path.join(work, f"{s}_{p}_{q}_1", "run.png"), os.path.join(results, "figures", f"{s}_{p}_{q}_seed1.png"))
print("\n".join(md[10:]))
PY
