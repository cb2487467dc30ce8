#!/usr/bin/env python3
"""The PyTorch reference for the trainer's speed.

What it times: the camera policy network of docs/paper.md ("Controller") built in PyTorch, on
the CPU with a fixed number of threads (2 by default), in two measurements:

1. one PPO + WDL minibatch step: forward pass, loss, backward pass, global gradient-norm
   clipping and an Adam step, on random data of the paper's minibatch (14 sequences of 25
   steps = 350 samples); the median over the steps after 5 warm-up steps;
2. one acting step for 5 agents (one time step each, LSTM state carried between calls, no
   gradients): the median over 500 calls after 100 warm-up calls.

Shapes (the defaults of `activepose train`: 3 cameras padded to 8 camera slots, 7 person
slots, 3 action components of 3 choices):
  observation 9 + 7 x 18 + 8 x 9 = 207; critic state (9 + 3 x 3) x 8 + 7 x 3 = 165
  encoder 207 -> 128 -> 128 -> 128 (ReLU) = z; LSTM of 128 cells = h
  target MDN on h: 128 -> 128 -> 128 -> 80 (16 components of weight, mu_x, log sigma_x,
  mu_y, log sigma_y); its output, gradient stopped, through Linear 80 -> 128 and ReLU = m
  embedding e = [z, h, m] (384); actor 384 -> 128 -> 3 x 3 logits; critic [e, state]
  (549) -> 128 -> 1
  four more WDL MDN heads, each 384 -> 128 -> 128 -> 80 (the own-camera head also reads the
  own action one-hot, 9 values): own next camera state, teammates' next states, team reward,
  pedestrians' next positions
  loss: clipped surrogate (0.3) + 0.2 x KL to the old policy + 0.1 x clipped value loss
  (clip 1000) + MDN negative log-likelihoods (target 1; own, teammates, reward 1;
  pedestrians 0.1); gradient-norm clip 50; Adam at 5e-4

How scripts/bench-train.sh uses it: it runs this script (`--threads 2`) and
`activepose bench train --threads 2 --iterations 0` in alternating rounds on the same
machine, reads the `minibatch_step_ms median=` and `inference_5_agents_us median=` lines of
this script's output, and writes both sides and their ratio (this script's milliseconds over
the project's, so above 1 means the project is faster) into docs/benchmarks.md, "Trainer".
`activepose bench train` times the same shapes (crates/train/src/bench.rs).

Output, three lines:
  parameters N
  minibatch_step_ms median=X (n=STEPS-5, threads=T)
  inference_5_agents_us median=Y

Needs torch and numpy, in a virtual environment of their own (python -m venv v &&
v/bin/pip install torch numpy; the Linux wheel brings several GB of CUDA libraries that this
CPU measurement does not use). Nothing else in the project depends on torch.

Usage: python3 scripts/torch_minibatch.py [--threads 2] [--steps 35]
"""
import argparse
import math
import statistics
import time

import numpy as np  # noqa: F401  (unused, but a missing numpy should fail here, not as torch's warning)
import torch
import torch.nn as nn
import torch.nn.functional as F

# Layout of the environment (activepose_env::observation) and of the network.
CAMERA_FEATURES, HUMAN_FEATURES, MAX_HUMANS, MAX_CAMERAS = 9, 18, 7, 8
COMPONENTS, CHOICES = 3, 3
OBS = CAMERA_FEATURES + MAX_HUMANS * HUMAN_FEATURES + MAX_CAMERAS * CAMERA_FEATURES  # 207
STATE = (CAMERA_FEATURES + COMPONENTS * CHOICES) * MAX_CAMERAS + 3 * MAX_HUMANS  # 165
HIDDEN = 128
EMBEDDING = 3 * HIDDEN
ACTIONS = COMPONENTS * CHOICES
MDN_COMPONENTS = 16
MDN_OUTPUTS = 5 * MDN_COMPONENTS  # 80
LOG_SIGMA_RANGE = (-5.0, 2.0)
LOG_2PI = math.log(2.0 * math.pi)

# The minibatch: whole sequences of one rollout fragment each.
SEQUENCES, STEPS_PER_SEQUENCE = 14, 25
SAMPLES = SEQUENCES * STEPS_PER_SEQUENCE  # 350

# Loss settings (the paper's defaults, the KL coefficient at its start).
CLIP, KL_COEFFICIENT, VALUE_COEFFICIENT, VALUE_CLIP = 0.3, 0.2, 0.1, 1000.0
WDL_COEFFICIENTS = {"own": 1.0, "peers": 1.0, "reward": 1.0, "pedestrians": 0.1}
TARGET_COEFFICIENT = 1.0
MAX_GRAD_NORM, LEARNING_RATE = 50.0, 5e-4

AGENTS = 5
WARMUP_STEPS = 5
INFERENCE_CALLS, INFERENCE_WARMUP = 600, 100


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    parser.add_argument("--steps", type=int, default=35,
                        help=f"minibatch steps, the first {WARMUP_STEPS} not counted (default 35)")
    args = parser.parse_args()
    if args.steps <= WARMUP_STEPS:
        parser.error(f"--steps must be more than the {WARMUP_STEPS} warm-up steps")
    return args


def mlp(sizes, relu_last=False):
    """Linear layers of `sizes`, ReLU between them (and after the last with `relu_last`)."""
    layers = []
    for i, (fan_in, fan_out) in enumerate(zip(sizes, sizes[1:])):
        layers.append(nn.Linear(fan_in, fan_out))
        if i < len(sizes) - 2 or relu_last:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class PolicyNet(nn.Module):
    """Encoder, LSTM, target MDN fed back detached, actor, critic and the four WDL heads."""

    def __init__(self):
        super().__init__()
        self.encoder = mlp([OBS, HIDDEN, HIDDEN, HIDDEN], relu_last=True)
        self.lstm = nn.LSTM(HIDDEN, HIDDEN, batch_first=True)
        self.target_mdn = mlp([HIDDEN, HIDDEN, HIDDEN, MDN_OUTPUTS])
        self.target_embed = nn.Linear(MDN_OUTPUTS, HIDDEN)
        self.actor = mlp([EMBEDDING, HIDDEN, ACTIONS])
        self.critic = mlp([EMBEDDING + STATE, HIDDEN, 1])
        # own (reads the own action one-hot too), peers, reward, pedestrians
        self.wdl = nn.ModuleList(
            [mlp([EMBEDDING + (ACTIONS if name == "own" else 0), HIDDEN, HIDDEN, MDN_OUTPUTS])
             for name in WDL_COEFFICIENTS]
        )

    def forward(self, obs, state, lstm_state, action_onehot):
        """obs [B, T, OBS], state [B, T, STATE], action_onehot [B * T, ACTIONS]."""
        batch, steps, _ = obs.shape
        z = self.encoder(obs)
        h, lstm_state = self.lstm(z, lstm_state)
        z = z.reshape(batch * steps, HIDDEN)
        h = h.reshape(batch * steps, HIDDEN)
        target = self.target_mdn(h)
        m = F.relu(self.target_embed(target.detach()))
        e = torch.cat([z, h, m], dim=-1)
        logits = self.actor(e)
        value = self.critic(torch.cat([e, state.reshape(batch * steps, STATE)], dim=-1)).squeeze(-1)
        own, *others = self.wdl
        wdl = [own(torch.cat([e, action_onehot], dim=-1))] + [head(e) for head in others]
        return logits, value, target, wdl, lstm_state


def mdn_nll(out, xy):
    """Mean negative log-likelihood of 2D points `xy` [N, 2] under the mixtures `out` [N, 80]."""
    parts = out.reshape(-1, MDN_COMPONENTS, 5)
    log_weight = F.log_softmax(parts[:, :, 0], dim=-1)
    mu_x, mu_y = parts[:, :, 1], parts[:, :, 3]
    log_sx = parts[:, :, 2].clamp(*LOG_SIGMA_RANGE)
    log_sy = parts[:, :, 4].clamp(*LOG_SIGMA_RANGE)
    log_px = -0.5 * ((xy[:, 0:1] - mu_x) / log_sx.exp()) ** 2 - log_sx
    log_py = -0.5 * ((xy[:, 1:2] - mu_y) / log_sy.exp()) ** 2 - log_sy
    return -torch.logsumexp(log_weight + log_px + log_py - LOG_2PI, dim=-1).mean()


def random_minibatch():
    """A fixed random minibatch with the shapes of a real one."""
    g = torch.Generator().manual_seed(1)
    obs = torch.rand(SEQUENCES, STEPS_PER_SEQUENCE, OBS, generator=g) * 2 - 1
    state = torch.rand(SEQUENCES, STEPS_PER_SEQUENCE, STATE, generator=g) * 2 - 1
    actions = torch.randint(0, CHOICES, (SAMPLES, COMPONENTS), generator=g)
    onehot = F.one_hot(actions, CHOICES).reshape(SAMPLES, ACTIONS).float()
    old_logits = torch.randn(SAMPLES, COMPONENTS, CHOICES, generator=g) * 0.1
    old_logp = F.log_softmax(old_logits, -1).gather(2, actions.unsqueeze(-1)).squeeze(-1).sum(-1)
    advantages = torch.randn(SAMPLES, generator=g)
    returns = torch.randn(SAMPLES, generator=g)
    old_values = returns + 0.1 * torch.randn(SAMPLES, generator=g)
    # own, peers, reward, target, pedestrians
    targets = {name: torch.rand(SAMPLES, 2, generator=g) * 2 - 1
               for name in ["own", "peers", "reward", "target", "pedestrians"]}
    return dict(obs=obs, state=state, actions=actions, onehot=onehot, old_logits=old_logits,
                old_logp=old_logp, advantages=advantages, returns=returns,
                old_values=old_values, targets=targets)


def loss_of(net, b, lstm_state):
    """PPO's clipped surrogate + KL penalty + clipped value loss + the WDL NLLs."""
    logits, value, target, wdl, _ = net(b["obs"], b["state"], lstm_state, b["onehot"])
    log_probs = F.log_softmax(logits.reshape(SAMPLES, COMPONENTS, CHOICES), dim=-1)
    logp = log_probs.gather(2, b["actions"].unsqueeze(-1)).squeeze(-1).sum(-1)
    ratio = (logp - b["old_logp"]).exp()
    adv = b["advantages"]
    policy = -torch.min(ratio * adv, ratio.clamp(1 - CLIP, 1 + CLIP) * adv).mean()
    old = b["old_logits"]
    kl = (F.softmax(old, -1) * (F.log_softmax(old, -1) - log_probs)).sum(-1).sum(-1).mean()
    clipped = b["old_values"] + (value - b["old_values"]).clamp(-VALUE_CLIP, VALUE_CLIP)
    value_loss = torch.max((value - b["returns"]) ** 2, (clipped - b["returns"]) ** 2).mean()
    aux = TARGET_COEFFICIENT * mdn_nll(target, b["targets"]["target"])
    for (name, coefficient), out in zip(WDL_COEFFICIENTS.items(), wdl):
        aux = aux + coefficient * mdn_nll(out, b["targets"][name])
    return policy + KL_COEFFICIENT * kl + VALUE_COEFFICIENT * value_loss + aux


def time_minibatch_steps(net, steps):
    optimiser = torch.optim.Adam(net.parameters(), lr=LEARNING_RATE)
    batch = random_minibatch()
    lstm_state = (torch.zeros(1, SEQUENCES, HIDDEN), torch.zeros(1, SEQUENCES, HIDDEN))
    seconds = []
    for _ in range(steps):
        start = time.perf_counter()
        loss = loss_of(net, batch, lstm_state)
        optimiser.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(net.parameters(), MAX_GRAD_NORM)
        optimiser.step()
        loss.item()  # waits for the step to finish
        seconds.append(time.perf_counter() - start)
    return seconds[WARMUP_STEPS:]


def time_inference(net):
    obs = torch.rand(AGENTS, 1, OBS) * 2 - 1
    state = torch.rand(AGENTS, 1, STATE) * 2 - 1
    no_action = torch.zeros(AGENTS, ACTIONS)
    lstm_state = (torch.zeros(1, AGENTS, HIDDEN), torch.zeros(1, AGENTS, HIDDEN))
    seconds = []
    with torch.inference_mode():
        for _ in range(INFERENCE_CALLS):
            start = time.perf_counter()
            logits, _, _, _, lstm_state = net(obs, state, lstm_state, no_action)
            logits.sum().item()
            seconds.append(time.perf_counter() - start)
    return seconds[INFERENCE_WARMUP:]


def main():
    args = parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    net = PolicyNet()
    steps = time_minibatch_steps(net, args.steps)
    print(f"parameters {sum(p.numel() for p in net.parameters())}")
    print(f"minibatch_step_ms median={statistics.median(steps) * 1e3:.2f} "
          f"(n={len(steps)}, threads={args.threads})")
    print(f"inference_5_agents_us median={statistics.median(time_inference(net)) * 1e6:.1f}")


if __name__ == "__main__":
    main()
