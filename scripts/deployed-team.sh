#!/usr/bin/env bash
# The deployed-team check (the current env against crowd_pose_v4): the runs that lost the most
# whole episodes on crowd_pose_v4 (ctcr_wdl_2cams at training seed 2,
# ctcr_wdl_no_agent_dynamics_2cams at seed 0) and one mappo_ctcr_2cams run, each trained again
# on the current env, beside their v4 runs and the scripted formations in both versions.
# The committed results/deployed_team compares crowd_pose_v5's runs
# (`scripts/run-training.sh NAME [--seed K] --tag v5`, the `-v5` paths and texts below) with
# v4's. The current env is now crowd_pose_v6, whose runs are tagged v6 (`--tag v6`); for a
# re-make on v6 the `-v5` paths and texts below become `-v6`. Scripted methods without a
# version fly in scripts/lost-starts.py's default (crowd-pose-v5). Writes results/deployed_team/:
# - lost_starts.md, lost_starts_1000-1039.md: scripts/lost-starts.py over the evaluation seeds
#   0..9 and 40 seeds no evaluation uses (every policy flies in the env it was trained in);
# - safety.md: scripts/safety-table.py over each run's own evaluation (closest approach per
#   episode, share of steps within 0.5 m);
# - README.md naming what made them.
# Usage: [ACTIVEPOSE_BIN=path] scripts/deployed-team.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/lib/activepose-bin.sh
export ACTIVEPOSE_BIN="$bin"
out=results/deployed_team
mkdir -p "$out"
pairs=(ctcr_wdl_2cams-seed2 ctcr_wdl_no_agent_dynamics_2cams mappo_ctcr_2cams)
runs=()
for id in "${pairs[@]}"; do
  for run in "results/train/$id" "results/train/$id-v5"; do
    [ -d "$run/checkpoint" ] || { echo "no $run/checkpoint: train it first (see the header)" >&2; exit 2; }
    runs+=("$run")
  done
done
scripted=(rule-based:2:crowd-pose-v4 rule-based:2:crowd-pose-v5 fixed:2:crowd-pose-v4 fixed:2:crowd-pose-v5)
python3 scripts/lost-starts.py "${runs[@]}" "${scripted[@]}" > "$out/lost_starts.md"
python3 scripts/lost-starts.py "${runs[@]}" "${scripted[@]}" --seeds 1000-1039 > "$out/lost_starts_1000-1039.md"
{
  echo "# Safety of each run's own evaluation"
  echo
  echo "Blank, 2 cameras, 1..6 people, 10 episodes each from seed 0, in the env each run trained on (crowd_pose_v4 without action masking, crowd_pose_v5 with it), by \`scripts/safety-table.py RUN/eval\`: per method, the mean over episodes of each episode's closest camera-to-person approach, the smallest, and the share of steps with a camera within 0.5 m of a person."
  for run in "${runs[@]}"; do
    echo
    echo "## \`$run\`"
    echo
    python3 scripts/safety-table.py "$run/eval"
  done
} > "$out/safety.md"
# The 0/1 "reconstructed" value (EnvConfig::observe_reconstructed), measured at one seed
# against the same seed without it: learning curves in blocks of 100 iterations.
flagged=results/train/ctcr_wdl_2cams_reconstructed-seed2-v5
[ -d "$flagged/checkpoint" ] || { echo "no $flagged/checkpoint: train it first (configs/train/ctcr_wdl_2cams_reconstructed.toml)" >&2; exit 2; }
python3 scripts/compare-curves.py --block 100 "without=results/train/ctcr_wdl_2cams-seed2-v5" "with=$flagged" > "$out/reconstructed_curves.md"
python3 - "$out" "${runs[@]}" <<'PY'
import json, re, sys
out, runs = sys.argv[1], sys.argv[2:]

def summary_line(path):
    """The rows of the first table of a lost-starts file (one per run: its summary)."""
    lines = open(path).read().split("\n\n")
    table = next(block for block in lines if block.startswith("| run | env |"))
    return table.splitlines()[2:]


import csv, math
scripted = {"Fixed", "Rule-based", "Random", "Oracle"}


def env_of(run):
    """The env a run trained in (its summary.json; runs before versions were named: v4)."""
    return json.load(open(f"{run}/summary.json")).get("env", "crowd_pose_v4")


def evaluation(run):
    """The learned method's evaluation: mean over crowd sizes of the per-size MPJPE and success
    rate means (as run-training.sh reports them), and its episodes never reconstructed."""
    summary = [r for r in csv.DictReader(open(f"{run}/eval/summary.csv")) if r["method"] not in scripted]
    episodes = [r for r in csv.DictReader(open(f"{run}/eval/episodes.csv")) if r["method"] not in scripted]
    mean = lambda key: sum(float(r[key]) for r in summary) / len(summary)
    never = sum(float(r["lost_joint_ratio"]) >= 1.0 for r in episodes)
    return mean("mpjpe_mm_mean"), mean("success_rate_mean"), never, len(episodes)

import importlib.util
spec = importlib.util.spec_from_file_location("safety", "scripts/safety-table.py")
safety_module = importlib.util.module_from_spec(spec)
spec.loader.exec_module(safety_module)
safety = []
for run in runs:
    env = env_of(run)
    for method, (mean, smallest, share) in safety_module.sweep_safety(f"{run}/eval").items():
        if method not in scripted:
            safety.append(f"| `{run}` | {env} | {mean:.2f} | {smallest:.2f} | {100 * share:.1f} % |")
def run_row(run):
    s = json.load(open(f"{run}/summary.json"))
    mpjpe, success, never, count = evaluation(run)
    return f"| `{run}` | {env_of(run)} | {s['seed']} | {s['env_steps']:,} | {s['total_train_time_s'] / 60:.1f} | {mpjpe:.1f} | {success:.3f} | {never} of {count} |"


flag_rows = [run_row(r) for r in ("results/train/ctcr_wdl_2cams-seed2-v5", "results/train/ctcr_wdl_2cams_reconstructed-seed2-v5")]
lost = summary_line(f"{out}/lost_starts.md")
held_out = summary_line(f"{out}/lost_starts_1000-1039.md")
text = f"""# What a deployed team can do: crowd_pose_v5 against crowd_pose_v4

Made by `scripts/deployed-team.sh`. On crowd_pose_v4 seven of nine 2-camera runs with WDL heads
lost whole episodes from starts where at most one camera saw the target, and parked at the
edge of the box (results/wdl_ablation/lost_starts.md). crowd_pose_v5 keeps a camera's own box of
a person the team did not reconstruct in its observation and turns a camera that alone sees
the target to centre its box; it also masks every move into a safe distance, in training and
evaluation. The two v4 runs that lost the most and one CTCR-alone run were trained again on v5
from the same configs and seeds.

Each run's own evaluation (`RUN/eval`: Blank, 2 cameras, 1..6 people, 10 episodes each from
seed 0, greedy actions, in the env it was trained on): MPJPE and success rate are the means over
crowd sizes of each size's mean, as the run's README gives them (MPJPE over the episodes with a
reconstruction, success over all, a lost episode counting as failure); "never reconstructed"
counts the episodes in which no joint of the target was ever triangulated. Training times are
as the machine's sharing left them.

| run | env | training seed | env steps | training time (min) | MPJPE (mm) | success (200 mm) | episodes never reconstructed |
|---|---|---:|---:|---:|---:|---:|---:|
{chr(10).join(run_row(r) for r in runs)}

## Lost episodes, evaluation seeds 0..9 ([lost_starts.md](lost_starts.md))

Blank, 2 cameras, one person, 500 steps, each policy in the env it was trained on; an episode is
lost when no step reconstructs a joint of the target.

| run | env | lost episodes (seeds) | lost with at most one camera seeing the target at the start | lost episodes ending parked | recovered from at most one camera at the start |
|---|---|---|---:|---:|---:|
{chr(10).join(lost)}

## Lost episodes, 40 seeds no evaluation uses, 1000..1039 ([lost_starts_1000-1039.md](lost_starts_1000-1039.md))

| run | env | lost episodes (seeds) | lost with at most one camera seeing the target at the start | lost episodes ending parked | recovered from at most one camera at the start |
|---|---|---|---:|---:|---:|
{chr(10).join(held_out)}

## The 0/1 "reconstructed" value ([reconstructed_curves.md](reconstructed_curves.md))

Whether a 0/1 value per person slot saying "the team triangulated this person"
(`observe_reconstructed = true`, `configs/train/ctcr_wdl_2cams_reconstructed.toml`) helps the
policy tell a person it knows nothing of in 3D from one at the area's centre: one run at
training seed 2 against `ctcr_wdl_2cams-seed2-v5` (the same config and seed without it).

| run | env | training seed | env steps | training time (min) | MPJPE (mm) | success (200 mm) | episodes never reconstructed |
|---|---|---:|---:|---:|---:|---:|---:|
{chr(10).join(flag_rows)}

Learning curves (training episodes, sampled actions), means over blocks of 100 iterations, by
`scripts/compare-curves.py --block 100`:

{open(f"{out}/reconstructed_curves.md").read().strip()}

## Safety of the learned policies ([safety.md](safety.md): every method of each run's evaluation)

With action masking no camera moves inside the safe distance (0.8 m of a person, 0.9 m of a
camera); what remains is people walking into a hovering camera. Each run's own evaluation
(Blank, 2 cameras, 1..6 people, 10 episodes each from seed 0).

| run | env | mean closest approach (m) | smallest (m) | steps within 0.5 m |
|---|---|---:|---:|---:|
{chr(10).join(safety)}
"""
open(f"{out}/README.md", "w").write(text)
PY
echo "wrote $out"
