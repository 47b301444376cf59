#!/usr/bin/env bash
# Calibration accuracy under real imaging (issue 16, item 5): renders the paper rig's calibration
# set (24 instants, one 0.16 m marker) for each seed with each imaging setting, calibrates it with
# fusion-calibrate and compares with the truth. Settings: `ideal` and `realistic`
# (fusion-sim calibration-set --imaging), and `only:KEY` (the ideal renders plus one term of the
# realistic preset: its KEY, and for motion blur exposure_s with max_speed_mps and max_rate_dps).
# Prints one row a run (rotation deg, translation mm of T_cam_right_cam_left and of each camera
# in the reference, views rejected, the reported sigma, warnings) and the median and max a setting.
# Usage: scripts/calib-imaging.sh [--seeds "1 2 3 4 5 6"] [--settings "ideal realistic"] [--bin DIR] [--work DIR]
#   e.g. --settings "only:max_defocus_radius_px only:exposure_s only:electrons_per_gray only:vignetting
#         only:jpeg_quality only:thin_prism only:radial_r8 only:unsync_instants"
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seeds="1 2 3 4 5 6" settings="ideal realistic" bin="$root/build/bin" work="${TMPDIR:-/tmp}/fusion-calib-imaging"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seeds) seeds="$2"; shift 2 ;;
    --settings) settings="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "calib-imaging.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
mkdir -p "$work"
# The realistic preset's values, for the only:KEY settings.
"$bin/fusion-sim" calibration-set --imaging realistic --instants 4 --out "$work/preset_set" \
  --truth "$work/preset_truth" --overwrite --quiet
preset="$work/preset_truth/imaging.yaml"
value() { sed -n "s/^$1: //p" "$preset"; }
printf '%-28s %4s %9s %8s %9s %8s %9s %8s %8s %9s %s\n' setting seed pair_deg pair_mm left_deg left_mm right_deg \
  right_mm rejected sigma_deg warnings
rows="$work/rows.txt"
: > "$rows"
for setting in $settings; do
  args=()
  case "$setting" in
    ideal | realistic) args=(--imaging "$setting") ;;
    only:*)
      key="${setting#only:}"
      cfg="$work/$key.yaml"
      case "$key" in
        exposure_s) printf 'exposure_s: %s\nmax_speed_mps: %s\nmax_rate_dps: %s\n' "$(value exposure_s)" \
          "$(value max_speed_mps)" "$(value max_rate_dps)" > "$cfg" ;;
        electrons_per_gray) printf 'electrons_per_gray: %s\nmax_analog_gain: %s\n' "$(value electrons_per_gray)" \
          "$(value max_analog_gain)" > "$cfg" ;;
        unsync_instants) printf 'unsync_instants: %s\nunsync_offset_s: %s\nmax_speed_mps: %s\nmax_rate_dps: %s\n' \
          "$(value unsync_instants)" "$(value unsync_offset_s)" "$(value max_speed_mps)" \
          "$(value max_rate_dps)" > "$cfg" ;;
        *) [ -n "$(value "$key")" ] || { echo "calib-imaging.sh: no imaging key '$key'" >&2; exit 2; }
          printf '%s: %s\n' "$key" "$(value "$key")" > "$cfg" ;;
      esac
      args=(--imaging ideal --imaging-config "$cfg") ;;
    *) echo "calib-imaging.sh: unknown setting '$setting'" >&2; exit 2 ;;
  esac
  for seed in $seeds; do
    d="$work/$setting-$seed"
    "$bin/fusion-sim" calibration-set --out "$d/set" --truth "$d/truth" --seed "$seed" "${args[@]}" --overwrite --quiet
    "$bin/fusion-calibrate" --log "$d/set" --reference ref --cameras cam_left,cam_right --out "$d/calib" \
      --overwrite > "$d/calibrate.txt" 2>&1 || { echo "$setting seed $seed: fusion-calibrate failed:" \
      "$(tail -n 1 "$d/calibrate.txt")" >&2; continue; }
    "$bin/fusion-sim" calibration-error --calibration "$d/calib/calibration.yaml" --truth "$d/truth" \
      --json "$d/error.json" > /dev/null
    python3 - "$setting" "$seed" "$d" >> "$rows" <<'EOF'
import json, re, sys
setting, seed, d = sys.argv[1:]
e = json.load(open(d + "/error.json"))
text = open(d + "/calibrate.txt").read()
pair = e["pairs"][0]
rejected = sum(int(n) for n in re.findall(r"views \((\d+) rejected\)", text))
sigma = re.search(r"T_cam_right_cam_left: .*sigma rot ([0-9.]+) deg", text)
warnings = len(re.findall(r"warning", text, re.I))
print(f'{setting:28s} {seed:>4s} {pair["rotation_deg"]:9.4f} {pair["translation_mm"]:8.2f} '
      f'{e["cameras"]["cam_left"]["rotation_deg"]:9.4f} {e["cameras"]["cam_left"]["translation_mm"]:8.2f} '
      f'{e["cameras"]["cam_right"]["rotation_deg"]:9.4f} {e["cameras"]["cam_right"]["translation_mm"]:8.2f} '
      f'{rejected:8d} {sigma.group(1) if sigma else "-":>9s} {warnings}')
EOF
    tail -n 1 "$rows"
  done
done
echo
python3 - "$rows" <<'EOF'
import statistics, sys
runs = {}
for line in open(sys.argv[1]):
    f = line.split()
    runs.setdefault(f[0], []).append((float(f[2]), float(f[3])))
print(f'{"setting":28s} {"runs":>4s}  pair rotation deg (median, max)  pair translation mm (median, max)')
for s, r in runs.items():
    rot, tr = [x[0] for x in r], [x[1] for x in r]
    print(f'{s:28s} {len(r):4d}  {statistics.median(rot):8.4f} {max(rot):8.4f}'
          f'                  {statistics.median(tr):7.2f} {max(tr):7.2f}')
EOF
