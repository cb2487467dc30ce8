#!/usr/bin/env bash
# Runs every committed evaluation sweep of configs/eval/ into results/baselines/<name>/,
# timing each, writes results/baselines/README.md (what ran, on what machine, how long), and
# copies the main table into README.md. Usage: [ACTIVEPOSE_BIN=path] scripts/run-baselines.sh [config names...]
set -euo pipefail
shopt -s nullglob
cd "$(dirname "$0")/.."
source scripts/lib/activepose-bin.sh  # ACTIVEPOSE_BIN, or this checkout's release build
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
  names=(fixed_cameras topologies team_and_crowd)
fi
timings=results/baselines/.timings
mkdir -p results/baselines
: > "$timings.new"
for name in "${names[@]}"; do
  start=$SECONDS
  "$bin" eval --config "configs/eval/$name.toml" --out "results/baselines/$name" --quiet
  episodes=$(($(wc -l < "results/baselines/$name/episodes.csv") - 1))
  echo "$name $episodes $((SECONDS - start))" >> "$timings.new"
done
# Keep the timings of sweeps not rerun this time.
if [ -f "$timings" ]; then
  while read -r name episodes seconds; do
    grep -q "^$name " "$timings.new" || echo "$name $episodes $seconds" >> "$timings.new"
  done < "$timings"
fi
mv "$timings.new" "$timings"
{
  echo "# Baseline results"
  echo
  echo "Made by \`scripts/run-baselines.sh\`, which runs \`activepose eval --config configs/eval/NAME.toml --out results/baselines/NAME\` for each sweep below (seeds, episodes and steps are in each config; the resolved config and command are in each folder)."
  echo "Wall-clock times on $(nproc) cores ($(uname -m)):"
  echo
  echo "| sweep | episodes of 500 steps | wall time (s) | tables | figures |"
  echo "|---|---:|---:|---|---|"
  sort "$timings" | while read -r name episodes seconds; do
    figures=""
    for png in "results/baselines/$name"/*.png; do
      figure=$(basename "$png" .png)
      figures="$figures [$figure]($name/$figure.png)"
    done
    echo "| [$name](../../configs/eval/$name.toml) | $episodes | $seconds | [summary.md]($name/summary.md) |$figures |"
  done
} > results/baselines/README.md
scripts/update-readme-baselines.sh
