"""Env steps per second from Python, against the same environment stepped in a Rust loop.

Every measurement uses uniformly random actions drawn before the clock starts, the default
`crowd_pose_v6` config (CTCR, 500-step episodes, resets included) and one scene:

- Rust env loop: one `CrowdPoseEnv` stepped by Rust code inside the extension (no Python in
  the loop): the ceiling for the single-env rows;
- raw binding: `activepose._activepose.Env.step` from a Python loop (PyO3 and numpy cost);
- PettingZoo parallel_env: `CrowdPoseParallelEnv.step(dict)`, dicts and infos included;
- Gymnasium single-agent: `CrowdPoseSingleAgentEnv.step`, the scripted teammates included;
- Rust VecEnv loop: the Rust `VecEnv` stepped by Rust code: the ceiling for the batched rows;
- VecEnv (fresh buffers) / (out= buffers): `activepose.VecEnv.step` from Python;
- Gymnasium vector env: `CrowdPoseVectorEnv.step` (one slot per camera).

Batched rows count env steps (instances x batched steps). Measurements alternate over
`--rounds` rounds and the median is reported, since shared machines drift by several per
cent. With `--cli PATH` the table also gives `activepose bench sim` (the world alone: no
observations, masks or infos) for the same team and crowd.

    python python/bench/bench_speed.py --cams 3 --humans 6 --seconds 3 --rounds 3 \\
        --instances 1,8,32 --threads 1,2 --cli target/release/activepose
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from typing import Callable

import numpy as np

import activepose
from activepose import _activepose
from activepose._config import dumps, env_config


def timed(step: Callable[[int], None], seconds: float) -> float:
    """Calls `step(i)` for about `seconds` (after a short warm-up); returns calls per second."""
    for i in range(20):
        step(i)
    calls, start = 0, time.perf_counter()
    deadline = start + seconds
    while True:
        for _ in range(50):
            step(calls)
            calls += 1
        now = time.perf_counter()
        if now >= deadline:
            return calls / (now - start)


def single_env_rows(args: argparse.Namespace, rng: np.random.Generator) -> dict[str, Callable[[], float]]:
    cams, humans, scene = args.cams, args.humans, args.scene
    config = dumps(env_config(cams, humans, "ctcr", {}))
    pool = 4096
    drawn = rng.integers(0, 3, size=(pool, cams, 3))

    def rust_loop() -> float:
        steps = max(200, int(args.seconds * 20000))
        return _activepose.bench_rust_env(scene, config, steps=steps)

    def raw_binding() -> float:
        env = _activepose.Env(scene, config, 0)
        env.reset(0)

        def step(i: int) -> None:
            result = env.step(drawn[i % pool])
            if result.terminated or result.truncated:
                env.reset()

        return timed(step, args.seconds)

    def pettingzoo() -> float:
        env = activepose.parallel_env(scene, cams, humans, seed=0)
        env.reset(seed=0)
        agents = list(env.possible_agents)
        dicts = [{a: drawn[k, i] for i, a in enumerate(agents)} for k in range(pool)]

        def step(i: int) -> None:
            env.step(dicts[i % pool])
            if not env.agents:
                env.reset()

        return timed(step, args.seconds)

    def gymnasium_single() -> float:
        env = activepose.single_agent_env(scene=scene, cams=cams, humans=humans, teammates="rule_based", seed=0)
        env.reset(seed=0)

        def step(i: int) -> None:
            _, _, terminated, truncated, _ = env.step(drawn[i % pool, 0])
            if terminated or truncated:
                env.reset()

        return timed(step, args.seconds)

    return {
        "Rust env loop": rust_loop,
        "raw binding": raw_binding,
        "PettingZoo parallel_env": pettingzoo,
        "Gymnasium single-agent (rule-based teammates)": gymnasium_single,
    }


def batched_rows(args: argparse.Namespace, rng: np.random.Generator, instances: int, threads: int) -> dict[str, Callable[[], float]]:
    cams, humans, scene = args.cams, args.humans, args.scene
    config = dumps(env_config(cams, humans, "ctcr", {}))
    pool = 256
    drawn = rng.integers(0, 3, size=(pool, instances, cams, 3))

    def rust_loop() -> float:
        steps = max(20, int(args.seconds * 20000 / instances))
        return _activepose.bench_rust_vec_env(scene, config, instances, steps=steps, threads=threads)

    def vec(reuse: bool) -> Callable[[], float]:
        def run() -> float:
            envs = activepose.VecEnv(instances, scene, cams, humans, threads=threads)
            out = envs.buffers() if reuse else None
            envs.reset(0, out=out)
            return instances * timed(lambda i: envs.step(drawn[i % pool], out=out), args.seconds)

        return run

    def gym_vector() -> float:
        envs = activepose.vector_env(num_instances=instances, scene=scene, cams=cams, humans=humans, threads=threads)
        envs.reset(seed=0)
        flat = drawn.reshape(pool, instances * cams, 3)
        return instances * timed(lambda i: envs.step(flat[i % pool]), args.seconds)

    return {
        "Rust VecEnv loop": rust_loop,
        "VecEnv (fresh buffers)": vec(False),
        "VecEnv (out= buffers)": vec(True),
        "Gymnasium vector env": gym_vector,
    }


def cli_world_rate(cli: str, cams: int, humans: int) -> float:
    """`activepose bench sim`'s world-only steps/s for the team and crowd."""
    done = subprocess.run(
        [cli, "bench", "sim", "--json", "--cameras", str(cams), "--humans", str(humans)],
        check=True, capture_output=True, text=True,
    )
    return float(json.loads(done.stdout)["table"][str(cams)][str(humans)])


def cpu_model() -> str:
    """The processor's model name (Linux), or the machine type."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.machine()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", default="blank")
    parser.add_argument("--cams", type=int, default=3)
    parser.add_argument("--humans", type=int, default=6)
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement and round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--instances", default="1,8,32", help="batch sizes of the batched rows")
    parser.add_argument("--threads", default="1,2", help="thread counts of the batched rows")
    parser.add_argument("--cli", help="an activepose binary: adds `activepose bench sim` (world only)")
    args = parser.parse_args()
    rng = np.random.default_rng(0)

    # (label, instances, threads) -> (measurement, the Rust loop it is compared with)
    Key = tuple[str, int, int]
    plan: dict[Key, tuple[Callable[[], float], Key | None]] = {}
    for label, fn in single_env_rows(args, rng).items():
        plan[(label, 1, 1)] = (fn, None if label.startswith("Rust") else ("Rust env loop", 1, 1))
    for n in (int(x) for x in args.instances.split(",")):
        for t in (int(x) for x in args.threads.split(",")):
            for label, fn in batched_rows(args, rng, n, t).items():
                plan[(label, n, t)] = (fn, None if label.startswith("Rust") else ("Rust VecEnv loop", n, t))
    if args.cli:
        cli = args.cli
        plan[("activepose bench sim (world only)", 1, 1)] = (lambda: cli_world_rate(cli, args.cams, args.humans), None)
    samples: dict[tuple[str, int, int], list[float]] = {k: [] for k in plan}
    for _ in range(args.rounds):
        for key, (fn, _) in plan.items():
            samples[key].append(fn())

    median = {k: statistics.median(v) for k, v in samples.items()}
    print(f"activepose {activepose.__version__}, scene {args.scene}, {args.cams} cameras, {args.humans} people, "
          f"CTCR, random actions; median of {args.rounds} rounds of {args.seconds:g} s; "
          f"Python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} logical cores, "
          f"{cpu_model()}")
    print()
    print("| measurement | instances | threads | env steps/s | vs Rust loop |")
    print("|---|---:|---:|---:|---:|")
    for (label, n, t), rate in median.items():
        reference = plan[(label, n, t)][1]
        ratio = "" if reference is None else f"{rate / median[reference]:.2f}"
        print(f"| {label} | {n} | {t} | {rate:,.0f} | {ratio} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
