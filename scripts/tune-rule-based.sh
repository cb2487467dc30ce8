#!/usr/bin/env bash
# The tuned rule-based formation: runs the grid of configs/eval/tune_rule_based.toml (the
# paper's formation at each distance and height, on tuning seeds no evaluation uses) into
# results/baselines/tuned_rule_based/, and writes choice.toml there: the grid point with the
# lowest MPJPE (the mean over the people counts of each count's mean) among those whose success
# rate is at least the paper formation's (MPJPE leaves lost joints out, so a formation flown so
# close that it loses the target most of the time scores well on it alone), as a
# `rule_based_at` method that evaluation configs include.
# With `--tag T` the grid runs in crowd_pose_T (the config's env_version replaced; `--tag v6`:
# tuned in crowd_pose_v6, with its aiming and action masking) into
# results/baselines/tuned_rule_based-T/; without it, in the config's crowd_pose_v4.
# Usage: [ACTIVEPOSE_BIN=path] scripts/tune-rule-based.sh [--tag T]
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: scripts/tune-rule-based.sh [--tag T]"
tag=""
while [ $# -gt 0 ]; do
  case "$1" in
    --tag) tag="${2:?$usage}"; shift 2 ;;
    *) echo "$usage" >&2; exit 2 ;;
  esac
done
source scripts/lib/activepose-bin.sh  # ACTIVEPOSE_BIN, or this checkout's release build
out=results/baselines/tuned_rule_based
config=configs/eval/tune_rule_based.toml
if [ -n "$tag" ]; then
  [[ "$tag" =~ ^[A-Za-z0-9_]+$ ]] || { echo "--tag: $tag is not a word of letters, digits and _" >&2; exit 2; }
  out="$out-$tag"
  mkdir -p "$out"
  sed "s/^env_version = .*/env_version = \"crowd_pose_$tag\"/" configs/eval/tune_rule_based.toml > "$out/tune_rule_based.toml"
  config="$out/tune_rule_based.toml"
fi
start=$SECONDS
"$bin" eval --config "$config" --out "$out" --quiet > /dev/null
python3 - "$out" "$((SECONDS - start))" "$config" <<'PY'
import csv, re, sys
out, seconds, config = sys.argv[1], int(sys.argv[2]), sys.argv[3]
rows = list(csv.DictReader(open(f"{out}/summary.csv")))
episodes = list(csv.DictReader(open(f"{out}/episodes.csv")))
grid = {}
for r in rows:
    grid.setdefault(r["method"], []).append(r)
def mean(values):
    values = list(values)
    return sum(values) / len(values)
table = []
for name, per_count in grid.items():
    radius, height = map(float, re.fullmatch(r"r([\d.]+) h([\d.]+)", name).groups())
    mine = [e for e in episodes if e["method"] == name]
    table.append({
        "radius_m": radius,
        "height_m": height,
        "mpjpe_mm": mean(float(r["mpjpe_mm_mean"]) for r in per_count),
        "success_rate": mean(float(r["success_rate_mean"]) for r in per_count),
        "closest_approach_m": mean(float(e["min_camera_human_distance_m"]) for e in mine),
    })
table.sort(key=lambda t: (t["radius_m"], t["height_m"]))
paper = next(t for t in table if t["radius_m"] == 2.5 and t["height_m"] == 2.5)
eligible = [t for t in table if t["success_rate"] >= paper["success_rate"]]
best = min(eligible, key=lambda t: t["mpjpe_mm"])
with open(f"{out}/grid.csv", "w") as f:
    w = csv.DictWriter(f, fieldnames=list(table[0]))
    w.writeheader()
    for t in table:
        w.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in t.items()})
with open(f"{out}/choice.toml", "w") as f:
    f.write(f"""# Written by scripts/tune-rule-based.sh from grid.csv ({config},
# tuning seeds 1000..1009, {seconds} s): of the grid points whose success rate is at least the
# paper formation's ({paper['success_rate']:.3f}), the one of lowest MPJPE, {best['mpjpe_mm']:.1f} mm (success {best['success_rate']:.3f}).
radius_m = {best['radius_m']}
height_m = {best['height_m']}
method = '{{ rule_based_at = {{ name = "Rule-based (tuned)", radius_m = {best['radius_m']}, height_m = {best['height_m']} }} }}'
""")
print(f"tuned rule-based formation: {best['radius_m']} m from the target, {best['height_m']} m high: "
      f"{best['mpjpe_mm']:.1f} mm, success {best['success_rate']:.3f}, closest approach {best['closest_approach_m']:.2f} m (mean over episodes) on the tuning seeds")
print(f"the paper's formation (2.5 m, 2.5 m) there: {paper['mpjpe_mm']:.1f} mm, success {paper['success_rate']:.3f}, closest approach {paper['closest_approach_m']:.2f} m")
PY
