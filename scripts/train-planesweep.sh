#!/usr/bin/env bash
# Trains PlaneSweepPose's depth networks from configs/planesweep/NAME.toml (default: blank)
# into runs/planesweep-NAME (continuing a stopped run there), then publishes the model and its
# record in results/planesweep/: model.json (read by `activepose eval`'s fixed_planesweep
# method), metrics.csv, the learning curves, config.toml, summary.json and a README naming what
# made them.
# Training needs the CLI's `planesweep` feature (burn's autodiff): the build this script makes
# has it; an ACTIVEPOSE_BIN given must have been built with `--features planesweep`.
# Usage: [ACTIVEPOSE_BIN=path] scripts/train-planesweep.sh [NAME]
set -euo pipefail
cd "$(dirname "$0")/.."
name="${1:-blank}"
config="configs/planesweep/$name.toml"
[ -f "$config" ] || { echo "no $config (configs/planesweep/ holds: $(ls configs/planesweep | tr '\n' ' '))" >&2; exit 2; }
features=planesweep
source scripts/lib/activepose-bin.sh
run="runs/planesweep-$name"
out="results/planesweep"
start=$(date +%s)
"$bin" train-planesweep --config "$config" --out "$run"
wall=$(( $(date +%s) - start ))
mkdir -p "$out"
cp "$run/model.json" "$run/metrics.csv" "$run/config.toml" "$run/summary.json" "$run/curves.png" "$run/curves.svg" "$out/"
commit="$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- crates || echo '+changes')"
python3 - "$out" "$config" "$wall" "$commit" "$(nproc)" > "$out/README.md" <<'PY'
import csv, json, sys
out, config, wall, commit, cores = sys.argv[1:]
summary = json.load(open(f"{out}/summary.json"))
rows = list(csv.DictReader(open(f"{out}/metrics.csv")))
last = rows[-1]
f = lambda k, d=1: f"{float(last[k]):.{d}f}"
print(f"""# PlaneSweepPose, trained in Blank (written by scripts/train-planesweep.sh)

Made by `scripts/train-planesweep.sh` (`activepose train-planesweep --config {config}`, seed 0,
{summary['epochs']} epochs), code of commit {commit}, in {wall} s of wall time on {cores} cores.

The two depth networks of PlaneSweepPose (J. Lin and G. H. Lee, CVPR 2021; `activepose_pose::planesweep`,
`activepose_train::planesweep`) on the simulator's detector model: fixed cameras in the formations of
3, 4 and 5 cameras, 1..6 people, Blank only. {summary['training_samples']} training samples (one per
reference view of a sample step) from the training episodes' seeds; {summary['held_out_samples']} held-out
samples and {summary['held_out_steps']} held-out steps from seeds of their own. Neither touches the
evaluation seeds (0, 1, ...).

![Learning curves](curves.png)

Held out, after the last epoch (from `metrics.csv`):

| estimate | person depth error (m) | joint depth error (m) | MPJPE of the target (mm) |
|---|---:|---:|---:|
| plane sweep, the scores' peaks | {f('peak_person_m', 3)} | {f('peak_joint_m', 3)} | {f('peak_mpjpe_mm')} |
| PlaneSweepPose (the trained networks) | {f('held_out_person_m', 3)} | {f('held_out_joint_m', 3)} | {f('held_out_mpjpe_mm')} |
| DLT | - | - | {f('dlt_mpjpe_mm')} |

The MPJPE here pools the held-out steps of every team and crowd size, with no joint rejected as
implausible; the evaluation's numbers (`fixed_planesweep` in results/scenes and results/figure4)
are the ones to compare with the paper's.

Files: `model.json` (`activepose-planesweep/1`), `metrics.csv` (one row per epoch: training losses,
held-out depth errors and MPJPE beside the peaks and the DLT, wall time), `curves.png` and `.svg` (those
against epochs), `config.toml` (the resolved config), `summary.json`.""")
PY
echo "wrote $out"
python3 scripts/results-index.py
