"""A committed activepose policy against one trained with Ray RLlib's PPO, on the same episodes.

Train the RLlib policy first (python/examples/rllib_shared_policy.py saves it), then fly both,
with the rule-based formation as a reference, on the same starts (every crowd size of
`--humans`, each with the seeds of `--seeds`) and print each method's mean MPJPE, success rate
and team reward per crowd size and overall, as Markdown:

    python python/examples/rllib_shared_policy.py --env-runners 0 --iterations 50 --checkpoint runs/rllib
    python python/examples/compare_with_rllib.py --rllib runs/rllib

Needs `pip install -r python/requirements-rllib.txt` (ray[rllib], torch) besides the package.
"""

from __future__ import annotations

import argparse
import statistics

import activepose
from activepose.rllib import RLlibPolicy


def parse_range(text: str) -> list[int]:
    """`1-6` or `0,3,5` as integers."""
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(v) for v in text.split(",")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rllib", required=True, help="an RLlib algorithm checkpoint (rllib_shared_policy.py --checkpoint)")
    parser.add_argument("--learned", default="results/train/ctcr_wdl_3cams-v6/checkpoint", help="an activepose checkpoint or run folder")
    parser.add_argument("--cams", type=int, default=3)
    parser.add_argument("--humans", default="1-6", help="crowd sizes, e.g. 1-6 or 2,4")
    parser.add_argument("--seeds", default="0-4", help="episode seeds, e.g. 0-4")
    parser.add_argument("--steps", type=int, default=500, help="steps per episode")
    args = parser.parse_args()

    learned = activepose.LearnedPolicy(args.learned)
    policies = [
        ("rule-based", activepose.ScriptedPolicy("rule_based")),
        (f"activepose ({args.learned})", learned),
        (f"RLlib PPO ({args.rllib})", RLlibPolicy(args.rllib)),
    ]
    humans, seeds = parse_range(args.humans), parse_range(args.seeds)
    results: dict[str, dict[int, list[dict]]] = {name: {h: [] for h in humans} for name, _ in policies}
    for h in humans:
        env = activepose.parallel_env(
            cams=args.cams, humans=h, max_episode_steps=args.steps, version=learned.env_version, action_masking=False
        )
        for seed in seeds:
            for name, policy in policies:
                results[name][h].append(activepose.run_episode(policy, env, seed=seed))

    def mean(rows: list[dict], key: str) -> float:
        return statistics.fmean(r[key] for r in rows)

    print(f"{args.cams} cameras, Blank, {len(seeds)} episodes of {args.steps} steps per crowd size (seeds {args.seeds}):")
    print()
    print("| method | people | MPJPE (mm) | success rate | team reward |")
    print("|---|---:|---:|---:|---:|")
    for name, _ in policies:
        for h in humans:
            rows = results[name][h]
            print(f"| {name} | {h} | {mean(rows, 'mpjpe_mm'):.1f} | {mean(rows, 'success_rate'):.3f} | {mean(rows, 'team_reward_mean'):.3f} |")
        every = [r for h in humans for r in results[name][h]]
        print(f"| **{name}** | all | **{mean(every, 'mpjpe_mm'):.1f}** | **{mean(every, 'success_rate'):.3f}** | {mean(every, 'team_reward_mean'):.3f} |")


if __name__ == "__main__":
    main()
