#!/usr/bin/env bash
# A profile of the trainer's minibatch step by phase: `perf record` (DWARF call graphs) over
# `activepose bench train --iterations 0`, then each CPU sample of the step attributed to one
# phase (the innermost frame of its stack that names a phase decides, so the shares add up to
# 100 %) and, separately, to the kind of work its innermost function does.
#
# Usage: scripts/profile-train.sh [BINARY]
#   BINARY  an `activepose` release binary (default: this checkout's, built first); a binary of
#           an older version works too (burn's autodiff step is named as well)
# Needs `perf` (linux-tools) and permission to profile (kernel.perf_event_paranoid <= 2).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ge 1 ]; then
  bin="$1"
else
  cargo build --release --locked -p activepose-cli
  bin="${CARGO_TARGET_DIR:-target}/release/activepose"
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
perf record -q -F 499 --call-graph dwarf,65528 -o "$work/perf.data" \
  "$bin" bench train --json --threads 2 --iterations 0 > "$work/bench.json" 2> /dev/null
perf script -i "$work/perf.data" 2> /dev/null > "$work/stacks.txt"
python3 - "$work/stacks.txt" "$work/bench.json" <<'PY'
import json, re, sys
stacks = open(sys.argv[1]).read().split("\n\n")
bench = json.load(open(sys.argv[2]))
# (phase, patterns), innermost first: both the hand-written step (net_kernel) and burn's
# autodiff step (model, loss, burn_autodiff) are named.
phases = [
    ("LSTM forward", [r"lstm_kernel::forward"]),
    ("LSTM backward", [r"lstm_kernel::backward", r"LstmBackward"]),
    ("MDN NLLs with their gradients (5 heads)", [r"mdn_kernel::"]),
    ("PPO's terms with their gradients", [r"net_kernel::ppo::", r"loss::ppo_loss"]),
    ("WDL heads backward", [r"wdl_backward"]),
    # burn's backward pass runs under `backward_impl` and the autodiff server's steps; the
    # forward pass's autodiff operations (`burn_autodiff::ops::tensor`) are no marker.
    ("rest of the backward pass (actor, critic, target MDN, LSTM input, encoder)",
     [r"net_kernel::Forward::backward", r"dense::mlp_backward", r"autodiff::backward_impl",
      r"AutodiffServer::execute_steps", r"AutodiffClient>::backward", r"ops::backward::"]),
    ("rest of the forward pass (encoder, target MDN, actor, critic, WDL heads)",
     [r"net_kernel::Forward::run", r"net_kernel::Forward::policy", r"wdl_forward", r"dense::mlp_forward",
      r"dense::dense_forward", r"net_kernel::loss_and_gradients", r"model::PolicyNet::forward",
      r"model::WdlHeads::forward", r"loss::minibatch_loss"]),
    ("gradients summed, clipped, Adam", [r"adam::Adam::step", r"adam::Constants"]),
    ("minibatch split, parameters read", [r"Minibatch::sequences_range", r"kernel_parts", r"learner::fork"]),
    ("rest of the step (the threads' hand-off, loss sums)", [r"Network>::step", r"learner::run_parts"]),
]
kinds = [
    ("matrix products (gemm kernels and packing; since 2026-12-25 `products`, under pulp)",
     [r"gemm", r"pack_generic", r"pulp::", r"train::products::"]),
    ("allocation, zeroing, page faults, freeing", [r"^mi_", r"^_mi_", r"^__mi", r"malloc", r"FlexTensor::empty",
                                                   r"clear_page", r"page_fault", r"memset", r"init_pages"]),
    ("one thread waiting for the other (rayon's sleep and spin, yields)",
     [r"rayon_core::sleep", r"wait_until", r"sched_yield", r"futex", r"__schedule", r"finish_task_switch"]),
    ("memory copies", [r"memmove", r"memcpy"]),
    ("exp, tanh, log (libm)", [r"expf", r"expm1", r"tanh", r"logf", r"^__exp", r"^__log"]),
]


def frames_of(stack):
    """The stack's frames, innermost first. perf prints a physical frame before the functions
    inlined into it at that address (innermost of those first), so each such group is
    reordered: the inlined functions, then the one they were inlined into."""
    raw = [re.sub(r"^\s*[0-9a-f]+\s+", "", line).strip() for line in stack.strip().split("\n")[1:]]
    frames, group = [], []
    for frame in raw:
        if frame.endswith("(inlined)") and group:
            group.append(frame)
        else:
            frames.extend(group[1:] + group[:1])
            group = [frame]
    frames.extend(group[1:] + group[:1])
    return frames


def first_match(frames, table):
    for frame in frames:
        for i, (_, patterns) in enumerate(table):
            if any(re.search(p, frame) for p in patterns):
                return i
    return None


in_step, counts, kind_counts = 0, [0] * len(phases), [0] * (len(kinds) + 1)
for stack in stacks:
    frames = frames_of(stack)
    # Acting (the bench's 5-agent inference) and setup are no part of the step.
    if not frames or any(re.search(r"Network>::act|bench::synthetic|PolicyNet::new", f) for f in frames):
        continue
    phase = first_match(frames, phases)
    if phase is None:
        continue
    in_step += 1
    counts[phase] += 1
    # The kind of work: what the frames below the innermost function of this project do.
    # (`products` counts as a library here: it is what the first kind names.)
    ours = next((j for j, f in enumerate(frames) if f.startswith("activepose")
                 and not re.search(r"train::products::", f)), len(frames))
    kind = first_match(frames[:ours], kinds)
    kind_counts[len(kinds) if kind is None else kind] += 1
print(f"Minibatch step (median of {bench['minibatch_steps_timed']}): {bench['minibatch_step_ms']:.1f} ms; "
      f"{in_step} CPU samples of the step (499 Hz, both threads).")
print()
print("| phase | share of the step's CPU samples |")
print("|---|---:|")
for (name, _), c in zip(phases, counts):
    print(f"| {name} | {100 * c / max(in_step, 1):.1f} % |")
print()
print("| kind of work (what runs below this project's innermost function) | share |")
print("|---|---:|")
rest = ("this project's own loops (bias, ReLU, gates, losses, Adam) and the rest", [])
for (name, _), c in zip(kinds + [rest], kind_counts):
    print(f"| {name} | {100 * c / max(in_step, 1):.1f} % |")
PY
