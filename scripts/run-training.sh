#!/usr/bin/env bash
# Trains configs/train/NAME.toml into runs/ID (continuing it when it is there: the run is
# resumable, so this script can be called again after an interruption), then publishes the
# result in results/train/ID/: metrics.csv, the curves, the resolved config, the command,
# summary.json, the final checkpoint's policy (model.bpk, policy.json, config.toml) and an
# evaluation against fixed, rule-based and random cameras, with a README naming what made
# them. ID is NAME for the config's own seed (0 in every committed config) and NAME-seedK for
# `--seed K` with another K; `--tag T` appends -T (runs of another env version beside the
# committed ones: `--tag v6`).
# The evaluation is EVAL_CONFIG when given; otherwise results/train/ID/eval.toml, written here:
# the run's policy (greedy) beside fixed, rule-based and random cameras, Blank, the run's
# camera count, 1..6 people, 10 episodes each of 500 steps from seed 0 (the evaluation seeds
# of every learned method, never trained on: training seeds its environments otherwise), in
# the env version the run trained on (crowd_pose_v4 for runs made before versions were recorded).
# Usage: [ACTIVEPOSE_BIN=path] scripts/run-training.sh NAME [--seed K] [--tag T] [--eval EVAL_CONFIG]
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: scripts/run-training.sh NAME [--seed K] [--tag T] [--eval EVAL_CONFIG]"
invocation="scripts/run-training.sh $*"
name="${1:?$usage}"
shift
seed="" eval_config="" tag=""
while [ $# -gt 0 ]; do
  case "$1" in
    --seed) seed="${2:?$usage}"; shift 2 ;;
    --tag) tag="${2:?$usage}"; shift 2 ;;
    --eval) eval_config="${2:?$usage}"; shift 2 ;;
    *) echo "$usage" >&2; exit 2 ;;
  esac
done
config="configs/train/$name.toml"
[ -f "$config" ] || { echo "no $config (configs/train/ holds: $(ls configs/train | tr '\n' ' '))" >&2; exit 2; }
config_seed="$(python3 -c 'import sys, tomllib; print(tomllib.load(open(sys.argv[1], "rb")).get("seed", 0))' "$config")"
id="$name" seed_args=()
if [ -n "$seed" ]; then
  [[ "$seed" =~ ^[0-9]+$ ]] || { echo "--seed: $seed is not a non-negative integer" >&2; exit 2; }
  seed_args=(--seed "$seed")
  if [ "$seed" != "$config_seed" ]; then id="$name-seed$seed"; fi
fi
if [ -n "$tag" ]; then
  [[ "$tag" =~ ^[A-Za-z0-9_]+$ ]] || { echo "--tag: $tag is not a word of letters, digits and _" >&2; exit 2; }
  id="$id-$tag"
fi
run="runs/$id"
out="results/train/$id"
source scripts/lib/activepose-bin.sh  # ACTIVEPOSE_BIN, or this checkout's release build
resume=()
if [ -f "$run/metrics.csv" ]; then resume=(--resume); fi
# A finished run is only published again: resuming it would record a no-op invocation as the
# run's command and wall time.
finished="$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1])).get("finished", False))' "$run/summary.json" 2>/dev/null || echo False)"
if [ "$finished" = True ]; then
  echo "$run is finished: publishing it" >&2
else
  "$bin" train --config "$config" --out "$run" "${seed_args[@]}" "${resume[@]}"
fi

if [ -z "$eval_config" ]; then
  eval_config="$out/eval.toml"
  mkdir -p "$out"
  python3 - "$run/config.toml" "$id" "$out" "$eval_config" <<'PY'
import sys, tomllib
resolved, run_id, out, path = sys.argv[1:5]
env = tomllib.load(open(resolved, "rb"))["env"]
cameras = env["world"]["cameras"]
version = env.get("version", "crowd_pose_v4")
# A run trained under the authors' protocol is evaluated under it, every method alike.
aim = env["world"].get("aim", "estimate")
aim_line = 'aim = "ground_truth"\n' if aim == "ground_truth" else ""
open(path, "w").write(f"""# Written by scripts/run-training.sh: the policy of run `{run_id}` (greedy actions) against
# fixed, rule-based and random cameras on the same seeds, Blank, {cameras} cameras, 1..6 people,
# 10 episodes each, in the env the run trained on (its aiming too); episodes start in the
# paper's formation.
env_version = "{version}"
{aim_line}methods = [
  "fixed",
  "rule_based",
  "random",
  {{ learned = {{ name = "{run_id}", checkpoint = "{out}/checkpoint" }} }},
]
scenes = ["blank"]
cameras = [{cameras}]
humans = [1, 2, 3, 4, 5, 6]
episodes = 10
steps = 500
seed = 0
""")
PY
fi

mkdir -p "$out/checkpoint"
checkpoint="$run/checkpoints/$(cat "$run/checkpoints/latest")"
for f in model.bpk policy.json config.toml; do cp "$checkpoint/$f" "$out/checkpoint/$f"; done
for f in metrics.csv curves.png curves.svg config.toml command.txt summary.json; do cp "$run/$f" "$out/$f"; done
# The env the run trained in, named in summary.json (trainers before crowd_pose_v5 wrote no
# `env`; the resolved config says it: no `version` there is crowd_pose_v4).
python3 - "$out" <<'PY'
import json, sys, tomllib
out = sys.argv[1]
summary = json.load(open(f"{out}/summary.json"))
if "env" not in summary:
    version = tomllib.load(open(f"{out}/config.toml", "rb"))["env"].get("version", "crowd_pose_v4")
    summary = {"env": version, **summary}
    open(f"{out}/summary.json", "w").write(json.dumps(summary, indent=2) + "\n")
PY
mkdir -p "$out/eval"
"$bin" eval --config "$eval_config" --out "$out/eval" --quiet | tee "$out/eval/brief.txt"

python3 - "$out" "$name" "$eval_config" "$id" "$invocation" <<'PY'
import json, sys
out, name, eval_config, run_id, invocation = sys.argv[1:6]
s = json.load(open(f"{out}/summary.json"))
brief = open(f"{out}/eval/brief.txt").read().rstrip()
import tomllib
env = tomllib.load(open(f"{out}/config.toml", "rb"))["env"]
cameras = env["world"]["cameras"]
version = env.get("version", "crowd_pose_v4")
aim = env["world"].get("aim", "estimate")
masking = "on" if env.get("action_masking") else "off"
protocol = (f"{version}; cameras aim at "
            + ("the target's true centre (the authors' protocol, which a deployed team cannot follow)"
               if aim == "ground_truth" else "the team's own estimate")
            + f"; action masking {masking} in training")
import subprocess
safety = subprocess.run([sys.executable, "scripts/safety-table.py", f"{out}/eval"],
                        check=True, capture_output=True, text=True).stdout.strip()

# Per method: episodes in which the target was never reconstructed, and the metrics of the
# others (a policy can fail to find the target at all, or track it well once found).
import csv, math
rows = list(csv.DictReader(open(f"{out}/eval/episodes.csv")))
methods = list(dict.fromkeys(r["method"] for r in rows))
lines = ["| method | episodes | target never reconstructed | MPJPE of the others (mm) | success rate of the others |", "|---|---:|---:|---:|---:|"]
for m in methods:
    mine = [r for r in rows if r["method"] == m]
    never = [r for r in mine if float(r["lost_joint_ratio"]) >= 1.0]
    found = [r for r in mine if float(r["lost_joint_ratio"]) < 1.0]
    mean = lambda key: sum(float(r[key]) for r in found if math.isfinite(float(r[key]))) / max(1, sum(1 for r in found if math.isfinite(float(r[key]))))
    lines.append(f"| {m} | {len(mine)} | {len(never)} | {mean('mpjpe_mm'):.1f} | {mean('success_rate_200mm'):.3f} |")
acquisition = "\n".join(lines)

# Where the learned methods stand against the rule-based formation: the ratio of their MPJPEs
# (each the mean over the people counts of the per-count means, as the table above), against
# the paper's 0.81 for its method.
summary = list(csv.DictReader(open(f"{out}/eval/summary.csv")))
def mean_mpjpe(method):
    values = [float(r["mpjpe_mm_mean"]) for r in summary if r["method"] == method]
    return sum(values) / len(values) if values else math.nan
scripted = {"Fixed", "Rule-based", "Random", "Oracle"}
learned = [m for m in dict.fromkeys(r["method"] for r in summary) if m not in scripted]
standing = " ".join(
    f"{m}: {mean_mpjpe(m) / mean_mpjpe('Rule-based'):.2f} of the rule-based formation's MPJPE (the paper: 0.81 for its method)."
    for m in learned
)
command = open(f"{out}/command.txt").read().strip()
text = f"""# Training run `{run_id}`

Made by `{invocation}`: `{command}` (resumed as needed from its
checkpoints), then `activepose eval --config {eval_config} --out {out}/eval`.

| what | value |
|---|---|
| config | `configs/train/{name}.toml` (resolved: `config.toml`) |
| env | {protocol} |
| env steps | {s['env_steps']:,} in {s['iterations']} iterations ({'finished' if s['finished'] else 'not finished'}) |
| seed | {s['seed']} |
| training time | {s['total_train_time_s'] / 60:.1f} minutes of rollouts and updates (sum over the invocations) |
| threads | {s['threads']} |
| machine | {s['machine']} |
| trainer built from commit | {s.get('binary_commit', 'not recorded (a trainer older than the record)')} |
| last 10 iterations of training (sampled actions, formation and random starts) | MPJPE {s['final_mpjpe_mm']:.1f} mm, success rate {s['final_success_rate']:.3f} |

Files: `metrics.csv` (one row per iteration, `docs/training.md`), `curves.png` / `curves.svg`,
`checkpoint/` (the final policy: `model.bpk`, `policy.json`, `config.toml`; fly it with
`activepose simulate --policy {out}/checkpoint --cams {cameras}`), `eval/` (the evaluation's tables
and figures).

## Evaluation (`{eval_config}`: greedy actions, episodes starting in the paper's formation)

```text
{brief}
```

{standing}

Full tables: [`eval/summary.md`](eval/summary.md).

Episodes in which the target was never reconstructed (no two cameras saw it at once for the
whole episode), and the other episodes' means (from `eval/episodes.csv`):

{acquisition}

## Safety (`scripts/safety-table.py {out}/eval`)

Per method, the closest camera-to-person approach of each episode (its mean and the smallest)
and the share of steps in which a camera came within 0.5 m of a person. With action masking no
camera moves inside the safe distance; what remains is people walking into a hovering camera.

{safety}
"""
open(f"{out}/README.md", "w").write(text)

# The README's block for this run, when it has one.
readme = open("README.md").read()
start, end = f"<!-- train:{run_id}:start -->", f"<!-- train:{run_id}:end -->"
if start in readme and end in readme:
    head, rest = readme.split(start, 1)
    _, tail = rest.split(end, 1)
    block = (f"{start}\n{s['env_steps']:,} env steps, seed {s['seed']}, "
             f"{s['total_train_time_s'] / 60:.0f} minutes of training on {s['threads']} threads of {s['machine']}; "
             f"evaluated with `{eval_config}` (greedy actions, formation starts):\n\n```text\n{brief}\n```\n\n{standing}\n{end}")
    open("README.md", "w").write(head + block + tail)
PY
echo "wrote $out"
