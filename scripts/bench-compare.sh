#!/usr/bin/env bash
# Compares the simulator's speed at a base revision with the working tree, on this machine.
#
# Usage: scripts/bench-compare.sh BASE_REV [ROUNDS]
#        NEW_RUSTFLAGS="-C target-cpu=native" scripts/bench-compare.sh HEAD
#
# NEW_RUSTFLAGS, when set, builds the working tree with those flags (in a target directory
# of its own), e.g. to see what a CPU-specific build gains and whether it changes results.
#
# Builds BASE_REV in a temporary git worktree (its own target directory, kept between runs
# under ${CARGO_TARGET_DIR:-target}-base) and the working tree, then
# - runs `activepose bench sim --cameras 5 --humans 7 --json` ROUNDS times (default 5),
#   alternating the two binaries so that both see the same machine load, and prints each
#   one's median env steps/s and their ratio (the world alone: since crowd_pose_v5 the world
#   also makes every person's estimate, which the env made before);
# - times whole env steps the same way (`activepose simulate`, random moves, each binary's
#   default env);
# - when valgrind is installed, counts the instructions per env step of one fixed
#   `activepose simulate` run (blank, 5 cameras, 7 people, random moves, 2 x 500 steps,
#   seed 1) with callgrind: a measure that shared or throttled CPUs do not blur;
# - checks that both binaries record the same episodes, byte for byte (a speed-up that
#   changes results shows up here).
set -euo pipefail
cd "$(dirname "$0")/.."
base_rev=${1:?usage: scripts/bench-compare.sh BASE_REV [ROUNDS]}
rounds=${2:-5}
target=${CARGO_TARGET_DIR:-$PWD/target}
base_target="$target-base"
work=$(mktemp -d)
trap 'git worktree remove --force "$work/base" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT

git worktree add --detach "$work/base" "$base_rev" >/dev/null
(cd "$work/base" && CARGO_TARGET_DIR="$base_target" cargo build --release --locked -q -p activepose-cli)
if [ -n "${NEW_RUSTFLAGS:-}" ]; then
  new_target="$target-flags"
  CARGO_TARGET_DIR="$new_target" RUSTFLAGS="$NEW_RUSTFLAGS" cargo build --release --locked -q -p activepose-cli
  echo "working tree built with RUSTFLAGS=\"$NEW_RUSTFLAGS\""
else
  new_target="$target"
  cargo build --release --locked -q -p activepose-cli
fi
base="$base_target/release/activepose"
new="$new_target/release/activepose"

# compare TITLE MEASURE: runs `MEASURE BINARY` (prints env steps/s) ROUNDS times per binary,
# alternating so that both see the same machine load, and prints each median and their ratio.
compare() {
  local title="$1" measure="$2" base_runs=() new_runs=()
  for _ in $(seq "$rounds"); do
    base_runs+=("$("$measure" "$base")")
    new_runs+=("$("$measure" "$new")")
  done
  python3 - "${base_runs[*]}" "${new_runs[*]}" "$base_rev" "$title" <<'EOF'
import statistics, sys
base = [float(x) for x in sys.argv[1].split()]
new = [float(x) for x in sys.argv[2].split()]
b, n = statistics.median(base), statistics.median(new)
print(f"{sys.argv[4]}, median of {len(base)} alternating runs:")
print(f"  {sys.argv[3]}: {b:.0f} env steps/s   (runs: {', '.join(f'{x:.0f}' for x in base)})")
print(f"  working tree: {n:.0f} env steps/s   (runs: {', '.join(f'{x:.0f}' for x in new)})")
print(f"  ratio: {n / b:.3f}")
EOF
}

steps_per_s() {
  "$1" bench sim --cameras 5 --humans 7 --min-time-ms 2000 --json |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["env_steps_per_s"])'
}
compare "bench sim, 5 cameras, 7 people, one thread" steps_per_s

# Whole env steps (world, observations, masks, rewards; what training, evaluation and Python
# run), each binary's default env: `simulate` of 4 x 500 steps, timed.
env_steps_per_s() {
  local start end
  start=$(date +%s.%N)
  "$1" simulate --scene blank --cams 5 --humans 7 --policy random --episodes 4 --steps 500 --seed 2 --json >/dev/null
  end=$(date +%s.%N)
  python3 -c "print(2000 / ($end - $start))"
}
compare "simulate (whole env steps, random moves, 5 cameras, 7 people, 4 x 500 steps)" env_steps_per_s

simulate=(simulate --scene blank --cams 5 --humans 7 --policy random --episodes 2 --steps 500 --seed 1 --json)
if command -v valgrind >/dev/null; then
  for which in base new; do
    bin=${!which}
    # valgrind does not know every instruction (AVX-512 among them): then say so and go on.
    if valgrind --tool=callgrind --callgrind-out-file="$work/$which.cg" "$bin" "${simulate[@]}" \
      >/dev/null 2>"$work/$which.err"; then
      grep -o "Collected : [0-9]*" "$work/$which.err" |
        awk -v w="$which" '{printf "  %s: %.0f instructions per env step (callgrind, startup included)\n", w, $3 / 1000}'
    else
      echo "  $which: valgrind could not run this binary"
    fi
  done
fi

same=yes
# Both binaries run under one name and write to one path, so that the command each recording
# names is the same: then the recordings and printed results must match byte for byte.
mkdir -p "$work/bin"
for scene in blank school_gym urban_street wilderness; do
  for cams in 3 5 8; do
    args=(simulate --scene "$scene" --cams "$cams" --humans 7 --policy random --episodes 1 --steps 150 --seed 5 --json)
    for which in base new; do
      ln -sf "${!which}" "$work/bin/activepose"
      "$work/bin/activepose" "${args[@]}" --record "$work/recording.json" >"$work/$which.out"
      mv "$work/recording.json" "$work/$which.json"
    done
    if ! cmp -s "$work/base.json" "$work/new.json" || ! cmp -s "$work/base.out" "$work/new.out"; then
      echo "  episodes differ: $scene, $cams cameras"
      same=no
    fi
  done
done
echo "  same episodes (4 scenes x 3 team sizes, 150 steps): $same"
