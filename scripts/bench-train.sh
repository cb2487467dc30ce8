#!/usr/bin/env bash
# Measures the trainer against the PyTorch reference of the same network
# (scripts/torch_minibatch.py) in alternating rounds on this machine, then whole
# training iterations, and writes the "## Trainer" section of docs/benchmarks.md.
#
# Usage: PYTHON=/path/to/venv/bin/python scripts/bench-train.sh [ROUNDS]
#   PYTHON            a Python with torch and numpy (python -m venv v && v/bin/pip install torch numpy)
#   TORCH_REFERENCE   the reference script (default scripts/torch_minibatch.py)
#   ROUNDS            alternating rounds of reference and `activepose bench train` (default 3)
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-3}"
python="${PYTHON:-python3}"
reference="${TORCH_REFERENCE:-scripts/torch_minibatch.py}"
cargo build --release --locked -p activepose-cli
bin="${CARGO_TARGET_DIR:-target}/release/activepose"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

for round in $(seq 1 "$rounds"); do
  echo "round $round: reference" >&2
  "$python" "$reference" --threads 2 > "$work/torch-$round.txt"
  echo "round $round: activepose bench train" >&2
  "$bin" bench train --json --threads 2 --iterations 0 > "$work/ours-$round.json"
done
echo "end to end" >&2
"$bin" bench train --json --threads 2 --steps 5 --iterations 5 > "$work/end-to-end.json"

section="$(python3 - "$work" "$rounds" <<'EOF'
import json, re, statistics, sys
work, rounds = sys.argv[1], int(sys.argv[2])
rows, torch_ms, ours_ms, torch_us, ours_us = [], [], [], [], []
for r in range(1, rounds + 1):
    text = open(f"{work}/torch-{r}.txt").read()
    t_ms = float(re.search(r"minibatch_step_ms median=([0-9.]+)", text).group(1))
    t_us = float(re.search(r"inference_5_agents_us median=([0-9.]+)", text).group(1))
    ours = json.load(open(f"{work}/ours-{r}.json"))
    torch_ms.append(t_ms); ours_ms.append(ours["minibatch_step_ms"])
    torch_us.append(t_us); ours_us.append(ours["inference_5_agents_us"])
    rows.append(f"| {r} | {t_ms:.2f} | {ours['minibatch_step_ms']:.2f} | {t_ms / ours['minibatch_step_ms']:.2f} | {t_us:.0f} | {ours['inference_5_agents_us']:.0f} |")
e2e = json.load(open(f"{work}/end-to-end.json"))
med = statistics.median
print("| round | PyTorch minibatch step (ms) | activepose (ms) | speed ratio (PyTorch / activepose) | PyTorch 5-agent step (us) | activepose (us) |")
print("|---:|---:|---:|---:|---:|---:|")
print("\n".join(rows))
print(f"| median | {med(torch_ms):.2f} | {med(ours_ms):.2f} | **{med(torch_ms) / med(ours_ms):.2f}** | {med(torch_us):.0f} | {med(ours_us):.0f} |")
print()
print(f"Parameters: {ours['parameters']} (the reference has 512 more: PyTorch's LSTM keeps two bias vectors, this network one).")
print()
print(f"End to end (`activepose bench train --steps 5 --iterations 5`: 3 cameras, CTCR, WDL, the paper's batch of 28 x 25 steps, 16 passes of 14-sequence minibatches, 2 threads): "
      f"**{e2e['end_to_end_env_steps_per_s']:.0f} env steps/s**, a projected **{e2e['projected_minutes_700k']:.1f} minutes** for 700k env steps.")
EOF
)"

out=docs/benchmarks.md
# This section replaces the old "## Trainer" section; the sections before and after it stay.
before="" after=""
if [ -f "$out" ]; then
  before="$(awk '/^## Trainer$/ {exit} {print}' "$out")"
  after="$(awk 'seen && /^## / {keep=1} keep {print} /^## Trainer$/ {seen=1}' "$out")"
fi
{
  if [ -n "$before" ]; then echo "$before"; echo; fi
  echo "## Trainer"
  echo
  echo "Made by \`scripts/bench-train.sh $rounds\` on $(date -u +%Y-%m-%d), on $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores:"
  echo "$rounds alternating rounds of the PyTorch reference (\`scripts/torch_minibatch.py --threads 2\`, $("$python" -c 'import torch; print("torch", torch.__version__)'))"
  echo "and \`activepose bench train --threads 2\` (burn 0.22.1, flex backend), each the median of 30 minibatch steps"
  echo "(forward, backward, global-norm clipping, Adam) of 14 x 25 samples after 5 warm-ups, and of 500 policy steps for 5 agents."
  echo
  echo "$section"
  if [ -n "$after" ]; then echo; echo "$after"; fi
} > "$out.partial"
mv "$out.partial" "$out"
echo "wrote $out"
