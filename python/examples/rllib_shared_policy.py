"""Train one camera policy shared by the whole team with Ray RLlib's PPO, sampling with
several env runners through RLlib's `ParallelPettingZooEnv` wrapper.

On one machine (a local Ray cluster is started):

    python python/examples/rllib_shared_policy.py --env-runners 2 --iterations 5

On a Ray cluster (`ray start --head` on one machine, `ray start --address HEAD:6379` on the
others, `pip install ./python` on every one), from any machine of the cluster:

    python python/examples/rllib_shared_policy.py --address auto --env-runners 16 --iterations 200

Needs `pip install -r python/requirements-rllib.txt` (ray[rllib], torch) besides the package.
"""

from __future__ import annotations

import argparse
import math


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--address", help="a running Ray cluster ('auto' or ray://HOST:10001); default: start a local one")
    parser.add_argument("--env-runners", type=int, default=2, help="env-runner processes sampling in parallel")
    parser.add_argument("--iterations", type=int, default=5, help="PPO iterations")
    parser.add_argument("--cams", type=int, default=3)
    parser.add_argument("--humans", type=int, default=6)
    parser.add_argument("--scene", default="blank")
    parser.add_argument("--reward", default="ctcr", choices=["ctcr", "team", "shaped", "team_and_shaped"])
    parser.add_argument("--max-episode-steps", type=int, default=500)
    parser.add_argument("--action-masking", action="store_true", help="the env enforces the safety mask")
    parser.add_argument("--train-batch-size", type=int, default=4000, help="agent steps per PPO batch")
    parser.add_argument("--minibatch-size", type=int, default=500)
    parser.add_argument("--epochs", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--checkpoint", help="save the trained algorithm here at the end")
    args = parser.parse_args()

    from activepose.rllib import train

    env_config = {
        "scene": args.scene,
        "cams": args.cams,
        "humans": args.humans,
        "reward": args.reward,
        "max_episode_steps": args.max_episode_steps,
        "action_masking": args.action_masking,
    }
    results = train(
        iterations=args.iterations,
        num_env_runners=args.env_runners,
        env_config=env_config,
        address=args.address,
        seed=args.seed,
        checkpoint_dir=args.checkpoint,
        train_batch_size=args.train_batch_size,
        minibatch_size=args.minibatch_size,
        num_epochs=args.epochs,
    )
    for r in results:
        ret = r.get("env_runners", {}).get("episode_return_mean", math.nan)
        print(
            f"iteration {int(r['training_iteration']):4d}  env steps {int(r['num_env_steps_sampled_lifetime']):8d}  "
            f"episode return (all cameras) {ret:9.3f}"
        )


if __name__ == "__main__":
    main()
