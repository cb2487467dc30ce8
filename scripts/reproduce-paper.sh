#!/usr/bin/env bash
# The paper's results from trained policies, one command: trains every run of RUNS that is not
# finished (a finished run is only published again, an interrupted one resumes from its last
# checkpoint: scripts/run-training.sh), tunes the rule-based formation on the tuning seeds
# (scripts/tune-rule-based.sh, once per env version), then evaluates Table 1 (results/table1/): every method
# on the same evaluation seeds, the learned ones over their training seeds, with
# scripts/table1.py's bootstrap intervals and the learning curves over seeds.
#
# It then evaluates, each into results/SECTION/: Figure 4 (figure4), the per-scene tables
# (scenes), the WDL ablation (wdl_ablation), the authors' protocol (authors_protocol: the
# cameras aimed at the ground truth in training and evaluation), RANSAC (ransac), the safety and robustness
# table (robustness) and the large-teams comparison of exact and sampled CTCR at 8 cameras
# (large_teams), and refreshes results/README.md and docs/paper-comparison.md.
#
# Usage: [ACTIVEPOSE_BIN=path] scripts/reproduce-paper.sh [--skip-training] [--sections LIST]
#        [--tag T]
#   --skip-training: evaluate what is already in results/train/ (runs not there are left out
#   of the tables, and the tables say which).
#   --sections LIST: only these evaluations, comma-separated (default: table1, figure4,
#   scenes, wdl_ablation, authors_protocol, ransac, robustness, large_teams).
#   --tag T: the runs of another env version, trained and read as results/train/NAME[-seedK]-T
#   (`scripts/run-training.sh --tag T`), and every sweep run in crowd_pose_T (`--tag v6`: the
#   re-make on crowd_pose_v6). Without it, the untagged runs and crowd_pose_v4, which they were
#   made on. Its sections are written to results/SECTION-T (results/wdl_ablation-v6) until the
#   re-make is whole.
# About 25-45 minutes per 700k-step run on 2 cores (results/train/*/README.md gives each
# run's time); the evaluations take about 20 minutes in all.
set -euo pipefail
cd "$(dirname "$0")/.."
invocation="scripts/reproduce-paper.sh${*:+ $*}"
usage="usage: scripts/reproduce-paper.sh [--skip-training] [--sections table1,figure4,scenes,wdl_ablation,authors_protocol,ransac,robustness,large_teams] [--tag T]"
ALL_SECTIONS="table1,figure4,scenes,wdl_ablation,authors_protocol,ransac,robustness,large_teams"
skip_training=false sections="$ALL_SECTIONS" tag=""
while [ $# -gt 0 ]; do
  case "$1" in
    --skip-training) skip_training=true; shift ;;
    --sections) sections="${2:?$usage}"; shift 2 ;;
    --tag) tag="${2:?$usage}"; shift 2 ;;
    *) echo "$usage" >&2; exit 2 ;;
  esac
done
for section in ${sections//,/ }; do
  [[ ",$ALL_SECTIONS," == *",$section,"* ]] || { echo "--sections: unknown section $section ($usage)" >&2; exit 2; }
done

# Table 1's learned methods: legend name, config, training seeds. Seed 0 is each config's own
# (results/train/NAME), seeds 1 and 2 results/train/NAME-seedK. The shaped terms alone (no
# term for accuracy) are one seed's record of why AirCapRL needs the team reward beside them.
TABLE1=(
  "MAPPO|mappo_3cams|0 1 2"
  "AirCapRL-style|aircaprl_3cams|0 1 2"
  "Shaped terms alone|shaped_3cams|0"
  "MAPPO+CTCR|mappo_ctcr_3cams|0 1 2"
  "Ours (CTCR+WDL)|ctcr_wdl_3cams|0 1 2"
)
OURS="Ours (CTCR+WDL)"
# Ours for the other team sizes (one model per size, seed 0), for Figure 4 and the scenes.
TEAM_RUNS=(ctcr_wdl_2cams ctcr_wdl_4cams ctcr_wdl_5cams)
# The WDL ablation at 2 cameras (with ctcr_wdl_2cams: every loss), over three training seeds
# (method name|config|seeds), then ours trained with RANSAC triangulation (seed 0).
ABLATION=(
  "CTCR without WDL|mappo_ctcr_2cams|0 1 2"
  "CTCR + WDL without agent dynamics|ctcr_wdl_no_agent_dynamics_2cams|0 1 2"
  "CTCR + WDL without human prediction|ctcr_wdl_no_human_prediction_2cams|0 1 2"
  "CTCR + WDL (ours)|ctcr_wdl_2cams|0 1 2"
)
# The authors' protocol (every camera aimed at the target's true centre, in training and
# evaluation, as their code does): the pair that decides the WDL claim at 2 cameras, and
# Table 1's ours at 3 (method name|config|seeds).
AUTHORS_PROTOCOL=(
  "CTCR without WDL aimed at the truth|mappo_ctcr_2cams_gt_aim|0 1 2"
  "CTCR + WDL (ours) aimed at the truth|ctcr_wdl_2cams_gt_aim|0 1 2"
)
AUTHORS_PROTOCOL_3CAMS=("$OURS aimed at the truth|ctcr_wdl_3cams_gt_aim|0 1 2")
RANSAC_RUN=ctcr_wdl_ransac_3cams
# Large teams: ours at 8 cameras trained on exact CTCR and on the stratified estimator at its
# 16-camera budget (legend name|config|training seeds; 300k env steps each).
LARGE_TEAMS=(
  "Ours (exact CTCR)|ctcr_wdl_8cams_exact|0 1 2"
  "Ours (stratified CTCR)|ctcr_wdl_8cams_stratified|0 1 2"
)

# With PlaneSweepPose's training (the CLI's planesweep feature): scripts/train-planesweep.sh
# runs this same binary.
features=planesweep
source scripts/lib/activepose-bin.sh  # ACTIVEPOSE_BIN, or this checkout's release build
# The runs and sweeps below use the same binary.
export ACTIVEPOSE_BIN="$bin"

entry_name() { echo "${1%%|*}"; }
entry_config() { local rest="${1#*|}"; echo "${rest%%|*}"; }
entry_seeds() { echo "${1##*|}"; }
tag_args=() tag_suffix=""
if [ -n "$tag" ]; then tag_args=(--tag "$tag") tag_suffix="-$tag"; fi
run_dir() { # CONFIG [SEED] -> results/train/ folder of that run (seed 0 when not given)
  if [ "${2:-0}" = 0 ]; then echo "results/train/$1$tag_suffix"; else echo "results/train/$1-seed$2$tag_suffix"; fi
}
train_seed() { # CONFIG SEED -> scripts/run-training.sh (seed 0 is the config's own)
  if [ "$2" = 0 ]; then
    scripts/run-training.sh "$1" "${tag_args[@]}"
  else
    scripts/run-training.sh "$1" --seed "$2" "${tag_args[@]}"
  fi
}
train_entries() { # ENTRY... -> every seed of each entry, entry by entry
  local entry config seed
  for entry in "$@"; do
    config="$(entry_config "$entry")"
    for seed in $(entry_seeds "$entry"); do train_seed "$config" "$seed"; done
  done
}

if ! $skip_training; then
  for seed in 0 1 2; do
    for entry in "${TABLE1[@]}"; do
      config="$(entry_config "$entry")"
      [[ " $(entry_seeds "$entry") " == *" $seed "* ]] || continue
      train_seed "$config" "$seed"
    done
  done
  for config in "${TEAM_RUNS[@]}"; do train_seed "$config" 0; done
  train_entries "${ABLATION[@]}"
  train_entries "${AUTHORS_PROTOCOL[@]}" "${AUTHORS_PROTOCOL_3CAMS[@]}"
  train_seed "$RANSAC_RUN" 0
  train_entries "${LARGE_TEAMS[@]}"
  scripts/train-planesweep.sh
fi
# PlaneSweepPose, the learned fixed-camera baseline (trained in Blank: results/planesweep), in
# the per-scene tables once its model is there.
PLANESWEEP_MODEL=results/planesweep/model.json
planesweep_methods=()
if [ -f "$PLANESWEEP_MODEL" ]; then
  planesweep_methods=("{ fixed_planesweep = { model = \"$PLANESWEEP_MODEL\" } }")
fi
# The evaluation protocol of the sweeps (all but the per-scene tables): 10 episodes of 500 steps
# from evaluation seed 0 (the seeds of each run's own evaluation; tuning used 1000..).
# Every committed result and policy was made on crowd_pose_v4: the sweeps replay it (the
# results issue re-makes them all once on crowd_pose_v6).
env_version="crowd_pose_${tag:-v4}"
PROTOCOL="env_version = \"$env_version\""$'\nepisodes = 10\nsteps = 500\nseed = 0'
machine="$(lscpu 2>/dev/null | sed -n 's/^Model name: *//p' | head -1), $(nproc) logical cores"
run_eval() { # CONFIG OUT -> activepose eval, its wall time and machine in OUT/wall_time.txt
  local start=$SECONDS
  "$bin" eval --config "$1" --out "$2" --quiet > /dev/null
  echo "$((SECONDS - start)) s on $machine" > "$2/wall_time.txt"
}
finished() { # RUN_DIR -> whether it holds a finished run's final policy; a run trained in
  # another env version than the sweeps run in stops the script (its folder or tag is wrong)
  [ -f "$1/checkpoint/model.bpk" ] || return 1
  local code=0
  python3 - "$1/summary.json" "$env_version" <<'PY' || code=$?
import json, sys
summary = json.load(open(sys.argv[1]))
# Runs made before versions were recorded were made on crowd_pose_v4.
env = summary.get("env", "crowd_pose_v4")
if env != sys.argv[2]:
    print(f"{sys.argv[1]}: trained on {env}, but the sweeps run in {sys.argv[2]}", file=sys.stderr)
    sys.exit(3)
sys.exit(0 if summary["finished"] else 1)
PY
  case "$code" in
    0) return 0 ;;
    1) return 1 ;;
    *) exit 2 ;;
  esac
}

# The tuned formation of the env version the sweeps run in (tuned once, on tuning seeds).
tuned_choice="results/baselines/tuned_rule_based$tag_suffix/choice.toml"
[ -f "$tuned_choice" ] || scripts/tune-rule-based.sh "${tag_args[@]}"
tuned="$(python3 -c 'import sys, tomllib; print(tomllib.load(open(sys.argv[1], "rb"))["method"])' "$tuned_choice")"

# Table 1's methods: the scripted ones and every finished learned policy.
methods=('"fixed"' '"rule_based"' "$tuned")
ours_seeds=()
curve_args=()
missing=()
for entry in "${TABLE1[@]}"; do
  name="$(entry_name "$entry")" config="$(entry_config "$entry")" runs=()
  for seed in $(entry_seeds "$entry"); do
    dir="$(run_dir "$config" "$seed")"
    if finished "$dir"; then
      methods+=("{ learned = { name = \"$name seed $seed\", checkpoint = \"$dir/checkpoint\" } }")
      if [ "$name" = "$OURS" ]; then ours_seeds+=("${methods[-1]}"); fi
      runs+=("$dir")
    else
      missing+=("$name seed $seed ($dir)")
    fi
  done
  if [ ${#runs[@]} -gt 0 ]; then
    curve_args+=(--method "$name=$(IFS=,; echo "${runs[*]}")")
  fi
done

# Table 1's sweep, on evaluation seeds 0..9 of every people count (the seeds of each run's own
# evaluation; tuning used 1000..).
section_table1() {
out=results/table1$tag_suffix
sweep "$out" "# Table 1 (written by scripts/reproduce-paper.sh): Blank, 3 cameras, 1..6 people, 10
# episodes of 500 steps each from seed 0; learned policies act greedily." "${methods[@]}" <<TOML
scenes = ["blank"]
cameras = [3]
humans = [1, 2, 3, 4, 5, 6]
$PROTOCOL
TOML
python3 scripts/table1.py "$out/eval" "$OURS" > /dev/null
# The same sweep at equal safety: obstacle-collision avoidance on for every method (the paper's
# OCA settings), so flying closer cannot buy accuracy with near misses.
{ cat "$out/eval.toml"; echo; echo "[motion.oca]"; } > "$out/eval_oca.toml"
run_eval "$out/eval_oca.toml" "$out/eval_oca"
python3 scripts/table1.py "$out/eval_oca" "$OURS" > /dev/null
if [ ${#curve_args[@]} -gt 0 ]; then
  "$bin" curves "${curve_args[@]}" --out "$out" --figure learning_curves > /dev/null
fi
{
  echo "# Table 1: 3 cameras, Blank, mean over 1..6 people"
  echo
  echo "Made by \`$invocation\`: \`activepose eval --config $out/eval.toml --out $out/eval\`,"
  echo "then \`scripts/table1.py $out/eval \"$OURS\"\` and \`activepose curves\` over the runs' metrics."
  echo "Each learned policy is the final checkpoint of its run in \`results/train/\` (700k env steps"
  echo "unless its README says otherwise); the tuned formation is \`$tuned_choice\`."
  echo
  cat "$out/eval/table1.md"
  echo
  echo "## At equal safety: obstacle-collision avoidance on for every method"
  echo
  echo "\`activepose eval --config $out/eval_oca.toml --out $out/eval_oca\` (the sweep above with"
  echo "\`[motion.oca]\` at its defaults: people within 1.5 m horizontally push a camera away and up while"
  echo "it flies below 1.5 times anyone's highest joint; cameras within 0.9 m push each other apart)."
  echo
  cat "$out/eval_oca/table1.md"
  echo
  echo "Safety (mean over episodes of each episode's closest camera-to-person approach, and the share"
  echo "of steps with a camera within 0.5 m of someone), without and with avoidance:"
  echo
  python3 scripts/safety-table.py "$out/eval" "$out/eval_oca"
  echo
  echo "How each method flies (histograms over every camera and step of the sweep above):"
  echo "[camera-to-target distance](eval/behaviour_camera_target_distance_m.png),"
  echo "[pitch](eval/behaviour_pitch_deg.png), [min-camera angle](eval/behaviour_min_camera_angle_deg.png),"
  echo "[closest camera-to-person approach](eval/behaviour_min_camera_human_distance_m.png)."
  echo
  if [ ${#missing[@]} -gt 0 ]; then
    echo "Not yet trained, so not in the table (a method with one seed has no spread over seeds, and"
    echo "its interval resamples episodes only):"
    echo
    for m in "${missing[@]}"; do echo "- $m"; done
    echo
  fi
  echo "![Learning curves over seeds](learning_curves.png)"
} > "$out/README.md"
echo "wrote $out/README.md"
}

# Ours on every team size: one model per size where its run is finished ("one model per
# size", as the paper trains them), and the 3-camera model flying every size (its observation
# is padded to 8 cameras, so one network serves them all).
per_team=() ours_sizes=()
for cameras in 2 3 4 5; do
  dir="$(run_dir "ctcr_wdl_${cameras}cams")"
  if finished "$dir"; then
    per_team+=("{ cameras = $cameras, checkpoint = \"$dir/checkpoint\" }")
    ours_sizes+=("$cameras")
  fi
done
ours_methods=()
if [ ${#per_team[@]} -gt 0 ]; then
  ours_methods+=("{ learned_per_team = { name = \"$OURS\", checkpoints = [$(IFS=,; echo "${per_team[*]}")] } }")
fi
if finished "$(run_dir ctcr_wdl_3cams)"; then
  ours_methods+=("{ learned = { name = \"Ours (3-camera model)\", checkpoint = \"$(run_dir ctcr_wdl_3cams)/checkpoint\" } }")
fi
sweep() { # OUT HEADER METHODS... -> OUT/eval.toml (the sweep's settings come on stdin), then
  # activepose eval of it into OUT/eval
  local dir="$1" header="$2"
  shift 2
  mkdir -p "$dir"
  {
    echo "$header"
    echo "methods = ["
    for m in "$@"; do echo "  $m,"; done
    echo "]"
    cat
  } > "$dir/eval.toml"
  run_eval "$dir/eval.toml" "$dir/eval"
}
sweep_readme() { # OUT TITLE TEXT -> OUT/README.md around the sweep's summary
  {
    echo "# $2"
    echo
    echo "Made by \`$invocation\`: \`activepose eval --config $1/eval.toml --out $1/eval\`."
    echo "$3"
    echo "Ours is the final policy of each size's run in \`results/train/ctcr_wdl_<n>cams$tag_suffix\` (seed 0,"
    echo "700k env steps unless its README says otherwise); sizes trained so far: ${ours_sizes[*]:-none}."
    echo "\"Ours (3-camera model)\" is \`$(run_dir ctcr_wdl_3cams)\` flying every size."
    echo
    cat "$1/eval/summary.md"
  } > "$1/README.md"
  echo "wrote $1/README.md"
}

# Figure 4: team size (2..5 cameras) and crowd size (1..6 people), Blank.
section_figure4() {
out=results/figure4$tag_suffix
sweep "$out" "# Figure 4 (written by scripts/reproduce-paper.sh): Blank, 2..5 cameras, 1..6 people, 10
# episodes of 500 steps each from seed 0; learned policies act greedily." \
  '"fixed"' '"fixed_ransac"' '"rule_based"' "$tuned" "${ours_methods[@]}" <<TOML
scenes = ["blank"]
cameras = [2, 3, 4, 5]
humans = [1, 2, 3, 4, 5, 6]
$PROTOCOL
TOML
# Each team size's table, with the 95 % interval of every method's difference to ours.
per_size=""
for cameras in 2 3 4 5; do
  if python3 scripts/table1.py "$out/eval" "$OURS" --cameras "$cameras" > /dev/null; then
    per_size+=" [$cameras cameras](eval/table1_${cameras}cams.md)"
  fi
done
sweep_readme "$out" "Figure 4: accuracy against team size and crowd size" \
  "The figure: [figure4_blank.png](eval/figure4_blank.png) (each point pooled over the other axis). Each team size, mean over 1..6 people, with the 95 % bootstrap interval of each method's difference to ours (\`scripts/table1.py eval \"$OURS\" --cameras N\`):$per_size."
}

# The paper's per-scene tables: the three scenes the policy never saw (it trained in Blank
# only) beside Blank, 6 people, 3..5 cameras, and Figure 7.
section_scenes() {
out=results/scenes$tag_suffix
sweep "$out" "# Per-scene tables (written by scripts/reproduce-paper.sh): four scenes, 3..5 cameras, 6 people,
# 20 episodes of 500 steps each from seed 0 (the fixed-camera sweep's seeds); learned policies
# trained in Blank only, acting greedily." \
  '"fixed"' '"fixed_ransac"' '"fixed_ransac_ts"' "${planesweep_methods[@]}" '"rule_based"' "$tuned" "${ours_methods[@]}" <<'TOML'
scenes = ["blank", "school_gym", "urban_street", "wilderness"]
cameras = [3, 4, 5]
humans = [6]
episodes = 20
steps = 500
seed = 0
TOML
sweep_readme "$out" "Scenes the policy never saw" \
  "Figure 7: [figure7_scenes.png](eval/figure7_scenes.png). The larger fixed topologies (6..24 passive cameras) against these 5 active ones: [topologies.md](topologies.md)."
python3 scripts/topologies-table.py results/baselines/topologies/summary.csv "$out/eval/summary.csv" > "$out/topologies.md"
}

# The WDL ablation: 2 cameras, each scene (Blank, where the runs trained, and the three unseen
# ones), 1..6 people.
section_wdl_ablation() {
out=results/wdl_ablation$tag_suffix
ablation_methods=()
ablation_runs=()
ablation_dirs=()
ablation_missing=()
for entry in "${ABLATION[@]}"; do
  for seed in $(entry_seeds "$entry"); do
    dir="$(run_dir "$(entry_config "$entry")" "$seed")"
    if finished "$dir"; then
      # "<name> seed K": scripts/table1.py pools a method's seeds.
      ablation_methods+=("{ learned = { name = \"$(entry_name "$entry") seed $seed\", checkpoint = \"$dir/checkpoint\" } }")
      ablation_runs+=("\`${dir#results/train/}\`")
      ablation_dirs+=("$dir")
    else
      ablation_missing+=("\`${dir#results/train/}\`")
    fi
  done
done
mkdir -p "$out"
if [ ${#ablation_methods[@]} -gt 0 ]; then
  sweep "$out" "# The WDL ablation (written by scripts/reproduce-paper.sh): 2 cameras, four scenes, 1..6 people,
# 10 episodes of 500 steps each from seed 0; policies trained in Blank, acting greedily." \
    '"rule_based"' "$tuned" "${ablation_methods[@]}" <<TOML
scenes = ["blank", "school_gym", "urban_street", "wilderness"]
cameras = [2]
humans = [1, 2, 3, 4, 5, 6]
$PROTOCOL
TOML
  ablation_scenes=(blank school_gym urban_street wilderness)
  for scene in "${ablation_scenes[@]}"; do
    python3 scripts/table1.py "$out/eval" "CTCR + WDL (ours)" --scene "$scene" > /dev/null
  done
  python3 scripts/lost-starts.py "${ablation_dirs[@]}" > "$out/lost_starts.md"
  python3 scripts/lost-starts.py "${ablation_dirs[@]}" --seeds 1000-1039 > "$out/lost_starts_1000-1039.md"
  {
    echo "# The WDL ablation: 2 cameras, four scenes, 1..6 people"
    echo
    echo "Made by \`$invocation\`: \`activepose eval --config $out/eval.toml --out $out/eval\`,"
    echo "then \`scripts/table1.py $out/eval \"CTCR + WDL (ours)\" --scene SCENE\` for each scene."
    echo "Each learned method is the final policy of each of its finished runs (trained in Blank): ${ablation_runs[*]}."
    if [ ${#ablation_missing[@]} -gt 0 ]; then
      echo "Not trained yet, so not in the tables: ${ablation_missing[*]}."
    fi
    echo "A method's value is the mean over its training seeds (the tables' \`seeds\` column); with one seed the intervals are over evaluation episodes only, with more over seeds and episodes (scripts/table1.py)."
    echo "The tuned formation is \`$tuned_choice\` (tuned on tuning seeds in $env_version)."
    echo "Figure 7 of the ablation: [figure7_scenes.png](eval/figure7_scenes.png)."
    echo "The starts the WDL variants never recover from, and what their cameras saw there: [lost_starts.md](lost_starts.md), on the evaluation seeds, and [lost_starts_1000-1039.md](lost_starts_1000-1039.md), on 40 seeds no evaluation uses (\`scripts/lost-starts.py\`)."
    for scene in "${ablation_scenes[@]}"; do
      echo
      echo "## $scene"
      echo
      cat "$out/eval/table1_$scene.md"
    done
    echo
    echo "## Every setting"
    echo
    cat "$out/eval/summary.md"
  } > "$out/README.md"
else
  echo "# The WDL ablation: no 2-camera run is trained yet (scripts/reproduce-paper.sh trains them)." > "$out/README.md"
fi
echo "wrote $out/README.md"
}

# The authors' protocol: the cameras aimed at the target's true centre of the previous step in
# training and evaluation, every method alike (the formations too). At 2 cameras the WDL pair
# in the four scenes, 1..6 people; at 3 cameras Table 1's ours against the formations, Blank.
section_authors_protocol() {
out=results/authors_protocol$tag_suffix
mkdir -p "$out"
local pair_methods=() pair_dirs=() three_methods=() three_dirs=() missing_runs=() entry seed dir
for entry in "${AUTHORS_PROTOCOL[@]}" "${AUTHORS_PROTOCOL_3CAMS[@]}"; do
  for seed in $(entry_seeds "$entry"); do
    dir="$(run_dir "$(entry_config "$entry")" "$seed")"
    if ! finished "$dir"; then
      missing_runs+=("\`${dir#results/train/}\`")
      continue
    fi
    # "<name> seed K": scripts/table1.py pools a method's seeds.
    local method="{ learned = { name = \"$(entry_name "$entry") seed $seed\", checkpoint = \"$dir/checkpoint\" } }"
    if [[ "$(entry_config "$entry")" == *_2cams_* ]]; then
      pair_methods+=("$method") pair_dirs+=("$dir")
    else
      three_methods+=("$method") three_dirs+=("$dir")
    fi
  done
done
local ours_pair="$(entry_name "${AUTHORS_PROTOCOL[1]}")" ours_three="$(entry_name "${AUTHORS_PROTOCOL_3CAMS[0]}")"
local scenes=(blank school_gym urban_street wilderness)
if [ ${#pair_methods[@]} -gt 0 ]; then
  sweep "$out/pair" "# The authors' protocol, 2 cameras (written by scripts/reproduce-paper.sh): every camera aimed at
# the target's true centre, four scenes, 1..6 people, 10 episodes of 500 steps each from seed 0;
# policies trained in Blank under the same aiming, acting greedily." \
    '"rule_based"' "$tuned" "${pair_methods[@]}" <<TOML
aim = "ground_truth"
scenes = ["blank", "school_gym", "urban_street", "wilderness"]
cameras = [2]
humans = [1, 2, 3, 4, 5, 6]
$PROTOCOL
TOML
  for scene in "${scenes[@]}"; do
    python3 scripts/table1.py "$out/pair/eval" "$ours_pair" --scene "$scene" > /dev/null
  done
  python3 scripts/lost-starts.py "${pair_dirs[@]}" > "$out/pair/lost_starts.md"
  python3 scripts/lost-starts.py "${pair_dirs[@]}" --seeds 1000-1039 > "$out/pair/lost_starts_1000-1039.md"
fi
if [ ${#three_methods[@]} -gt 0 ]; then
  sweep "$out/three" "# The authors' protocol, 3 cameras (written by scripts/reproduce-paper.sh): every camera aimed at
# the target's true centre, Blank, 1..6 people, 10 episodes of 500 steps each from seed 0;
# policies trained under the same aiming, acting greedily." \
    '"fixed"' '"rule_based"' "$tuned" "${three_methods[@]}" <<TOML
aim = "ground_truth"
scenes = ["blank"]
cameras = [3]
humans = [1, 2, 3, 4, 5, 6]
$PROTOCOL
TOML
  python3 scripts/table1.py "$out/three/eval" "$ours_three" > /dev/null
  python3 scripts/lost-starts.py "${three_dirs[@]}" > "$out/three/lost_starts.md"
  python3 scripts/lost-starts.py "${three_dirs[@]}" --seeds 1000-1039 > "$out/three/lost_starts_1000-1039.md"
fi
{
  echo "# The authors' protocol: cameras aimed at the ground truth"
  echo
  echo "Made by \`$invocation\`. The authors' code turns every camera to the target's true centre of"
  echo "the previous step, in training and in evaluation (\`aim = \"ground_truth\"\`), which no deployed"
  echo "team can do; here every method, the formations included, flies with that aiming, and each learned"
  echo "policy was trained with it (\`configs/train/*_gt_aim.toml\`). The deployed team's results, where"
  echo "each camera aims at what the team itself knows, are in \`results/wdl_ablation$tag_suffix\` and"
  echo "\`results/table1$tag_suffix\`. A learned method's value is the mean over its training seeds; its"
  echo "interval resamples seeds and evaluation episodes (scripts/table1.py). The tuned formation is"
  echo "\`$tuned_choice\` (its distance and height tuned on tuning seeds in $env_version with the"
  echo "deployed team's aiming; flown here, like every method, aimed at the truth)."
  if [ ${#missing_runs[@]} -gt 0 ]; then
    echo
    echo "Not trained yet, so not in the tables: ${missing_runs[*]}."
  fi
  if [ ${#pair_methods[@]} -gt 0 ]; then
    echo
    echo "## The WDL pair, 2 cameras"
    echo
    echo "\`activepose eval --config $out/pair/eval.toml --out $out/pair/eval\`, then"
    echo "\`scripts/table1.py $out/pair/eval \"$ours_pair\" --scene SCENE\` for each scene."
    echo "The starts each run never recovers from: [pair/lost_starts.md](pair/lost_starts.md), on the evaluation"
    echo "seeds, and [pair/lost_starts_1000-1039.md](pair/lost_starts_1000-1039.md), on 40 seeds no evaluation uses."
    for scene in "${scenes[@]}"; do
      echo
      echo "### $scene"
      echo
      cat "$out/pair/eval/table1_$scene.md"
    done
  fi
  if [ ${#three_methods[@]} -gt 0 ]; then
    echo
    echo "## Table 1's ours against the formations, 3 cameras, Blank"
    echo
    echo "\`activepose eval --config $out/three/eval.toml --out $out/three/eval\`, then"
    echo "\`scripts/table1.py $out/three/eval \"$ours_three\"\`. The starts each run never recovers"
    echo "from: [three/lost_starts.md](three/lost_starts.md) and [three/lost_starts_1000-1039.md](three/lost_starts_1000-1039.md)."
    echo
    cat "$out/three/eval/table1.md"
  fi
} > "$out/README.md"
echo "wrote $out/README.md"
}

# Ours trained with RANSAC triangulation against ours trained with the DLT (every seed), and
# the DLT-trained policy flown with RANSAC (is it the training or the triangulation?), Blank,
# 3 cameras, 1..6 people.
section_ransac() {
out=results/ransac$tag_suffix
mkdir -p "$out"
if finished "$(run_dir "$RANSAC_RUN")"; then
  sweep "$out" "# RANSAC (written by scripts/reproduce-paper.sh): Blank, 3 cameras, 1..6 people, 10 episodes of
# 500 steps each from seed 0; learned policies act greedily." \
    '"fixed_ransac"' "${ours_seeds[@]}" \
    "{ learned = { name = \"Ours flown with RANSAC\", checkpoint = \"$(run_dir ctcr_wdl_3cams)/checkpoint\", ransac = true } }" \
    "{ learned = { name = \"Ours trained with RANSAC\", checkpoint = \"$(run_dir "$RANSAC_RUN")/checkpoint\", ransac = true } }" <<TOML
scenes = ["blank"]
cameras = [3]
humans = [1, 2, 3, 4, 5, 6]
$PROTOCOL
TOML
  python3 scripts/table1.py "$out/eval" "$OURS" > /dev/null
  {
    echo "# Ours trained with RANSAC triangulation: 3 cameras, Blank, mean over 1..6 people"
    echo
    echo "Made by \`$invocation\`: \`activepose eval --config $out/eval.toml --out $out/eval\`, then"
    echo "\`scripts/table1.py $out/eval \"$OURS\"\`. The paper makes this comparison at 5 cameras (46.7 against"
    echo "35.0 mm); here it is made at 3, where ours has three training seeds to compare with."
    echo
    cat "$out/eval/table1.md"
  } > "$out/README.md"
else
  echo "# RANSAC: \`$(run_dir "$RANSAC_RUN")\` is not trained yet (scripts/reproduce-paper.sh trains it)." > "$out/README.md"
fi
echo "wrote $out/README.md"
}

# The safety and robustness table: the formations and ours (every trained seed) under each of
# the paper's settings, Blank, 3 cameras, 1..6 people, Table 1's seeds.
section_robustness() {
out=results/robustness$tag_suffix
settings=()
for setting in plain ema noise ema_noise oca action_masking; do
  case "$setting" in
    plain) extra="" ;;
    ema) extra=$'[motion]\nema_eta = 0.5' ;;
    noise) extra=$'[motion]\nnoise_range = [0.8, 1.2]' ;;
    ema_noise) extra=$'[motion]\nema_eta = 0.5\nnoise_range = [0.8, 1.2]' ;;
    oca) extra=$'[motion.oca]' ;;
    action_masking) extra="action_masking = true" ;;
  esac
  # A top-level key must come before the first table.
  if [ "$setting" = action_masking ]; then top="$extra" tables=""; else top="" tables="$extra"; fi
  sweep "$out/$setting" "# Robustness, setting $setting (written by scripts/reproduce-paper.sh): Blank, 3 cameras,
# 1..6 people, 10 episodes of 500 steps each from seed 0; learned policies act greedily." \
    '"rule_based"' "$tuned" "${ours_seeds[@]}" <<TOML
scenes = ["blank"]
cameras = [3]
humans = [1, 2, 3, 4, 5, 6]
$PROTOCOL
$top
$tables
TOML
  settings+=("$setting=$out/$setting/eval")
done
{
  echo "# Safety and robustness: 3 cameras, Blank, mean over 1..6 people"
  echo
  echo "Made by \`$invocation\`: one \`activepose eval\` sweep per setting"
  echo "(\`$out/<setting>/eval.toml\`), then \`scripts/robustness-table.py\`. Settings: plain moves; EMA"
  echo "smoothing of the moves (eta 0.5, the paper's delay); moves scaled by U[0.8, 1.2) (the paper's"
  echo "action noise); both; obstacle-collision avoidance (\`[motion.oca]\` at the paper's values); action"
  echo "masking (the env rests every choice that would come within 0.8 m of a person, 0.9 m of a camera or"
  echo "leave the box). Ours is every trained seed of \`results/train/ctcr_wdl_3cams*$tag_suffix\`, pooled."
  echo
  python3 scripts/robustness-table.py "${settings[@]}"
  echo
  echo "The closest camera-to-person approach per step, per setting:"
  for setting in "${settings[@]}"; do
    name="${setting%%=*}"
    echo "[$name]($name/eval/behaviour_min_camera_human_distance_m.png)"
  done
} > "$out/README.md"
echo "wrote $out/README.md"
}

# Large teams: does ours trained on sampled CTCR (the stratified estimator at the budget it
# is given at 16 cameras) fly as well as ours trained on the exact value? Both at 8 cameras,
# against the scripted formations and the 8- and 16-camera fixed topologies, Blank, 1..6
# people. A learned policy flies only its own team size (8 cameras: the ring and octagon8).
section_large_teams() {
out=results/large_teams$tag_suffix
mkdir -p "$out"
local large_methods=() large_runs=() curves=() compare=() name config dir seed runs methods_done=0
for entry in "${LARGE_TEAMS[@]}"; do
  name="$(entry_name "$entry")" config="$(entry_config "$entry")" runs=()
  for seed in $(entry_seeds "$entry"); do
    dir="$(run_dir "$config" "$seed")"
    if finished "$dir"; then
      # "<name> seed K": scripts/table1.py pools a method's seeds.
      large_methods+=("{ learned_per_team = { name = \"$name seed $seed\", checkpoints = [{ cameras = 8, checkpoint = \"$dir/checkpoint\" }] } }")
      large_runs+=("$dir")
      runs+=("$dir")
      compare+=("${dir#results/train/}=$dir")
    fi
  done
  if [ ${#runs[@]} -gt 0 ]; then
    curves+=(--method "$name=$(IFS=,; echo "${runs[*]}")")
    methods_done=$((methods_done + 1))
  fi
done
if [ "$methods_done" -lt 2 ]; then
  echo "# Large teams: a finished run of each 8-camera config is needed first (scripts/run-training.sh ctcr_wdl_8cams_exact, ctcr_wdl_8cams_stratified)." > "$out/README.md"
  echo "wrote $out/README.md"
  return
fi
sweep "$out" "# Large teams (written by scripts/reproduce-paper.sh): Blank, 8 cameras on the ring and the
# 8- and 16-camera fixed topologies, 1..6 people, 10 episodes of 500 steps each from seed 0;
# learned policies act greedily." \
  '"fixed"' '"fixed_ransac"' '"rule_based"' "$tuned" "${large_methods[@]}" <<TOML
scenes = ["blank"]
cameras = [8]
topologies = ["octagon8", "double_octagon16", "two_octagons16", "high_outer_ring16"]
humans = [1, 2, 3, 4, 5, 6]
$PROTOCOL
TOML
local ours_large="$(entry_name "${LARGE_TEAMS[0]}"), 8 cameras"
python3 scripts/table1.py "$out/eval" "$ours_large" --by-team > /dev/null
"$bin" curves "${curves[@]}" --out "$out" --figure learning_curves > /dev/null
{
  echo "# Large teams: exact against sampled CTCR at 8 cameras"
  echo
  echo "Made by \`scripts/reproduce-paper.sh --sections large_teams\`: \`activepose eval --config $out/eval.toml --out $out/eval\`,"
  echo "then \`scripts/table1.py $out/eval \"$ours_large\" --by-team\`, \`activepose curves\` and"
  echo "\`scripts/compare-curves.py\` over the runs' metrics."
  echo "The runs (\`${large_runs[*]}\`, the table below) are 300k env steps each, the two configs at the"
  echo "same training seeds; a learned method's value is the mean over its seeds, and its interval"
  echo "resamples seeds and evaluation episodes (with one seed, episodes only: it then says nothing"
  echo "of the spread between training seeds). \`<method>, 8 cameras\` starts on the world's"
  echo "ring of 8 (5 m from the centre, 3 m high, pitch -35 deg: octagon8's ring), \`<method>, <topology>\`"
  echo "in that topology; the learned policies fly 8 cameras only."
  echo
  cat "$out/eval/table1_by_team.md"
  echo
  echo "## The runs"
  echo
  echo "| run | env steps | iterations | training time (min) | threads | machine | last 10 iterations: MPJPE (mm), success |"
  echo "|---|---:|---:|---:|---:|---|---|"
  for dir in "${large_runs[@]}"; do
    python3 - "$dir" <<'PY'
import json, pathlib, sys
run = pathlib.Path(sys.argv[1])
s = json.loads((run / "summary.json").read_text())
row = [f"[{run.name}](../train/{run.name}/README.md)", f"{s['env_steps']:,}", str(s["iterations"]),
       f"{s['total_train_time_s'] / 60:.1f}", str(s["threads"]), s["machine"],
       f"{s['final_mpjpe_mm']:.1f}, {s['final_success_rate']:.3f}"]
print("| " + " | ".join(row) + " |")
PY
  done
  echo
  echo "## Learning curves"
  echo
  echo "![Learning curves of the two runs](learning_curves.png)"
  echo
  echo "Block means of 50 iterations (\`scripts/compare-curves.py --block 50\`):"
  echo
  python3 scripts/compare-curves.py --block 50 "${compare[@]}"
  echo
  echo "## Every setting"
  echo
  cat "$out/eval/summary.md"
} > "$out/README.md"
echo "wrote $out/README.md"
}

for section in ${sections//,/ }; do "section_$section"; done
python3 scripts/results-index.py
python3 scripts/paper-comparison.py > /dev/null
