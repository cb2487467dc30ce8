"""Ray RLlib: `crowd_pose_v6` through `ray.rllib.env.wrappers.pettingzoo_env.ParallelPettingZooEnv`,
one policy shared by every camera, PPO sampled by several env runners (Ray processes that
may live on other machines of a Ray cluster).

Needs `pip install "activepose[rllib]"` (ray[rllib] and torch). Every env runner imports
`activepose`, so install the package on every machine of the cluster.

```python
from activepose.rllib import train

results = train(iterations=2, num_env_runners=2, env_config={"cams": 3, "humans": 3, "max_episode_steps": 50})
print(results[-1]["env_runners"]["episode_return_mean"])
```

`python/examples/rllib_shared_policy.py` is the command-line version (`--address auto` for a
running cluster).
"""

from __future__ import annotations

import os
from typing import Any

try:
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
except ImportError as error:  # pragma: no cover - exercised only without ray
    raise ImportError(
        "activepose.rllib needs ray[rllib] and torch: pip install 'activepose[rllib]'"
    ) from error

from .pettingzoo_env import parallel_env

#: The name the env is registered under with `ray.tune.registry.register_env`.
ENV_NAME = "activepose_crowd_pose_v6"
#: The one policy (RLModule) every camera maps to.
SHARED_POLICY = "shared"


class ActivePoseRLlibEnv(ParallelPettingZooEnv):
    """`activepose.parallel_env(**env_config)` as an RLlib `MultiAgentEnv`.

    Every camera is live for the whole episode, so the agent lists are all cameras (set here
    too, since some RLlib releases left them empty in the wrapper).
    """

    def __init__(self, env_config: dict[str, Any] | None = None) -> None:
        super().__init__(parallel_env(**dict(env_config or {})))
        self.possible_agents = list(self.par_env.possible_agents)
        self.agents = list(self.possible_agents)
        self._agent_ids = set(self.possible_agents)

    def render(self, *_: Any) -> None:
        """No renderer."""
        return None


def shared_policy(agent_id: Any, *args: Any, **kwargs: Any) -> str:
    """Maps every camera to the shared policy."""
    return SHARED_POLICY


def register() -> None:
    """Registers `ENV_NAME` with Ray Tune (idempotent)."""
    from ray.tune.registry import register_env

    register_env(ENV_NAME, lambda config: ActivePoseRLlibEnv(dict(config)))


def build_config(
    num_env_runners: int = 2,
    env_config: dict[str, Any] | None = None,
    seed: int = 0,
    train_batch_size: int = 600,
    minibatch_size: int = 150,
    num_epochs: int = 2,
    lr: float = 3e-4,
    hidden: tuple[int, ...] = (64, 64),
) -> Any:
    """A PPO config (RLlib's new API stack) for the shared camera policy.

    Args:
        num_env_runners: env-runner processes sampling in parallel (0: sample in the driver).
        env_config: keyword arguments of `activepose.parallel_env` (`cams`, `humans`,
            `max_episode_steps`, `action_masking`, ...).
        seed: RLlib's seed (env runners and the learner).
        train_batch_size: agent steps per training batch.
        minibatch_size: agent steps per SGD minibatch.
        num_epochs: passes over each batch.
        lr: learning rate.
        hidden: the MLP's hidden layer sizes.
    """
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    return (
        PPOConfig()
        .environment(ENV_NAME, env_config=dict(env_config or {}))
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=1)
        .multi_agent(policies={SHARED_POLICY}, policy_mapping_fn=shared_policy)
        .rl_module(
            rl_module_spec=MultiRLModuleSpec(
                rl_module_specs={
                    SHARED_POLICY: RLModuleSpec(model_config=DefaultModelConfig(fcnet_hiddens=list(hidden)))
                }
            )
        )
        .training(
            lr=lr,
            gamma=0.99,
            lambda_=0.95,
            clip_param=0.2,
            train_batch_size_per_learner=train_batch_size,
            minibatch_size=minibatch_size,
            num_epochs=num_epochs,
        )
        .debugging(seed=seed)
    )


def train(
    iterations: int = 2,
    num_env_runners: int = 2,
    env_config: dict[str, Any] | None = None,
    address: str | None = None,
    seed: int = 0,
    checkpoint_dir: str | None = None,
    **config_options: Any,
) -> list[dict[str, Any]]:
    """Trains the shared policy for `iterations` PPO iterations and returns each iteration's
    result dict (`training_iteration`, `num_env_steps_sampled_lifetime`,
    `env_runners/episode_return_mean`, ...).

    Args:
        address: a running Ray cluster (`"auto"`, or `"ray://host:10001"`); `None` starts a
            local one with `max(2, num_env_runners + 1)` CPUs.
        checkpoint_dir: where to save the trained algorithm at the end (`None`: not saved).
        **config_options: passed to `build_config`.
    """
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    started = False
    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=max(2, num_env_runners + 1), include_dashboard=False)
        else:
            ray.init(address=address)
        started = True
    register()
    algo = build_config(num_env_runners, env_config, seed, **config_options).build_algo()
    try:
        results = [algo.train() for _ in range(iterations)]
        if checkpoint_dir is not None:
            algo.save_to_path(os.path.abspath(checkpoint_dir))
    finally:
        algo.stop()
        if started:
            ray.shutdown()
    return results
